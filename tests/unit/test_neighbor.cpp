// The half Verlet list: every pair within r_i + r_j + skin once, in row min(i, j), whatever the
// particle order and thread count; in cell order (as the engine keeps the particles) each row
// lists its partners in ascending index order.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>

#include "neighbor.h"
#include "rng.h"

using namespace segwave;

namespace {

struct Cloud {
  std::vector<Eigen::Vector3d> x;
  std::vector<double> radius;
};

// 3000 spheres of radius 1 mm and 2 mm, dense enough for many pairs, in a drum of radius 35 mm
// and length 70 mm, all within 8 mm of its middle (overlaps allowed: only distances matter).
Cloud cloud() {
  Cloud c;
  Rng rng(7);
  while (c.x.size() < 3000) {
    const Eigen::Vector3d p(0.07 * rng.uniform() - 0.035, 0.07 * rng.uniform() - 0.035, 0.016 * rng.uniform() - 0.008);
    if (p.head<2>().norm() > 0.033) continue;
    if (p.head<2>().norm() > 0.02 && p[1] > 0.0) continue;  // a denser lower part
    c.x.push_back(p);
    c.radius.push_back(rng.uniform() < 0.7 ? 0.001 : 0.002);
  }
  return c;
}

constexpr double kSkin = 0.0002;

std::set<std::pair<int, int>> brute_force(const Cloud& c) {
  std::set<std::pair<int, int>> pairs;
  for (std::size_t i = 0; i < c.x.size(); ++i)
    for (std::size_t j = i + 1; j < c.x.size(); ++j) {
      const double cut = c.radius[i] + c.radius[j] + kSkin;
      if ((c.x[i] - c.x[j]).squaredNorm() < cut * cut) pairs.insert({static_cast<int>(i), static_cast<int>(j)});
    }
  return pairs;
}

std::set<std::pair<int, int>> listed(const NeighborList& l, std::size_t n) {
  std::set<std::pair<int, int>> pairs;
  EXPECT_EQ(l.row_start.size(), n + 1);
  EXPECT_EQ(l.row_of.size(), l.partner.size());
  for (std::size_t i = 0; i < n; ++i)
    for (int32_t k = l.row_start[i]; k < l.row_start[i + 1]; ++k) {
      EXPECT_EQ(l.row_of[k], static_cast<int32_t>(i));
      EXPECT_GT(l.partner[k], static_cast<int32_t>(i)) << "row " << i;
      EXPECT_TRUE(pairs.insert({static_cast<int>(i), l.partner[k]}).second) << "pair listed twice";
    }
  return pairs;
}

bool same_list(const NeighborList& a, const NeighborList& b) {
  return a.row_start == b.row_start && a.partner == b.partner && a.row_of == b.row_of;
}

}  // namespace

TEST(NeighborList, ListsEveryPairWithinCutoffOnceInAnyOrderAndForAnyThreadCount) {
  const Cloud c = cloud();
  const CellGrid grid = make_grid(0.035, 0.07, 2 * 0.002 + kSkin);
  const auto expected = brute_force(c);
  ASSERT_GT(expected.size(), 3000u) << "the cloud must be dense enough to test";

  // As generated: not in cell order.
  NeighborList one, three;
  build_neighbor_list(grid, c.x, c.radius, kSkin, 1, one);
  build_neighbor_list(grid, c.x, c.radius, kSkin, 3, three);
  EXPECT_EQ(listed(one, c.x.size()), expected);
  EXPECT_TRUE(same_list(one, three)) << "the list depends on the thread count";

  // In cell order, as the engine keeps them.
  const std::vector<int32_t> order = cell_order(grid, c.x);
  Cloud sorted;
  for (int32_t k : order) {
    sorted.x.push_back(c.x[k]);
    sorted.radius.push_back(c.radius[k]);
  }
  NeighborList s1, s2;
  build_neighbor_list(grid, sorted.x, sorted.radius, kSkin, 1, s1);
  build_neighbor_list(grid, sorted.x, sorted.radius, kSkin, 2, s2);
  EXPECT_EQ(listed(s1, sorted.x.size()), brute_force(sorted));
  EXPECT_TRUE(same_list(s1, s2)) << "the list depends on the thread count";
  for (std::size_t i = 0; i < sorted.x.size(); ++i)
    EXPECT_TRUE(std::is_sorted(s1.partner.begin() + s1.row_start[i], s1.partner.begin() + s1.row_start[i + 1]))
        << "row " << i << " is not in ascending order";
}
