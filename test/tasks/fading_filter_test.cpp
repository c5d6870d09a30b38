#include "gannet/tasks/fading_kalman_filter.hpp"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <iostream>
#include <string>
#include <memory>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/statistics.hpp"
#include "gannet/tasks/fading_filter_task.hpp"
#include "sim_harness.hpp"

namespace gannet::tasks {
namespace {

using testing::SimHarness;
using testing::vehicle;

std::unique_ptr<FadingFilterTask> make_fkf(const drivers::VehicleDefinition& def, const char* mode) {
  auto f = std::make_unique<FadingFilterTask>(def.hull, def.thrusters);
  ParamSet params{{"mode", std::string(mode)}};
  const auto d = f->configure(params);
  EXPECT_TRUE(d.empty()) << (d.empty() ? "" : d.front().to_string());
  return f;
}

/// NEES of the [u, v, r, ψ] estimate against the simulator's truth.
double nees(const FadingFilterTask& f, const drivers::VehicleTruth& t) {
  const auto& x = f.filter().state();
  math::Vec4 e{x[0] - t.nu_water.x(), x[1] - t.nu_water.y(), x[2] - t.nu_water.z(),
               math::angle_difference(x[3], t.heading_rad)};
  return e.dot(f.filter().covariance().ldlt().solve(e));
}

struct FaultRun {
  double detection_s = -1.0;       ///< first alarm after the fault, −1 if none
  bool false_alarm = false;        ///< alarm before the fault
  double nees_before = 0.0;        ///< time-average NEES in [20 s, 60 s)
  double nees_after = 0.0;         ///< time-average NEES in [70 s, 120 s)
};

/// Morvarid at 2 × 60 N in waves holding heading north with a PD autopilot on differential
/// thrust; at t = 60 s the port thruster loses half its effectiveness (REFERENCE.md §4: an
/// actuator failure is a change of the control distribution). The autopilot is needed: the
/// §2.1 model is directionally unstable above ≈ 0.56 m/s (the Munk moment (m11 − m22) u v
/// outweighs the sway and yaw damping), so an open-loop boat in waves wanders into a turn.
/// The autopilot uses the true heading and yaw rate: it is scaffolding, not under test.
FaultRun run_fault(const char* mode, std::uint64_t seed, bool inject = true) {
  const auto def = vehicle("morvarid");
  drivers::SimulationConfig sc;
  sc.disturbance.max_wrench = {15.0, 15.0, 10.0};
  sc.seed = seed;
  drivers::SensorSuiteConfig ss;
  ss.seed = seed;
  SimHarness h(def, sc, ss);
  auto f_owner = make_fkf(def, mode);
  auto& f = *f_owner;
  h.add(f);
  drivers::VehicleInitialState init;
  init.nu_water.x() = math::equilibrium_surge_speed(def.hull, 120.0);
  init.thrust_n = {60.0, 60.0};
  h.sim.reset(math::Time{}, init);
  h.start();
  FaultRun out;
  int n_before = 0;
  int n_after = 0;
  while (h.t_s() < 120.0) {
    if (inject && std::abs(h.t_s() - 60.0) < 1e-9) h.sim.set_thruster_effectiveness(0.5, 1.0);
    const auto& tr = h.sim.truth();
    const double diff = std::clamp(400.0 * math::angle_difference(0.0, tr.heading_rad) - 800.0 * tr.nu_water.z(), -60.0, 60.0);
    h.step(60.0 + diff, 60.0 - diff);
    const double t = h.t_s();
    if (!f.initialised()) continue;
    if (t >= 20.0 && t < 60.0) {
      out.nees_before += nees(f, h.sim.truth());
      ++n_before;
    }
    if (t >= 70.0) {
      out.nees_after += nees(f, h.sim.truth());
      ++n_after;
    }
  }
  const double alarm = math::seconds_since_epoch(f.first_alarm());
  if (f.first_alarm() != math::Time::max()) {
    if (alarm < 60.0) out.false_alarm = true;
    else out.detection_s = alarm - 60.0;
  }
  out.nees_before /= n_before;
  out.nees_after /= n_after;
  return out;
}

TEST(FadingFilter, FactorsAreOneWhenInnovationsMatchTheirCovariance) {
  // A 1-state random walk observed directly, with innovations drawn from the filter's own
  // covariance: λ = max(1, ·) must stay at (or very near) 1 on average.
  FadingKalmanFilter<1, 1> kf(FadingConfig{FadingMode::Single, 16, 1e-4, 1e4});
  kf.initialise(math::Vec<1>{0.0}, math::Mat<1, 1>{1.0});
  math::Rng rng(3);
  double x_true = 0.0;
  double sum_lambda = 0.0;
  int alarms = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    x_true += 0.1 * rng.normal();
    kf.predict(kf.state(), math::Mat<1, 1>{1.0}, math::Mat<1, 1>{0.01});
    const double z = x_true + 0.5 * rng.normal();
    const auto u = kf.update(math::Vec<1>{z - kf.state()[0]}, math::Mat<1, 1>{1.0}, math::Mat<1, 1>{0.25});
    sum_lambda += u.factors[0];
    alarms += u.alarm ? 1 : 0;
  }
  // Ĉ over 16 samples fluctuates, and max(1, ·) only rounds upwards, so the mean exceeds 1
  // somewhat; 1.3 would mean the filter inflates a consistent covariance by 30 %.
  EXPECT_LT(sum_lambda / n, 1.3);
  // Threshold at p_fa = 1e-4 per update: expect ~2 alarms in 20000 (overlapping windows make
  // them correlated); 20 is a generous ceiling.
  EXPECT_LT(alarms, 20);
}

TEST(FadingFilter, DetectsHalfThrustLossWithinSecondsWithoutFalseAlarms) {
  // Over 10 seeds: no alarm in the 60 s before the fault, and detection within 8 s after it
  // ("within a few seconds", the issue; the measured worst case is 7.5 s: the 32-update (8 s)
  // window, the autopilot partly masking the fault, and the 2 s the detector must persist
  // before the task raises it). Both fading variants.
  for (const char* mode : {"single", "multiple"}) {
    double worst = 0.0;
    double sum = 0.0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const FaultRun r = run_fault(mode, seed);
      EXPECT_FALSE(r.false_alarm) << mode << " seed " << seed;
      ASSERT_GE(r.detection_s, 0.0) << mode << " seed " << seed << ": fault not detected";
      EXPECT_LE(r.detection_s, 8.0) << mode << " seed " << seed;
      worst = std::max(worst, r.detection_s);
      sum += r.detection_s;
    }
    std::cout << "[ measured ] fading (" << mode << ") detection time over 10 seeds: mean " << sum / 10.0
              << " s, worst " << worst << " s\n";
  }
}

