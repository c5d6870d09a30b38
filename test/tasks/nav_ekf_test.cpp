#include "gannet/tasks/nav_ekf.hpp"

#include <cmath>
#include <iostream>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/statistics.hpp"
#include "gannet/tasks/ekf_navigation_task.hpp"
#include "sim_harness.hpp"

namespace gannet::tasks {
namespace {

using testing::SimHarness;
using testing::vehicle;

/// Estimation error state − truth, heading wrapped; (u, v, r) through the water.
NavEkf::State error_of(const NavEkf& ekf, const drivers::VehicleTruth& t) {
  const auto& x = ekf.state();
  NavEkf::State e;
  e << x.head<2>() - t.pos_ned_m, math::angle_difference(x[2], t.heading_rad), x.segment<3>(NavEkf::kU) - t.nu_water,
      x.tail<2>() - t.current_ned_mps;
  return e;
}

std::unique_ptr<EkfNavigationTask> make_ekf(const drivers::VehicleDefinition& def, const ParamSet& params = {}) {
  auto ekf = std::make_unique<EkfNavigationTask>(def.hull, def.thrusters);
  const auto diags = ekf->configure(params);
  EXPECT_TRUE(diags.empty()) << (diags.empty() ? "" : diags.front().to_string());
  return ekf;
}

drivers::SimulationConfig waves(std::uint64_t seed) {
  drivers::SimulationConfig c;
  // Moderate sea for a 700 kg boat: ≤ 15 N surge, 15 N sway, 10 N·m yaw.
  c.disturbance.max_wrench = {15.0, 15.0, 10.0};
  c.seed = seed;
  return c;
}

drivers::SensorSuiteConfig sensors(std::uint64_t seed) {
  drivers::SensorSuiteConfig c;
  c.seed = seed;
  return c;
}

/// A gentle manoeuvre: straight, then a turn, then straight.
std::pair<double, double> thrust_at(double t) {
  if (t < 40.0) return {60.0, 60.0};
  if (t < 70.0) return {75.0, 45.0};
  return {60.0, 60.0};
}

TEST(NavEkf, JacobianMatchesNumericalDifferences) {
  const auto def = vehicle("morvarid");
  NavEkf ekf(def.hull, def.thrusters);
  math::Rng rng(11);
  for (int trial = 0; trial < 30; ++trial) {
    NavEkf::State x;
    x << rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-3, 3), rng.uniform(-2, 3), rng.uniform(-1, 1),
        rng.uniform(-0.4, 0.4), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5);
    const math::Vec3 tau{rng.uniform(-500, 800), 0.0, rng.uniform(-200, 200)};
    const auto j = ekf.jacobian(x);
    for (int k = 0; k < NavEkf::kStates; ++k) {
      NavEkf::State d = NavEkf::State::Zero();
      d[k] = 1e-6;
      const NavEkf::State num = (ekf.dynamics(x + d, tau) - ekf.dynamics(x - d, tau)) / 2e-6;
      // Central-difference truncation error ~1e-12 × third derivative: 1e-6 is ample.
      EXPECT_LT((j.col(k) - num).norm(), 1e-6) << "column " << k;
    }
  }
}

TEST(NavEkf, TracksTheSimulatedVehicleBetterThanGps) {
  // GPS alone has 1.5 m per axis (2.1 m radial RMS). Fusing the model, compass and IMU must
  // do clearly better; 1.0 m radial RMS is the bar (measured figure in docs/validation.md).
  const auto def = vehicle("morvarid");
  SimHarness h(def, waves(1), sensors(1));
  auto ekf_owner = make_ekf(def);
  auto& ekf = *ekf_owner;
  h.add(ekf);
  h.start();
  double sum_pos2 = 0.0;
  double sum_psi2 = 0.0;
  double sum_u2 = 0.0;
  int n = 0;
  while (h.t_s() < 120.0) {
    const auto [p, s] = thrust_at(h.t_s());
    h.step(p, s);
    if (h.t_s() > 20.0) {  // after convergence from the zero-velocity start
      const auto e = error_of(ekf.filter(), h.sim.truth());
      sum_pos2 += e.head<2>().squaredNorm();
      sum_psi2 += e[2] * e[2];
      sum_u2 += e[3] * e[3];
      ++n;
    }
  }
  const double pos_rms = std::sqrt(sum_pos2 / n);
  const double psi_rms_deg = math::rad_to_deg(std::sqrt(sum_psi2 / n));
  const double u_rms = std::sqrt(sum_u2 / n);
  std::cout << "[ measured ] EKF RMS error: position " << pos_rms << " m, heading " << psi_rms_deg
            << " deg, surge " << u_rms << " m/s\n";
  EXPECT_LT(pos_rms, 1.0);
  EXPECT_LT(psi_rms_deg, 0.5);  // compass alone: 0.5 deg
  EXPECT_LT(u_rms, 0.05);
  EXPECT_EQ(ekf.health().level, HealthLevel::Ok);
}

