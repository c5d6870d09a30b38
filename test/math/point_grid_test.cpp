#include "gannet/math/point_grid.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "gannet/math/random.hpp"

namespace gannet::math {
namespace {

using P = PointGrid::Point;

// The nearest not removed by a scan of every point (ties to the lowest index).
std::optional<std::size_t> scan(const std::vector<P>& pts, const std::vector<bool>& removed, P q) {
  std::optional<std::size_t> best;
  double best_d2 = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (removed[i]) continue;
    const double d2 = (pts[i].x - q.x) * (pts[i].x - q.x) + (pts[i].y - q.y) * (pts[i].y - q.y);
    if (!best || d2 < best_d2) best = i, best_d2 = d2;
  }
  return best;
}

// Layouts where the nearest point often lies across a bucket boundary or far away: uniform,
// clustered, a thin line, duplicates on a lattice; queries inside and outside the points' box;
// points removed as a greedy order would, and at random.
TEST(PointGrid, NearestMatchesAScanOfEveryPointAsPointsAreRemoved) {
  Rng rng(20261222);
  for (int layout = 0; layout < 4; ++layout) {
    for (int round = 0; round < 10; ++round) {
      const std::size_t n = 50 + static_cast<std::size_t>(rng.uniform(0, 1500));
      std::vector<P> pts(n);
      for (auto& p : pts) {
        switch (layout) {
          case 0: p = {rng.uniform(-500, 500), rng.uniform(-500, 500)}; break;
          case 1: p = {10 * rng.normal() + (rng.bernoulli(0.5) ? 3000 : 0), 10 * rng.normal()}; break;
          case 2: p = {rng.uniform(0, 30000), rng.uniform(0, 1)}; break;
          default: p = {std::floor(rng.uniform(0, 8)) * 25, std::floor(rng.uniform(0, 8)) * 25}; break;
        }
      }
      PointGrid grid(pts);
      std::vector<bool> removed(n, false);
      P at = {rng.uniform(-4000, 34000), rng.uniform(-4000, 4000)};
      for (std::size_t step = 0; step < n; ++step) {
        const auto expected = scan(pts, removed, at);
        const auto got = grid.nearest(at);
        ASSERT_EQ(got, expected) << "layout " << layout << " round " << round << " step " << step;
        // Greedy: move to it and remove it; now and then also remove one at random, or query
        // from far outside.
        removed[*got] = true;
        grid.remove(*got);
        at = pts[*got];
        if (rng.bernoulli(0.2)) {
          const auto r = static_cast<std::size_t>(rng.uniform(0, static_cast<double>(n) - 1e-9));
          if (!removed[r]) removed[r] = true, grid.remove(r), ++step;
        }
        if (rng.bernoulli(0.05)) at = {rng.uniform(-1e5, 1e5), rng.uniform(-1e5, 1e5)};
      }
      ASSERT_EQ(grid.size(), 0u);
      EXPECT_EQ(grid.nearest({0, 0}), std::nullopt);
    }
  }
}

TEST(PointGrid, OnePointAndAllAtOnePlace) {
  std::vector<P> one = {{5, 5}};
  PointGrid g1(one);
  EXPECT_EQ(g1.nearest({-100, 7}), 0u);
  std::vector<P> same(10, P{1, 2});
  PointGrid g(same);
  EXPECT_EQ(g.nearest({0, 0}), 0u);  // ties to the lowest index
  g.remove(0);
  g.remove(0);  // twice is once
  EXPECT_EQ(g.size(), 9u);
  EXPECT_EQ(g.nearest({0, 0}), 1u);
}

}  // namespace
}  // namespace gannet::math