TEST(FadingFilter, NoAlarmWithoutFault) {
  for (std::uint64_t seed = 11; seed <= 20; ++seed) {
    const FaultRun r = run_fault("single", seed, /*inject=*/false);
    EXPECT_EQ(r.detection_s, -1.0) << "seed " << seed;
    EXPECT_FALSE(r.false_alarm) << "seed " << seed;
  }
}

TEST(FadingFilter, StaysConsistentAfterTheFaultWhileTheStandardFilterDoesNot) {
  // Time-averaged NEES (4 dof, expected 4) over 10 seeds, before and after the fault. The
  // time average over 40–50 s of correlated steps is not χ²-distributed, so we use the 99 %
  // single-step bound χ²₀.₉₉(4) = 13.3 as the line between consistent and not. Before the
  // fault every variant must be below it. After the fault the standard filter must be above it
  // (it keeps trusting the wrong control distribution), and fading must cut its NEES to under
  // a third. Measured: fading leaves the NEES at ~11-12, i.e. improved ~8x but NOT fully
  // consistent (the innovations it adapts on shrink once it follows the measurements, so the
  // model bias is only partly covered) — reported as such in docs/validation.md.
  const double bound = math::chi_square_quantile(0.99, 4.0);
  double standard_after = 0.0;
  for (const char* mode : {"none", "single", "multiple"}) {
    double before = 0.0;
    double after = 0.0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const FaultRun r = run_fault(mode, seed);
      before += r.nees_before / 10.0;
      after += r.nees_after / 10.0;
    }
    std::cout << "[ measured ] " << mode << ": mean NEES before fault " << before << ", after " << after << "\n";
    EXPECT_LT(before, bound) << mode;
    if (std::string(mode) == "none") {
      EXPECT_GT(after, bound) << "the standard filter should be inconsistent after the fault";
      standard_after = after;
    } else {
      EXPECT_LT(after, standard_after / 3.0) << mode;
    }
  }
}