/// Yaw-rate RMS error (rad/s) over a turning run when the compass sends no rate of turn,
/// flagged honestly (yaw_rate_valid false) or misread as a measured zero.
double yaw_rate_rms_without_compass_rate(bool flagged) {
  const auto def = vehicle("morvarid");
  auto no_gyro = sensors(3);
  no_gyro.imu.timing.rate_hz = 0.0;  // the compass is the only source of heading and rate
  SimHarness h(def, waves(3), no_gyro);
  h.heading_hook = [flagged](math::HeadingSample& s) {
    s.yaw_rate_rps = 0.0;
    s.yaw_rate_valid = !flagged;
  };
  auto ekf = make_ekf(def);
  h.add(*ekf);
  h.start();
  double sum = 0.0;
  int n = 0;
  while (h.t_s() < 120.0) {
    const auto [p, s] = thrust_at(h.t_s());
    h.step(p, s);
    if (h.t_s() > 20.0) {
      const auto e = error_of(ekf->filter(), h.sim.truth());
      sum += e[5] * e[5];
      ++n;
    }
  }
  return std::sqrt(sum / n);
}

TEST(NavEkf, CompassWithoutRateOfTurnUpdatesHeadingOnly) {
  // An HDT-only compass (nmea_samples: no ROT) sets yaw_rate_valid = false. Without a gyro the
  // compass is the only rate information, and the EKF must then
  // take the heading alone and estimate the rate from the heading's change and the model,
  // instead of being pulled towards a "measured" zero rate while the vehicle turns.
  const double flagged = yaw_rate_rms_without_compass_rate(true);
  const double misread = yaw_rate_rms_without_compass_rate(false);
  std::cout << "[ measured ] yaw-rate RMS without compass rate: " << flagged << " rad/s (zero misread as a rate: "
            << misread << " rad/s)\n";
  // Measured (seed 3): 0.0042 rad/s flagged, 0.18 rad/s misread.
  EXPECT_LT(flagged, 0.25 * misread);
  EXPECT_LT(flagged, 0.01);
}

TEST(NavEkf, GateRejectsFiftyMetreGpsJump) {
  // A 50 m multipath jump lasting 3 s (six fixes): each has NIS ≈ (50 / 1.5)² ≫ the 13.8 gate.
  // The estimate must not move towards it: error stays within 2 m (≈ the normal error
  // envelope, see TracksTheSimulatedVehicleBetterThanGps) throughout.
  const auto def = vehicle("morvarid");
  SimHarness h(def, waves(2), sensors(2));
  auto ekf_owner = make_ekf(def);
  auto& ekf = *ekf_owner;
  h.add(ekf);
  h.gps_hook = [&](math::GpsFix& g) {
    const double t = math::seconds_since_epoch(g.stamp);
    if (t >= 60.0 && t < 63.0) g.pos_ned_m.x() += 50.0;
    return true;
  };
  h.start();
  double worst_after_jump = 0.0;
  bool degraded_seen = false;
  std::uint64_t rejected_before = 0;
  std::uint64_t rejected_in_window = 0;
  while (h.t_s() < 90.0) {
    h.step(60.0, 60.0);
    if (h.t_s() <= 60.0) rejected_before = ekf.gps_rejections();
    if (h.t_s() <= 63.2) rejected_in_window = ekf.gps_rejections() - rejected_before;
    if (h.t_s() > 59.0) {
      worst_after_jump = std::max(worst_after_jump, error_of(ekf.filter(), h.sim.truth()).head<2>().norm());
    }
    if (h.t_s() > 60.5 && h.t_s() < 63.0) degraded_seen = degraded_seen || ekf.health().level == HealthLevel::Degraded;
  }
  EXPECT_EQ(rejected_in_window, 6u);  // every jumped fix, and (latency 0.1 s) nothing else
  EXPECT_LT(worst_after_jump, 2.0);
  EXPECT_TRUE(degraded_seen);
  EXPECT_EQ(ekf.health().level, HealthLevel::Ok);  // recovered when good fixes returned
}

