#include "gannet/tasks/complementary_filter.hpp"

#include <cmath>
#include <iostream>
#include <memory>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/math/statistics.hpp"
#include "gannet/tasks/complementary_navigation_task.hpp"
#include "sim_harness.hpp"

namespace gannet::tasks {
namespace {

using testing::SimHarness;
using testing::vehicle;

std::unique_ptr<ComplementaryNavigationTask> make_cf(const ParamSet& params = {}) {
  auto cf = std::make_unique<ComplementaryNavigationTask>();
  const auto diags = cf->configure(params);
  EXPECT_TRUE(diags.empty()) << (diags.empty() ? "" : diags.front().to_string());
  return cf;
}

TEST(ComplementaryFilter, DesignMeetsDelfimSettlingTargets) {
  // REFERENCE.md §1.1: position ≤ 5 s, current ≤ 40 s (5 % criterion, see SettlingTimes).
  const ComplementaryFilterConfig c;
  const auto st = ComplementaryFilter::settling_times(c, ComplementaryFilter::periodic_gain(c));
  std::cout << "[ measured ] CF design settling: position " << st.position_s << " s, current " << st.current_s
            << " s\n";
  EXPECT_LE(st.position_s, 5.0);
  EXPECT_LE(st.current_s, 40.0);
}

TEST(ComplementaryFilter, PeriodicGainIsAFixedPointOfTheRiccatiRecursion) {
  // The covariance after a fix step must reproduce the same gain one period later.
  const ComplementaryFilterConfig c;
  const math::Vec2 k = ComplementaryFilter::periodic_gain(c);
  EXPECT_GT(k.x(), 0.0);
  EXPECT_LT(k.x(), 1.0);
  EXPECT_GT(k.y(), 0.0);
  ComplementaryFilterConfig slower = c;
  slower.design_current_psd_m2_per_s3 *= 0.1;
  EXPECT_LT(ComplementaryFilter::periodic_gain(slower).y(), k.y());  // less current noise, lower gain
}

TEST(ComplementaryFilter, ConfigureRejectsDesignMissingTargets) {
  ComplementaryNavigationTask cf;
  const auto d = cf.configure({{"design_current_psd_m2_per_s3", 1e-5}});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "cf.settling");
  EXPECT_EQ(d[0].pointer, "/design_current_psd_m2_per_s3");
  EXPECT_EQ(d[0].source, "nav.complementary");
  EXPECT_EQ(cf.state(), TaskState::Unconfigured);
}

/// DELFIM cruising at ~1.8 m/s on a steady heading with noise-free sensors (the settling
/// times are a property of the deterministic error dynamics).
SimHarness delfim_noise_free() {
  drivers::SensorSuiteConfig s = drivers::SensorSuiteConfig{}.noise_free();
  return SimHarness(vehicle("delfim"), drivers::SimulationConfig{}, s);
}

/// Time after `t_step` of the last sample where `error` exceeded `band`; the run ends 120 s
/// after the step, so "stays within" is checked over two minutes.
template <class Error>
double settle_after(SimHarness& h, double t_step, double band, Error&& error) {
  double last_outside = t_step;
  while (h.t_s() < t_step + 120.0) {
    h.step(50.0, 50.0);
    if (h.t_s() >= t_step && error() > band) last_outside = h.t_s();
  }
  return last_outside - t_step;
}

TEST(ComplementaryFilter, CurrentSettlesWithinFortySecondsOnTheSimulator) {
  // Step of the true current from 0 to 0.5 m/s towards 60° at t = 60 s; settling = time after
  // which |ĉ − c| stays ≤ 5 % of the step (0.025 m/s).
  auto h = delfim_noise_free();
  auto cf_owner = make_cf();
  auto& cf = *cf_owner;
  h.add(cf);
  h.start();
  while (h.t_s() < 60.0) h.step(50.0, 50.0);
  const math::Vec2 c = math::current_velocity_ned(0.5, math::deg_to_rad(60.0));
  h.sim.set_current_mean(c);
  const double ts = settle_after(h, 60.0, 0.025, [&] { return (cf.nav_state().current_ned_mps - c).norm(); });
  std::cout << "[ measured ] CF current settling on the simulator: " << ts << " s\n";
  EXPECT_LE(ts, 40.0);
  EXPECT_GT(ts, 5.0);  // it is a real transient, not an instant jump
}

TEST(ComplementaryFilter, PositionSettlesWithinFiveSecondsOnTheSimulator) {
  // Step of 3 m in the position reference (a GPS datum shift) at t = 60 s, small enough to
  // pass the gate; settling = time after which |p̂ − p_ref| stays ≤ 5 % (0.15 m).
  auto h = delfim_noise_free();
  auto cf_owner = make_cf();
  auto& cf = *cf_owner;
  h.add(cf);
  const math::Vec2 shift{3.0, 0.0};
  h.gps_hook = [&](math::GpsFix& g) {
    if (math::seconds_since_epoch(g.stamp) >= 60.0) g.pos_ned_m += shift;
    return true;
  };
  h.start();
  while (h.t_s() < 60.0) h.step(50.0, 50.0);
  const double ts = settle_after(h, 60.0, 0.15, [&] {
    return (cf.filter().position() - (h.sim.truth().pos_ned_m + shift) +
            math::to_seconds(h.sim.truth().stamp - cf.filter().time()) * h.sim.truth().vel_ned_mps)
        .norm();
  });
  std::cout << "[ measured ] CF position settling on the simulator: " << ts << " s\n";
  EXPECT_LE(ts, 5.0);
  EXPECT_EQ(cf.gps_rejections(), 0u);
}

TEST(ComplementaryFilter, NeesWithinChiSquareBoundsOverMonteCarloRuns) {
  // 40 seeded runs of 200 s, noisy sensors, constant current of 0.3 m/s in a random direction
  // (so the noise model of the covariance is the true one). After 60 s (current transient),
  // the run-averaged 4-dof NEES should lie in the 95 % interval of χ²(160)/40 on ~95 % of
  // steps; we require 85 % (the heading enters the input nonlinearly) and the time-average
  // inside. Also reports the RMS errors.
  constexpr int kRuns = 40;
  constexpr int kSteps = 10000;
  constexpr int kSkip = 3000;
  std::vector<double> nees(kSteps, 0.0);
  double pos2 = 0.0;
  double cur2 = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    const auto seed = static_cast<std::uint64_t>(2000 + run);
    math::Rng rng(seed, 77);
    drivers::SimulationConfig sc;
    sc.current.mean_ned_mps = math::current_velocity_ned(0.3, rng.uniform(0.0, math::kTwoPi));
    sc.disturbance.max_wrench = {8.0, 8.0, 5.0};
    sc.seed = seed;
    drivers::SensorSuiteConfig ss;
    ss.seed = seed;
    SimHarness h(vehicle("delfim"), sc, ss);
    auto cf_owner = make_cf();
    auto& cf = *cf_owner;
    h.add(cf);
    h.start();
    for (int k = 0; k < kSteps; ++k) {
      const double t = h.t_s();
      h.step(t < 100.0 ? 50.0 : 55.0, 50.0);  // straight, then a slow turn
      if (k < kSkip) continue;
      const auto& f = cf.filter();
      // Compare at the filter's own time (the last Doppler instant): extrapolate the truth
      // back by at most one 20 ms step with its ground velocity.
      const double back = math::to_seconds(h.sim.truth().stamp - f.time());
      math::Vec<4> e;
      e << f.position() - (h.sim.truth().pos_ned_m - back * h.sim.truth().vel_ned_mps),
          f.current() - h.sim.truth().current_ned_mps;
      nees[static_cast<std::size_t>(k)] += e.dot(f.covariance().ldlt().solve(e));
      pos2 += e.head<2>().squaredNorm();
      cur2 += e.tail<2>().squaredNorm();
    }
  }
  const double lo = math::chi_square_quantile(0.025, 4.0 * kRuns) / kRuns;
  const double hi = math::chi_square_quantile(0.975, 4.0 * kRuns) / kRuns;
  int inside = 0;
  double mean = 0.0;
  for (int k = kSkip; k < kSteps; ++k) {
    const double avg = nees[static_cast<std::size_t>(k)] / kRuns;
    inside += (avg >= lo && avg <= hi) ? 1 : 0;
    mean += avg;
  }
  const int n = kSteps - kSkip;
  mean /= n;
  const double fraction = static_cast<double>(inside) / n;
  std::cout << "[ measured ] CF NEES: time-average " << mean << " (bounds " << lo << ".." << hi << "), "
            << 100.0 * fraction << " % of steps inside; RMS error position " << std::sqrt(pos2 / (kRuns * n))
            << " m, current " << std::sqrt(cur2 / (kRuns * n)) << " m/s\n";
  EXPECT_GE(fraction, 0.85);
  EXPECT_GT(mean, lo);
  EXPECT_LT(mean, hi);
}