TEST(FadingFilter, ProcessNoiseScalesWithTheHullsForceAuthority) {
  // q = 2 τ_c (ε F / m)², τ_c = 1 s; Morvarid: F = 2 × 445 N on m11 = 735 kg.
  const auto morvarid = vehicle("morvarid");
  const math::Vec3 q = FadingFilterTask::process_noise_for(morvarid.hull, morvarid.thrusters, 0.005);
  EXPECT_NEAR(q[0], 2.0 * std::pow(0.005 * 890.0 / 735.0, 2), 1e-12);
  EXPECT_NEAR(q[2], 2.0 * std::pow(0.005 * 445.0 * 1.2 / 1150.0, 2), 1e-12);
  // The same relative uncertainty is a larger acceleration on the light Otter.
  const auto otter = vehicle("otter");
  const math::Vec3 qo = FadingFilterTask::process_noise_for(otter.hull, otter.thrusters, 0.005);
  EXPECT_GT(qo[0], 4.0 * q[0]);
  EXPECT_GT(qo[2], 10.0 * q[2]);
  // Configured with the q's left at 0, the task uses the derived ones; a given one wins.
  FadingFilterTask f(morvarid.hull, morvarid.thrusters);
  ASSERT_TRUE(f.configure({{"model_uncertainty", 0.005}, {"q_surge_m2_per_s3", 1e-3}}).empty());
  EXPECT_DOUBLE_EQ(f.process_noise()[0], 1e-3);
  EXPECT_DOUBLE_EQ(f.process_noise()[1], q[1]);
  EXPECT_DOUBLE_EQ(f.process_noise()[2], q[2]);
}

TEST(FadingFilter, DoesNotJudgeBeforeItIsArmedAndAsksForPersistence) {
  // The port thruster at 40 % from the first instant: a fault from the start is found, but not
  // before arming_s (10 s) after the filter initialised plus persistence_s (2 s).
  const auto def = vehicle("morvarid");
  SimHarness h(def, drivers::SimulationConfig{}, drivers::SensorSuiteConfig{});
  auto f_owner = make_fkf(def, "single");
  auto& f = *f_owner;
  h.add(f);
  h.start();
  h.sim.set_thruster_effectiveness(0.4, 1.0);
  double t_init = -1;
  while (h.t_s() < 60.0 && f.first_alarm() == math::Time::max()) {
    h.step(150.0, 150.0);
    if (t_init < 0 && f.initialised()) t_init = h.t_s();
    if (t_init < 0 || h.t_s() < t_init + 9.9) {  // initialised at its first Doppler, ~50 ms before t_init
      EXPECT_FALSE(f.armed()) << h.t_s();
    }
  }
  ASSERT_NE(f.first_alarm(), math::Time::max());
  EXPECT_GE(math::seconds_since_epoch(f.first_alarm()), t_init + 10.0 + 2.0 - 0.3);
  EXPECT_EQ(f.health().level, HealthLevel::Fault);
}

TEST(FadingFilter, ADopplerGapReinitialisesAndReArms) {
  const auto def = vehicle("morvarid");
  SimHarness h(def, drivers::SimulationConfig{}, drivers::SensorSuiteConfig{});
  auto f_owner = make_fkf(def, "single");
  auto& f = *f_owner;
  h.add(f);
  h.doppler_hook = [&](math::DopplerSample& d) {
    const double t = math::seconds_since_epoch(d.stamp);
    return t < 30.0 || t > 33.0;  // a 3 s dropout
  };
  h.start();
  while (h.t_s() < 29.0) h.step(60.0, 60.0);
  EXPECT_TRUE(f.armed());
  while (h.t_s() < 34.0) h.step(60.0, 60.0);
  EXPECT_EQ(f.reinitialisations(), 1u);
  EXPECT_FALSE(f.armed());  // converging again
  while (h.t_s() < 45.0) h.step(60.0, 60.0);
  EXPECT_TRUE(f.armed());
  EXPECT_EQ(f.first_alarm(), math::Time::max());
}

TEST(FadingFilter, UpdateDoesNotAllocate) {
  const auto def = vehicle("morvarid");
  SimHarness h(def, drivers::SimulationConfig{}, drivers::SensorSuiteConfig{});
  auto f_owner = make_fkf(def, "multiple");
  auto& f = *f_owner;
  h.add(f);
  h.start();
  for (int i = 0; i < 100; ++i) h.step(60.0, 60.0);
  test::AllocationCounter counter;
  h.sim.set_thruster_effectiveness(0.5, 1.0);
  for (int i = 0; i < 2000; ++i) h.step(60.0, 60.0);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(f.health().level, HealthLevel::Fault);
}