TEST(NavEkf, ReacquiresAfterPersistentJump) {
  // If the "jump" persists (e.g. a datum change) the filter must not ignore GPS forever:
  // after gps_reacquire_after = 20 rejections (10 s) it resets the position to the GPS.
  const auto def = vehicle("morvarid");
  SimHarness h(def, waves(3), sensors(3));
  auto ekf_owner = make_ekf(def);
  auto& ekf = *ekf_owner;
  h.add(ekf);
  h.gps_hook = [&](math::GpsFix& g) {
    if (math::seconds_since_epoch(g.stamp) >= 60.0) g.pos_ned_m.x() += 50.0;
    return true;
  };
  h.start();
  while (h.t_s() < 80.0 && ekf.gps_reacquisitions() == 0) h.step(60.0, 60.0);
  // The published position (smoothed by default, output_smoothing_s 1 s) takes the jump in the
  // period it happens, not over a second.
  h.step(60.0, 60.0);
  EXPECT_LT((ekf.nav_state().pos_ned_m - ekf.filter().state().head<2>()).norm(), 0.1);
  while (h.t_s() < 80.0) h.step(60.0, 60.0);
  EXPECT_EQ(ekf.gps_reacquisitions(), 1u);
  const double offset = ekf.filter().state()[0] - h.sim.truth().pos_ned_m.x();
  EXPECT_NEAR(offset, 50.0, 3.0);  // now following the (shifted) GPS
  TaskEvent ev;
  bool reacquired_event = false;
  while (ekf.poll_event(ev)) reacquired_event = reacquired_event || ev.code == "ekf.gps_reacquired";
  EXPECT_TRUE(reacquired_event);
}

// The published position (output_smoothing_s, default 1 s) takes up each fix's correction over
// a second instead of in one period: its cycle-to-cycle motion beyond the estimated velocity
// falls several-fold, it stays within a few decimetres of the filter's own position and as close
// to the truth (a reacquisition's jump is published at once: ReacquiresAfterPersistentJump).
TEST(NavEkf, PublishedPositionTakesUpCorrectionsSmoothly) {
  const auto def = vehicle("morvarid");
  struct Figures {
    double step_rms = 0, gap_max = 0, err_rms = 0;
  };
  auto run = [&](double smoothing_s) {
    SimHarness h(def, waves(4), sensors(4));
    auto ekf_owner = make_ekf(def, {{"output_smoothing_s", smoothing_s}});
    auto& ekf = *ekf_owner;
    h.add(ekf);
    h.start();
    Figures f;
    double step2 = 0, err2 = 0;
    int n = 0;
    math::Vec2 last = math::Vec2::Zero();
    double last_t = -1;
    while (h.t_s() < 300.0) {
      const auto [p, s] = thrust_at(h.t_s());
      h.step(p, s);
      const math::NavState& nav = ekf.nav_state();
      if (!nav.valid) continue;
      if (h.t_s() > 60.0 && last_t >= 0) {
        const double dt = h.t_s() - last_t;
        step2 += (nav.pos_ned_m - last - nav.vel_ned_mps * dt).squaredNorm() / (dt * dt);
        err2 += (nav.pos_ned_m - h.sim.truth().pos_ned_m).squaredNorm();
        f.gap_max = std::max(f.gap_max, (nav.pos_ned_m - ekf.filter().state().head<2>()).norm());
        ++n;
      }
      last = nav.pos_ned_m, last_t = h.t_s();
    }
    f.step_rms = std::sqrt(step2 / n), f.err_rms = std::sqrt(err2 / n);
    std::cout << "[ measured ] output_smoothing_s " << smoothing_s << ": motion beyond the velocity RMS "
              << 1e3 * f.step_rms << " mm/s, farthest from the filter " << f.gap_max << " m, error RMS " << f.err_rms
              << " m\n";
    return f;
  };
  const Figures raw = run(0.0), smooth = run(1.0);
  EXPECT_EQ(raw.gap_max, 0.0);
  EXPECT_LT(smooth.step_rms, raw.step_rms / 4.0);
  EXPECT_LT(smooth.gap_max, 0.5);
  EXPECT_LT(smooth.err_rms, raw.err_rms * 1.1);
}