TEST(ComplementaryFilter, GateRejectsFiftyMetreGpsJump) {
  drivers::SensorSuiteConfig ss;
  ss.seed = 9;
  SimHarness h(vehicle("delfim"), drivers::SimulationConfig{}, ss);
  auto cf_owner = make_cf();
  auto& cf = *cf_owner;
  h.add(cf);
  h.gps_hook = [](math::GpsFix& g) {
    const double t = math::seconds_since_epoch(g.stamp);
    if (t >= 60.0 && t < 63.0) g.pos_ned_m.y() += 50.0;
    return true;
  };
  h.start();
  double worst = 0.0;
  while (h.t_s() < 90.0) {
    h.step(50.0, 50.0);
    if (h.t_s() > 59.0) worst = std::max(worst, (cf.nav_state().pos_ned_m - h.sim.truth().pos_ned_m).norm());
  }
  EXPECT_GE(cf.gps_rejections(), 6u);
  // One accepted jumped fix would move the estimate by k_position × 50 m ≈ 34 m. The normal
  // error of this fast-settling design reaches ~3 m at its peaks (RMS ≈ 1.4 m, NEES test), so
  // 5 m separates "not dragged" from "dragged" with margin on both sides.
  EXPECT_LT(worst, 5.0);
}

TEST(ComplementaryFilter, UpdateDoesNotAllocate) {
  SimHarness h(vehicle("delfim"), drivers::SimulationConfig{}, drivers::SensorSuiteConfig{});
  auto cf_owner = make_cf();
  auto& cf = *cf_owner;
  h.add(cf);
  h.start();
  for (int i = 0; i < 100; ++i) h.step(50.0, 50.0);
  test::AllocationCounter counter;
  for (int i = 0; i < 2000; ++i) h.step(55.0, 50.0);
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace gannet::tasks