TEST(FadingFilter, ConfigureRejectsUnknownMode) {
  const auto def = vehicle("morvarid");
  FadingFilterTask f(def.hull, def.thrusters);
  const auto d = f.configure({{"mode", std::string("double")}});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "fkf.mode");
  EXPECT_EQ(d[0].pointer, "/mode");
}

}  // namespace
}  // namespace gannet::tasks

namespace gannet::tasks {
namespace {

// Checkpoint and restore: a monitor restored at 25 s (its innovation window full) and fed the
// same samples continues exactly as the uninterrupted one — state, covariance, the fault's
// detection time — through a half-thrust fault at 30 s.
TEST(FadingFilter, ARestoredMonitorContinuesExactlyIncludingItsInnovationWindow) {
  const auto def = vehicle("morvarid");
  drivers::SimulationConfig sc;
  sc.disturbance.max_wrench = {15.0, 15.0, 10.0};
  SimHarness h(def, sc, drivers::SensorSuiteConfig{});
  auto a_owner = make_fkf(def, "multiple");
  auto b_owner = make_fkf(def, "multiple");
  auto& a = *a_owner;
  auto& b = *b_owner;
  h.add(a);
  drivers::VehicleInitialState init;
  init.nu_water.x() = math::equilibrium_surge_speed(def.hull, 120.0);
  init.thrust_n = {60.0, 60.0};
  h.sim.reset(math::Time{}, init);
  h.start();
  auto fly = [&] {
    const auto& tr = h.sim.truth();
    const double diff = std::clamp(400.0 * math::angle_difference(0.0, tr.heading_rad) - 800.0 * tr.nu_water.z(), -60.0, 60.0);
    h.step(60.0 + diff, 60.0 - diff);
  };
  while (h.t_s() < 25.0) fly();
  ASSERT_TRUE(a.armed());
  ASSERT_EQ(a.filter().window_count(), a.filter().config().window);
  const TaskSnapshot s = a.snapshot();
  EXPECT_EQ(s.version, 2u);
  b.start(h.sim.truth().stamp);
  ASSERT_EQ(b.restore(s), RestoreResult::Ok);
  EXPECT_EQ(b.snapshot(), s);
  EXPECT_EQ(b.filter().window_count(), a.filter().window_count());
  // The counter-case: the same snapshot with its window emptied (count 0, next 0, no entries:
  // what a restore without the window gave).
  TaskSnapshot empty = s;
  const std::size_t window_at = empty.values.size() - 2 - 21 * static_cast<std::size_t>(a.filter().window_count());
  empty.values.resize(window_at + 2);
  empty.values[window_at] = 0.0, empty.values[window_at + 1] = 0.0;
  auto c_owner = make_fkf(def, "multiple");
  auto& c = *c_owner;
  c.start(h.sim.truth().stamp);
  ASSERT_EQ(c.restore(empty), RestoreResult::Ok);
  EXPECT_EQ(c.filter().window_count(), 0);
  h.add(b);
  h.add(c);
  double c_apart = 0.0;
  while (h.t_s() < 60.0) {
    if (std::abs(h.t_s() - 30.0) < 1e-9) h.sim.set_thruster_effectiveness(0.5, 1.0);
    fly();
    ASSERT_EQ(b.filter().state(), a.filter().state()) << h.t_s();
    c_apart = std::max(c_apart, (c.filter().state() - a.filter().state()).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(c_apart, 0.0);  // without its window the monitor does not continue the same way
  EXPECT_EQ(b.filter().covariance(), a.filter().covariance());
  ASSERT_NE(a.first_alarm(), math::Time::max());
  EXPECT_EQ(b.first_alarm(), a.first_alarm());
  EXPECT_EQ(b.snapshot(), a.snapshot());
  std::printf("fault at 30 s: detected at %.2f s by both (with an emptied window: %.2f s; states up to %.3g apart)\n",
              math::seconds_since_epoch(a.first_alarm()), math::seconds_since_epoch(c.first_alarm()), c_apart);
}

}  // namespace
}  // namespace gannet::tasks