TEST(NavEkf, GpsOutageDegradesHealth) {
  // Without GPS the position covariance grows; past max_position_sigma_m health is Degraded,
  // and it returns to Ok once fixes come back.
  const auto def = vehicle("morvarid");
  SimHarness h(def, waves(4), sensors(4));
  // Without a current state, the position process noise is what stands for an unknown current;
  // 0.01 m²/s (≈ 1.6 m of drift σ after 270 s) is a user's setting for unknown water.
  auto ekf_owner = make_ekf(def, {{"max_position_sigma_m", 1.0}, {"q_position_m2_per_s", 0.01}});
  auto& ekf = *ekf_owner;
  h.add(ekf);
  h.gps_hook = [](math::GpsFix& g) {
    const double t = math::seconds_since_epoch(g.stamp);
    return t < 30.0 || t > 300.0;
  };
  h.start();
  while (h.t_s() < 30.0) h.step(60.0, 60.0);
  EXPECT_EQ(ekf.health().level, HealthLevel::Ok);
  while (h.t_s() < 300.0) h.step(60.0, 60.0);
  EXPECT_EQ(ekf.health().level, HealthLevel::Degraded);
  EXPECT_EQ(ekf.health().reason, "ekf.position_uncertain");
  while (h.t_s() < 330.0) h.step(60.0, 60.0);
  EXPECT_EQ(ekf.health().level, HealthLevel::Ok);
}

TEST(NavEkf, UpdateDoesNotAllocate) {
  const auto def = vehicle("morvarid");
  SimHarness h(def, waves(5), sensors(5));
  auto ekf_owner = make_ekf(def);
  auto& ekf = *ekf_owner;
  h.add(ekf);
  h.gps_hook = [](math::GpsFix& g) {
    if (math::seconds_since_epoch(g.stamp) > 20.0 && math::seconds_since_epoch(g.stamp) < 22.0) g.pos_ned_m.x() += 50;
    return true;
  };
  h.start();
  for (int i = 0; i < 100; ++i) h.step(60.0, 60.0);  // initialise outside the count
  test::AllocationCounter counter;
  for (int i = 0; i < 2000; ++i) h.step(70.0, 50.0);  // includes rejections and events
  EXPECT_EQ(counter.count(), 0u);
}

TEST(NavEkf, NeesWithinChiSquareBoundsOverMonteCarloRuns) {
  // Bar-Shalom's consistency test: over N independent seeded runs the time-step average
  // NEES ε̄_k satisfies N·ε̄_k ~ χ²(6N) if the filter is consistent. We use N = 40 runs of
  // 100 s with waves on, and the two-sided 95 % interval of χ²(240)/40 = [4.98, 7.10].
  // A consistent filter has ~95 % of steps inside. We require ≥ 75 % and the time-average of
  // ε̄_k inside the interval: the wave forces are sums of sinusoids (coloured, and seen by the
  // accelerometers as well as the dynamics), not the white noise the filter assumes, so some
  // excursions on both sides are expected; the default noise parameters were tuned on seeds
  // other than these (1..5 above) and then checked here (measured figures: docs/validation.md).
  const auto def = vehicle("morvarid");
  constexpr int kRuns = 40;
  constexpr int kSteps = 5000;  // 100 s at 50 Hz
  std::vector<double> nees_sum(kSteps, 0.0);
  for (int run = 0; run < kRuns; ++run) {
    const auto seed = static_cast<std::uint64_t>(1000 + run);
    SimHarness h(def, waves(seed), sensors(seed));
    // The 6-state §2.2 filter (its current states off): the current filter has its own test.
    auto ekf_owner = make_ekf(def, {{"estimate_current", false}, {"use_doppler", false}});
    auto& ekf = *ekf_owner;
    h.add(ekf);
    h.start();
    for (int k = 0; k < kSteps; ++k) {
      const auto [p, s] = thrust_at(h.t_s());
      h.step(p, s);
      if (!ekf.filter().initialised()) {
        nees_sum[static_cast<std::size_t>(k)] += 6.0;
        continue;
      }
      const math::Vec<6> e = error_of(ekf.filter(), h.sim.truth()).head<6>();
      const math::Mat<6, 6> p6 = ekf.filter().covariance().topLeftCorner<6, 6>();
      nees_sum[static_cast<std::size_t>(k)] += e.dot(p6.ldlt().solve(e));
    }
  }
  const double lo = math::chi_square_quantile(0.025, 6.0 * kRuns) / kRuns;
  const double hi = math::chi_square_quantile(0.975, 6.0 * kRuns) / kRuns;
  int inside = 0;
  int counted = 0;
  double mean = 0.0;
  int below = 0;
  int above = 0;
  for (int k = 250; k < kSteps; ++k) {  // skip the first 5 s (initialisation)
    const double avg = nees_sum[static_cast<std::size_t>(k)] / kRuns;
    inside += (avg >= lo && avg <= hi) ? 1 : 0;
    below += avg < lo ? 1 : 0;
    above += avg > hi ? 1 : 0;
    mean += avg;
    ++counted;
  }
  mean /= counted;
  const double fraction = static_cast<double>(inside) / counted;
  std::cout << "[ measured ] EKF NEES: time-average " << mean << " (bounds " << lo << ".." << hi << "), "
            << 100.0 * fraction << " % of steps inside, " << below << " below, " << above << " above\n";
  EXPECT_GE(fraction, 0.75);
  EXPECT_GT(mean, lo);
  EXPECT_LT(mean, hi);
}

