#include "neighbor.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <omp.h>

namespace segwave {

int CellGrid::cell_of(const Eigen::Vector3d& x) const {
  int idx[3];
  for (int a = 0; a < 3; ++a) {
    // Clamp as a double first: a NaN or huge coordinate (a blown-up particle, caught after
    // the step) must not reach the integer cast, whose result would be undefined.
    double k = std::floor((x[a] - origin[a]) / cell);
    if (!(k >= 0.0)) k = 0.0;
    if (k > dims[a] - 1) k = dims[a] - 1;
    idx[a] = static_cast<int>(k);
  }
  return (idx[2] * dims[1] + idx[1]) * dims[0] + idx[0];
}

CellGrid make_grid(double radius, double length, double min_cell) {
  CellGrid g;
  g.cell = min_cell;
  const double extent[3] = {2.0 * radius, 2.0 * radius, length};
  const double lower[3] = {-radius, -radius, -0.5 * length};
  for (int a = 0; a < 3; ++a) {
    g.dims[a] = std::max(1, static_cast<int>(std::ceil(extent[a] / min_cell)));
    // Centre the grid on the drum so that both halves are treated alike.
    g.origin[a] = lower[a] - 0.5 * (g.dims[a] * min_cell - extent[a]);
  }
  return g;
}

namespace {

struct CellIndex {
  std::vector<int32_t> start;    // per cell, into members
  std::vector<int32_t> members;  // particle indices, ascending within a cell
  std::vector<int32_t> cell;     // cell of each particle
  bool sorted = true;            // cell[] never decreases: members[k] == k
};

CellIndex index_cells(const CellGrid& grid, const std::vector<Eigen::Vector3d>& x) {
  CellIndex ci;
  const int n = static_cast<int>(x.size());
  ci.cell.resize(n);
  ci.start.assign(grid.count() + 1, 0);
  for (int i = 0; i < n; ++i) {
    ci.cell[i] = grid.cell_of(x[i]);
    ++ci.start[ci.cell[i] + 1];
    ci.sorted = ci.sorted && (i == 0 || ci.cell[i] >= ci.cell[i - 1]);
  }
  for (int c = 0; c < grid.count(); ++c) ci.start[c + 1] += ci.start[c];
  ci.members.resize(n);
  std::vector<int32_t> fill(ci.start.begin(), ci.start.end() - 1);
  for (int i = 0; i < n; ++i) ci.members[fill[ci.cell[i]]++] = i;
  return ci;
}

// Calls visit(j) for every j > i within cutoff of i, cells scanned in a fixed order. When the
// particles are in cell order (ci.sorted), the cells before i's hold only smaller indices and
// are skipped, and i's own cell is scanned from i + 1: the same visits, in the same order, as
// the full scan with its j > i test (the list does not depend on this).
template <typename Visit>
void for_each_candidate(const CellGrid& grid, const CellIndex& ci, const std::vector<Eigen::Vector3d>& x,
                        const std::vector<double>& radius, double skin, int i, Visit&& visit) {
  const int c = ci.cell[i];
  const int cx = c % grid.dims[0];
  const int cy = (c / grid.dims[0]) % grid.dims[1];
  const int cz = c / (grid.dims[0] * grid.dims[1]);
  const Eigen::Vector3d xi = x[i];
  for (int dz = -1; dz <= 1; ++dz) {
    const int z = cz + dz;
    if (z < 0 || z >= grid.dims[2]) continue;
    for (int dy = -1; dy <= 1; ++dy) {
      const int y = cy + dy;
      if (y < 0 || y >= grid.dims[1]) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = cx + dx;
        if (xx < 0 || xx >= grid.dims[0]) continue;
        const int cell = (z * grid.dims[1] + y) * grid.dims[0] + xx;
        if (ci.sorted && cell < c) continue;
        const int begin = ci.sorted && cell == c ? i + 1 : ci.start[cell];
        for (int k = begin; k < ci.start[cell + 1]; ++k) {
          const int j = ci.members[k];
          if (j <= i) continue;
          const double cut = radius[i] + radius[j] + skin;
          if ((xi - x[j]).squaredNorm() < cut * cut) visit(j);
        }
      }
    }
  }
}

}  // namespace

std::vector<int32_t> cell_order(const CellGrid& grid, const std::vector<Eigen::Vector3d>& x) {
  return index_cells(grid, x).members;
}

void build_neighbor_list(const CellGrid& grid, const std::vector<Eigen::Vector3d>& x,
                         const std::vector<double>& radius, double skin, int threads, NeighborList& out) {
  const int n = static_cast<int>(x.size());
  const CellIndex ci = index_cells(grid, x);

  // One scan: each thread collects the rows of one contiguous block, in row order, into its
  // own buffer; the buffers are then concatenated in block order. The list is the same for any
  // thread count.
  out.row_start.assign(n + 1, 0);
  std::vector<std::vector<int32_t>> block(std::max(1, threads));
  std::vector<int> block_first(block.size() + 1, n);
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
    const int first = static_cast<int>(static_cast<int64_t>(n) * t / team);
    const int last = static_cast<int>(static_cast<int64_t>(n) * (t + 1) / team);
    block_first[t] = first;
    std::vector<int32_t>& b = block[t];
    b.clear();
    b.reserve(static_cast<std::size_t>(last - first) * 8);
    for (int i = first; i < last; ++i) {
      const std::size_t before = b.size();
      for_each_candidate(grid, ci, x, radius, skin, i, [&](int j) { b.push_back(j); });
      out.row_start[i + 1] = static_cast<int32_t>(b.size() - before);
    }
  }
  for (int i = 0; i < n; ++i) out.row_start[i + 1] += out.row_start[i];
  out.partner.resize(out.row_start[n]);
  for (std::size_t t = 0; t < block.size(); ++t)
    if (block_first[t] < n) std::copy(block[t].begin(), block[t].end(), out.partner.begin() + out.row_start[block_first[t]]);

  out.row_of.resize(out.partner.size());
  for (int i = 0; i < n; ++i) std::fill(out.row_of.begin() + out.row_start[i], out.row_of.begin() + out.row_start[i + 1], i);
}

}  // namespace segwave
