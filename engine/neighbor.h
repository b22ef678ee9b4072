// Neighbour search: a uniform cell grid over the drum plus a half Verlet list with skin.
// Each pair (i, j) with i < j and |x_i - x_j| < r_i + r_j + skin at build time is stored
// once, in row i; rows follow the particle order, so slots are ordered by row, then partner
// scan order. Force sums take each particle's contacts in slot order. Memory O(N).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace segwave {

struct CellGrid {
  double origin[3] = {};   // lower corner [m]
  double cell = 0;         // cell edge [m] >= the largest pair cutoff
  int dims[3] = {};        // cells per axis
  int cell_of(const Eigen::Vector3d& x) const;  // clamped to the grid
  int count() const { return dims[0] * dims[1] * dims[2]; }
};

// Grid covering the cylinder of radius `radius`, length `length` (axis z, centred on 0).
CellGrid make_grid(double radius, double length, double min_cell);

struct NeighborList {
  std::vector<int32_t> row_start;   // N + 1 offsets into `partner`
  std::vector<int32_t> partner;     // j of each slot (j > row particle)
  std::vector<int32_t> row_of;      // i of each slot (the row it belongs to)

  std::size_t slots() const { return partner.size(); }
};

// Stable counting-sort permutation of the particles by cell: order[k] = old index of the
// particle that goes to place k.
std::vector<int32_t> cell_order(const CellGrid& grid, const std::vector<Eigen::Vector3d>& x);

// Builds the list from positions `x` (already in cell order for locality; correctness does
// not depend on it) with `threads` OpenMP threads. The same list for any thread count.
void build_neighbor_list(const CellGrid& grid, const std::vector<Eigen::Vector3d>& x,
                         const std::vector<double>& radius, double skin, int threads, NeighborList& out);

}  // namespace segwave