/// Waves and a current of `speed_mps` towards `towards_deg` that wanders as a random walk of
/// the filter's default intensity (q = 1e-5 (m/s)²/s: ~0.08 m/s change in ten minutes, a tidal
/// stream's pace), bounded to ±0.2 m/s about its mean.
drivers::SimulationConfig current_sea(std::uint64_t seed, double speed_mps, double towards_deg) {
  drivers::SimulationConfig c = waves(seed);
  const double a = math::deg_to_rad(towards_deg);
  c.current.mean_ned_mps = {speed_mps * std::cos(a), speed_mps * std::sin(a)};
  c.current.walk_sigma_mps_per_sqrt_s = std::sqrt(NavEkfConfig{}.q_current_m2_per_s3);
  return c;
}

/// Position and current RMS errors of the default (current-estimating) filter over one run of
/// `duration_s` on the manoeuvre below, scored after `settle_s`.
struct CurrentRun {
  double pos_rms_m = 0, current_rms_mps = 0;
};
CurrentRun run_in_current(std::uint64_t seed, double speed_mps, double towards_deg, double duration_s = 300.0,
                          double settle_s = 120.0) {
  const auto def = vehicle("morvarid");
  SimHarness h(def, current_sea(seed, speed_mps, towards_deg), sensors(seed));
  auto ekf = make_ekf(def);
  h.add(*ekf);
  h.start();
  double sp = 0, sc = 0;
  int n = 0;
  while (h.t_s() < duration_s) {
    // Straight, a turn, straight, the other way: the current seen from every side.
    const double t = std::fmod(h.t_s(), 150.0);
    h.step(t < 60.0 ? 60.0 : t < 80.0 ? 75.0 : t < 130.0 ? 60.0 : 45.0, t < 60.0 ? 60.0 : t < 80.0 ? 45.0 : t < 130.0 ? 60.0 : 75.0);
    if (h.t_s() > settle_s) {
      const auto e = error_of(ekf->filter(), h.sim.truth());
      sp += e.head<2>().squaredNorm();
      sc += e.tail<2>().squaredNorm();
      ++n;
    }
  }
  EXPECT_EQ(ekf->health().level, HealthLevel::Ok);
  return {std::sqrt(sp / n), std::sqrt(sc / n)};
}

TEST(NavEkf, EstimatesTheCurrentAndPositionInACurrent) {
  // Issue target: position error RMS ≤ 0.5 m, current error ≤ 0.05 m/s after convergence in
  // 0.2–0.5 m/s currents, with the same simulated sensors (GPS 1.5 m σ at 2 Hz, 0.1 s late).
  // Ten seeds over two speeds and directions; the bound holds for every run (not the mean).
  double worst_pos = 0, worst_cur = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const double speed = seed % 2 == 0 ? 0.2 : 0.5;
    const CurrentRun r = run_in_current(seed, speed, 37.0 * static_cast<double>(seed));
    worst_pos = std::max(worst_pos, r.pos_rms_m);
    worst_cur = std::max(worst_cur, r.current_rms_mps);
    EXPECT_LE(r.pos_rms_m, 0.5) << "seed " << seed;
    EXPECT_LE(r.current_rms_mps, 0.05) << "seed " << seed;
  }
  std::cout << "[ measured ] EKF with current, 10 runs: worst position RMS " << worst_pos << " m, worst current RMS "
            << worst_cur << " m/s\n";
}

TEST(NavEkf, SixStateFilterDriftsInACurrentAndTheCurrentStatesFixIt) {
  // The reason for the current states: the same run with them switched off.
  const auto def = vehicle("morvarid");
  SimHarness h(def, current_sea(4, 0.5, 90.0), sensors(4));
  auto six = make_ekf(def, {{"estimate_current", false}, {"use_doppler", false}});
  auto eight = make_ekf(def);
  h.add(*six);
  h.add(*eight);
  h.start();
  double s6 = 0, s8 = 0;
  int n = 0;
  while (h.t_s() < 200.0) {
    h.step(60.0, 60.0);
    if (h.t_s() > 100.0) {
      s6 += error_of(six->filter(), h.sim.truth()).head<2>().squaredNorm();
      s8 += error_of(eight->filter(), h.sim.truth()).head<2>().squaredNorm();
      ++n;
    }
  }
  const double rms6 = std::sqrt(s6 / n), rms8 = std::sqrt(s8 / n);
  std::cout << "[ measured ] 0.5 m/s beam current: position RMS 6-state " << rms6 << " m, with current " << rms8 << " m\n";
  EXPECT_GT(rms6, 1.0);
  EXPECT_LT(rms8, 0.5);
  EXPECT_FALSE(six->nav_state().current_valid);
  EXPECT_TRUE(eight->nav_state().current_valid);
}

