#include "gannet/tasks/current_intensity_estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "alloc_counter.hpp"

namespace gannet::tasks {
namespace {

constexpr double kCeiling = 1e-5, kFloor = 1e-7;

CurrentIntensityConfig config() {
  CurrentIntensityConfig c;
  c.floor_m2_per_s3 = kFloor;
  c.ceiling_m2_per_s3 = kCeiling;
  c.window_s = 300.0;
  c.rise_s = 30.0;
  c.release_s = 300.0;
  return c;
}

TEST(CurrentIntensityEstimator, HoldsTheCeilingUntilTheShortWindowHasFilled) {
  CurrentIntensityEstimator est(config());
  for (double t = 0.0; t < 99.99; t += 0.02)
    EXPECT_EQ(est.update(math::time_at(t), {0.3, 0.0}, {1e-4, 1e-4}), kCeiling) << t;
}

TEST(CurrentIntensityEstimator, ReleasesToTheFloorOverTheReleaseTimeWhenTheEstimateHoldsStill) {
  // The short window (100 s) fills at 100 s; from there a still estimate pulls the intensity
  // down by 10 s / 300 s per 10 s sample: (1 − 1/30)^30 = 0.362 of the ceiling 300 s later.
  CurrentIntensityEstimator est(config());
  double at_400 = 0;
  for (double t = 0.0; t <= 3000.0; t += 0.02) {
    const double q = est.update(math::time_at(t), {0.3, -0.1}, {1e-6, 1e-6});
    if (std::abs(t - 400.0) < 0.01) at_400 = q;
  }
  EXPECT_NEAR(at_400 / kCeiling, std::pow(1.0 - 1.0 / 30.0, 30), 0.04);
  EXPECT_EQ(est.intensity(), kFloor);
}

TEST(CurrentIntensityEstimator, TheEstimatesOwnErrorIsNotTakenForAChange) {
  // An estimate that scatters by its reported variance (0.01 m/s, independent from sample to
  // sample: the harshest case, a real filter's error is correlated over its settling time) about
  // a still current. Without the subtraction the scatter alone reads as 2 σ² / (2 W / 3) = 3e-6
  // over the short window; with it the excess is zero on average, and what is left is the
  // estimator's upward lean (a variance clipped at zero, the larger of two windows, the fast
  // attack): measured 2.3e-6 over the last 1000 s, a quarter of the ceiling at most.
  CurrentIntensityEstimator est(config());
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 0.01);
  double sum = 0;
  int k = 0;
  for (double t = 0.0; t <= 4000.0; t += 1.0) {
    const double q = est.update(math::time_at(t), {0.3 + n(rng), n(rng)}, {1e-4, 1e-4});
    if (t > 3000.0) sum += q, ++k;
  }
  std::cout << "[ measured ] still current, scattered estimate: mean intensity " << sum / k << "\n";
  EXPECT_LE(sum / k, 0.25 * kCeiling);
}

TEST(CurrentIntensityEstimator, FindsARandomWalksIntensityAndErsAboveIt) {
  // An estimate that follows a random walk of 2e-6 (m/s)²/s per axis exactly: the long-run
  // mean intensity is at least the walk's (the larger of two windows, fast attack) and within
  // a factor of three of it.
  constexpr double kWalk = 2e-6;
  CurrentIntensityEstimator est(config());
  std::mt19937_64 rng(11);
  std::normal_distribution<double> step(0.0, std::sqrt(kWalk * 1.0));
  math::Vec2 c{0.2, 0.1};
  double sum = 0;
  int n = 0;
  for (double t = 0.0; t <= 40000.0; t += 1.0) {
    c += math::Vec2{step(rng), step(rng)};
    const double q = est.update(math::time_at(t), c, {0.0, 0.0});
    if (t > 1000.0) sum += q, ++n;
  }
  const double mean = sum / n;
  std::cout << "[ measured ] intensity of a 2e-6 random walk, mean over 39000 s: " << mean << "\n";
  EXPECT_GE(mean, kWalk);
  EXPECT_LE(mean, 3.0 * kWalk);
}

TEST(CurrentIntensityEstimator, UpdateDoesNotAllocate) {
  CurrentIntensityEstimator est(config());
  test::AllocationCounter counter;
  for (double t = 0.0; t <= 1000.0; t += 0.5) est.update(math::time_at(t), {0.1 * std::sin(t), 0.0}, {1e-4, 1e-4});
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace gannet::tasks