TEST(NavEkf, CurrentFilterNeesWithinChiSquareBounds) {
  // As NeesWithinChiSquareBoundsOverMonteCarloRuns, for the 8-state filter in a 0.3 m/s
  // current that wanders as the filter's random walk: N = 30 runs of 200 s, the two-sided 95 %
  // interval of χ²(8N)/N, scored after 30 s. The current's intensity was checked on seeds
  // 3000.. (in a constant current the fixed-intensity filter is pessimistic about the current,
  // NEES ≈ 6.4). Over 200 s the adaptive intensity stays near its ceiling (the estimate's
  // windows fill at 100 and 300 s); the long runs below test it once it adapts.
  const auto def = vehicle("morvarid");
  constexpr int kRuns = 30;
  constexpr int kSteps = 10000;
  std::vector<double> nees_sum(kSteps, 0.0);
  for (int run = 0; run < kRuns; ++run) {
    const auto seed = static_cast<std::uint64_t>(2000 + run);
    SimHarness h(def, current_sea(seed, 0.3, 45.0 + 11.0 * run), sensors(seed));
    auto ekf = make_ekf(def);
    h.add(*ekf);
    h.start();
    for (int k = 0; k < kSteps; ++k) {
      const auto [p, s] = thrust_at(std::fmod(h.t_s(), 100.0));
      h.step(p, s);
      if (!ekf->filter().initialised()) {
        nees_sum[static_cast<std::size_t>(k)] += 8.0;
        continue;
      }
      const auto e = error_of(ekf->filter(), h.sim.truth());
      nees_sum[static_cast<std::size_t>(k)] += e.dot(ekf->filter().covariance().ldlt().solve(e));
    }
  }
  const double lo = math::chi_square_quantile(0.025, 8.0 * kRuns) / kRuns;
  const double hi = math::chi_square_quantile(0.975, 8.0 * kRuns) / kRuns;
  int inside = 0, counted = 0;
  double mean = 0.0;
  for (int k = 1500; k < kSteps; ++k) {
    const double avg = nees_sum[static_cast<std::size_t>(k)] / kRuns;
    inside += (avg >= lo && avg <= hi) ? 1 : 0;
    mean += avg;
    ++counted;
  }
  mean /= counted;
  const double fraction = static_cast<double>(inside) / counted;
  std::cout << "[ measured ] EKF with current, NEES: time-average " << mean << " (bounds " << lo << ".." << hi << "), "
            << 100.0 * fraction << " % of steps inside\n";
  EXPECT_GT(mean, lo);
  EXPECT_LT(mean, hi);
  EXPECT_GE(fraction, 0.85);
}

/// One long run of the default filter for the adaptive current noise: the manoeuvre of
/// run_in_current, `mean_at(t)` the current's mean from t on (NED, m/s), `walk` the random walk's
/// intensity ((m/s)²/s), scored from `score_from_s`. Returns the errors, the NEES at every step
/// (after initialisation; 8 before) and the intensity at the end.
struct LongRun {
  double pos_rms_m = 0, current_rms_mps = 0, intensity = 0;
  std::vector<double> nees;
};
LongRun run_long(std::uint64_t seed, double duration_s, double score_from_s, double walk,
                 const std::function<math::Vec2(double)>& mean_at, const ParamSet& params = {}) {
  const auto def = vehicle("morvarid");
  drivers::SimulationConfig c = waves(seed);
  c.current.mean_ned_mps = mean_at(0.0);
  c.current.walk_sigma_mps_per_sqrt_s = std::sqrt(walk);
  SimHarness h(def, c, sensors(seed));
  auto ekf = make_ekf(def, params);
  h.add(*ekf);
  h.start();
  LongRun out;
  double sp = 0, sc = 0;
  int n = 0;
  while (h.t_s() < duration_s) {
    const double t = std::fmod(h.t_s(), 150.0);
    h.sim.set_current_mean(mean_at(h.t_s()));
    h.step(t < 60.0 ? 60.0 : t < 80.0 ? 75.0 : t < 130.0 ? 60.0 : 45.0, t < 60.0 ? 60.0 : t < 80.0 ? 45.0 : t < 130.0 ? 60.0 : 75.0);
    if (!ekf->filter().initialised()) {
      out.nees.push_back(8.0);
      continue;
    }
    const auto e = error_of(ekf->filter(), h.sim.truth());
    out.nees.push_back(e.dot(ekf->filter().covariance().ldlt().solve(e)));
    if (h.t_s() > score_from_s) sp += e.head<2>().squaredNorm(), sc += e.tail<2>().squaredNorm(), ++n;
  }
  out.pos_rms_m = std::sqrt(sp / n), out.current_rms_mps = std::sqrt(sc / n);
  out.intensity = ekf->current_intensity();
  return out;
}

math::Vec2 towards(double speed_mps, double deg) {
  const double a = math::deg_to_rad(deg);
  return {speed_mps * std::cos(a), speed_mps * std::sin(a)};
}

TEST(NavEkf, AdaptiveCurrentNoiseStaysConsistentInACurrentWanderingAtTheOldIntensity) {
  // The adaptive intensity must not talk itself down in a stream that does change: 20 runs of
  // 1200 s in a 0.3 m/s current wandering at 1e-5 (m/s)²/s (the ceiling, the former fixed
  // value), NEES scored from 300 s (the long window full) against χ²(8N)/N's 95 % interval.
  constexpr int kRuns = 20;
  constexpr double kDuration = 1200.0, kFrom = 300.0;
  std::vector<double> sum;
  double worst_pos = 0, worst_cur = 0, mean_q = 0;
  for (int run = 0; run < kRuns; ++run) {
    const auto seed = static_cast<std::uint64_t>(4000 + run);
    const math::Vec2 mean = towards(0.3, 20.0 + 17.0 * run);
    const LongRun r = run_long(seed, kDuration, kFrom, 1e-5, [&](double) { return mean; });
    if (sum.empty()) sum.assign(r.nees.size(), 0.0);
    for (std::size_t k = 0; k < sum.size() && k < r.nees.size(); ++k) sum[k] += r.nees[k];
    worst_pos = std::max(worst_pos, r.pos_rms_m), worst_cur = std::max(worst_cur, r.current_rms_mps);
    mean_q += r.intensity / kRuns;
    EXPECT_LE(r.pos_rms_m, 0.5) << "run " << run;
    EXPECT_LE(r.current_rms_mps, 0.05) << "run " << run;
  }
  const double lo = math::chi_square_quantile(0.025, 8.0 * kRuns) / kRuns;
  const double hi = math::chi_square_quantile(0.975, 8.0 * kRuns) / kRuns;
  int inside = 0, counted = 0;
  double mean = 0;
  for (std::size_t k = static_cast<std::size_t>(kFrom * 50); k < sum.size(); ++k) {
    const double avg = sum[k] / kRuns;
    inside += (avg >= lo && avg <= hi) ? 1 : 0, mean += avg, ++counted;
  }
  mean /= counted;
  const double fraction = static_cast<double>(inside) / counted;
  std::cout << "[ measured ] adaptive current noise, wandering at 1e-5: NEES time-average " << mean << " (bounds " << lo
            << ".." << hi << "), " << 100.0 * fraction << " % of steps inside; worst position RMS " << worst_pos
            << " m, current RMS " << worst_cur << " m/s; intensity at the end, mean " << mean_q << "\n";
  EXPECT_GT(mean, lo);
  EXPECT_LT(mean, hi);
  EXPECT_GE(fraction, 0.85);
}

TEST(NavEkf, AdaptiveCurrentNoiseLowersThePositionErrorInASteadyCurrent) {
  // A steady 0.3 m/s stream: the estimate's increments show no change, the intensity falls to
  // its floor over the release time, and the position error with it (the current random walk
  // is what the position error was made of: σ ∝ q^(1/8) for the double integrator).
  double adaptive = 0, fixed = 0, worst_q = 0, worst_cur = 0;
  constexpr int kRuns = 10;
  for (int run = 0; run < kRuns; ++run) {
    const auto seed = static_cast<std::uint64_t>(4100 + run);
    const math::Vec2 mean = towards(0.3, 37.0 * run);
    const LongRun a = run_long(seed, 1800.0, 900.0, 0.0, [&](double) { return mean; });
    const LongRun f = run_long(seed, 1800.0, 900.0, 0.0, [&](double) { return mean; }, {{"adaptive_current_noise", false}});
    adaptive += a.pos_rms_m * a.pos_rms_m / kRuns, fixed += f.pos_rms_m * f.pos_rms_m / kRuns;
    worst_q = std::max(worst_q, a.intensity), worst_cur = std::max(worst_cur, a.current_rms_mps);
    EXPECT_LE(a.current_rms_mps, 0.05) << "run " << run;
  }
  adaptive = std::sqrt(adaptive), fixed = std::sqrt(fixed);
  std::cout << "[ measured ] steady current, 900-1800 s: position RMS adaptive " << adaptive << " m, fixed " << fixed
            << " m; intensity at the end, worst " << worst_q << ", current RMS worst " << worst_cur << " m/s\n";
  EXPECT_LT(adaptive, 0.8 * fixed);
  EXPECT_LE(worst_q, 1e-6);
}

TEST(NavEkf, AdaptiveCurrentNoiseFollowsAStreamThatBeginsToChange) {
  // Steady for 900 s (the intensity at its floor), then the stream turns and strengthens by
  // 0.2 m/s over 300 s (a crossing into a river plume, faster than any tide) and wanders at
  // the old intensity from then on: the targets (position ≤ 0.5 m, current ≤ 0.05 m/s)
  // hold over the change.
  double worst_pos = 0, worst_cur = 0;
  for (int run = 0; run < 10; ++run) {
    const auto seed = static_cast<std::uint64_t>(4200 + run);
    const math::Vec2 from = towards(0.3, 45.0 * run), to = towards(0.45, 45.0 * run + 30.0);
    const auto mean_at = [&](double t) { return from + (to - from) * std::clamp((t - 900.0) / 300.0, 0.0, 1.0); };
    const LongRun r = run_long(seed, 1800.0, 120.0, 0.0, mean_at);
    worst_pos = std::max(worst_pos, r.pos_rms_m), worst_cur = std::max(worst_cur, r.current_rms_mps);
    EXPECT_LE(r.pos_rms_m, 0.5) << "run " << run;
    EXPECT_LE(r.current_rms_mps, 0.05) << "run " << run;
  }
  std::cout << "[ measured ] a stream that changes by 0.2 m/s over 300 s after 900 s steady: worst position RMS "
            << worst_pos << " m, current RMS " << worst_cur << " m/s\n";
}

TEST(NavEkf, SnapshotRestoresStateAndCovarianceExactlyAndRefusesAMisfit) {
  const auto def = vehicle("morvarid");
  SimHarness h(def, waves(2), sensors(2));
  auto a_owner = make_ekf(def);
  auto& a = *a_owner;
  h.add(a);
  h.start();
  while (h.t_s() < 60.0) {
    const auto [p, s] = thrust_at(h.t_s());
    h.step(p, s);
  }
  const TaskSnapshot snap = a.snapshot();
  EXPECT_EQ(snap.version, 2u);
  EXPECT_EQ(snap.values.size(), 2u + 8 + 64 + 4 + 4 + 2 + 4 + 4 + 3 + 4 + 4);  // + the smoothed output

  auto b_owner = make_ekf(def);
  auto& b = *b_owner;
  EXPECT_EQ(b.restore(snap), RestoreResult::NotRunning);
  ASSERT_TRUE(b.start(math::Time{}));
  TaskSnapshot short_one = snap;
  short_one.values.pop_back();
  EXPECT_EQ(b.restore(short_one), RestoreResult::WrongSize);
  TaskSnapshot other = snap;
  other.version = 1;  // before the smoothed output
  EXPECT_EQ(b.restore(other), RestoreResult::WrongVersion);
  TaskSnapshot negative = snap;
  negative.values[2 + 8] = -1.0;  // P(0, 0)
  EXPECT_EQ(b.restore(negative), RestoreResult::BadValue);
  EXPECT_FALSE(b.filter().initialised());  // every refusal left it as started

  ASSERT_EQ(b.restore(snap), RestoreResult::Ok);
  EXPECT_EQ(b.snapshot(), snap);
  EXPECT_EQ(b.filter().state(), a.filter().state());
  EXPECT_EQ(b.filter().covariance(), a.filter().covariance());
  // Both predict alike from there: the same estimate, bit for bit.
  const math::Time later = b.filter().time() + std::chrono::milliseconds(100);
  a.update(later, std::chrono::milliseconds(100));
  b.update(later, std::chrono::milliseconds(100));
  EXPECT_EQ(b.nav_state().pos_ned_m, a.nav_state().pos_ned_m);
  EXPECT_EQ(b.nav_state().pos_sigma_m, a.nav_state().pos_sigma_m);
}

}  // namespace
}  // namespace gannet::tasks
