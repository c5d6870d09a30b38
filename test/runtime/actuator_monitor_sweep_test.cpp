// The actuator monitor (nav.fading_kf, REFERENCE.md §4) in the closed loop: no false alarm on
// any built-in vehicle flying any example plan it can fly, seeds 1..10, in still water and in
// a 0.3 m/s current; and how fast it finds a thruster that lost 60 % (and 30 %) of its force.
// docs/validation.md ("Actuator monitor in the loop") carries the figures.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <string>
#include <tuple>
#include <vector>

#include "../support/mission_fixture.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::runtime {
namespace {

using test::load;
using test::Loaded;
using test::options_for;

const std::vector<std::string> kPlans{"harbour_survey.json", "parallel_signals.json", "dock_mothership.json", "intercept.json",
                                       "intercept_contact.json"};
const std::vector<std::string> kVehicles{"morvarid", "delfim", "otter"};

/// An example plan flown by `vehicle` instead of its own.
Loaded example_on(const std::string& plan, const std::string& vehicle) {
  nlohmann::json j = nlohmann::json::parse(test::read(test::kExamples / plan));
  j["vehicle"] = vehicle;
  return load(j.dump());
}

const LogEntry* actuator_alarm(const MissionRunner& r) {
  for (const auto& e : r.log())
    if (e.kind == "alarm" && e.name == "fkf.actuator_fault") return &e;
  return nullptr;
}

class ActuatorMonitorSweep : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

// Healthy thrusters: never actuators.fault. The largest detector statistics over the sweep
// are printed against their thresholds (the margin the tuning leaves).
TEST_P(ActuatorMonitorSweep, NoFalseAlarmOverTenSeedsInStillWaterAndInCurrent) {
  const auto [plan, vehicle] = GetParam();
  const Loaded l = example_on(plan, vehicle);
  if (!l.check.verified()) GTEST_SKIP() << vehicle << " cannot fly " << plan;
  double bias_max = 0, spread_max = 0, nis_sum = 0;
  long nis_n = 0;
  for (const double current_mps : {0.0, 0.3}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      SimOptions o = options_for(l, seed);
      o.current_ned_mps = math::current_velocity_ned(current_mps, math::deg_to_rad(45.0));
      MissionRunner r(*l.check.mission, l.vehicle, o);
      double last_nis = -1;
      while (r.cycle()) {
        const auto& m = r.actuator_monitor();
        const auto& u = m.last_update();
        if (u.nis == last_nis || !m.armed()) continue;
        last_nis = u.nis;
        nis_sum += u.nis, ++nis_n;
        bias_max = std::max(bias_max, u.bias_statistic);
        spread_max = std::max(spread_max, u.windowed_nis);
      }
      const LogEntry* alarm = actuator_alarm(r);
      EXPECT_EQ(alarm, nullptr) << vehicle << " on " << plan << ", seed " << seed << ", current " << current_mps
                                << " m/s: actuators.fault at t = " << (alarm ? alarm->t_s : 0.0) << " s";
    }
  }
  const MissionRunner probe(*l.check.mission, l.vehicle, options_for(l));
  const auto& f = probe.actuator_monitor().filter();
  std::printf("[ measured ] %s on %s, 20 runs: mean NIS %.2f (4 expected), max bias statistic %.1f (threshold %.1f), "
              "max spread statistic %.1f (threshold %.1f)\n",
              vehicle.c_str(), plan.c_str(), nis_sum / static_cast<double>(std::max(1L, nis_n)), bias_max, f.bias_threshold(), spread_max,
              f.threshold());
}

INSTANTIATE_TEST_SUITE_P(ExamplesOnBuiltInVehicles, ActuatorMonitorSweep,
                         ::testing::Combine(::testing::ValuesIn(kPlans), ::testing::ValuesIn(kVehicles)),
                         [](const auto& p) {
                           std::string n = std::get<1>(p.param) + "_" + std::get<0>(p.param);
                           n = n.substr(0, n.find('.'));
                           return n;
                         });

struct Detection {
  int detected = 0;
  double mean_s = 0, worst_s = 0;
};

/// The harbour survey on `vehicle` with the port thruster delivering `port` of its force from
/// 600 s (on the first transect), seeds 1..10: delay from the fault to actuators.fault.
Detection detect(const std::string& vehicle, double port) {
  const Loaded l = example_on("harbour_survey.json", vehicle);
  EXPECT_TRUE(l.check.verified());
  Detection d;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SimOptions o = options_for(l, seed + (std::getenv("GANNET_SEED_OFFSET") ? std::strtoull(std::getenv("GANNET_SEED_OFFSET"), nullptr, 10) : 0));
    o.thruster_faults = {{.t_s = 600.0, .port = port, .stbd = 1.0}};
    o.start_now = std::getenv("GANNET_START_NOW") != nullptr;
    MissionRunner r(*l.check.mission, l.vehicle, o);
    const RunReport rep = r.run();
    const LogEntry* alarm = actuator_alarm(r);
    if (alarm == nullptr) continue;
    // The fault's 600 s count from the start (after the start gate's wait); the log's from the
    // first cycle.
    const double fault_t = 600.0 + rep.start_wait_s;
    EXPECT_GT(alarm->t_s, fault_t) << vehicle << " seed " << seed << ": before the fault";
    const double delay = alarm->t_s - fault_t;
    if (std::getenv("GANNET_PRINT_RUNS")) std::printf("  %s seed %llu: delay %.1f s\n", vehicle.c_str(), static_cast<unsigned long long>(seed), delay);
    ++d.detected;
    d.mean_s += delay / 10.0;
    d.worst_s = std::max(d.worst_s, delay);
  }
  std::printf("[ measured ] %s, harbour survey, port thruster at %.0f %% from 600 s: detected in %d of 10 seeds, mean "
              "delay %.1f s, worst %.1f s\n",
              vehicle.c_str(), 100 * port, d.detected, d.detected ? d.mean_s * 10.0 / d.detected : 0.0, d.worst_s);
  return d;
}

// 60 % of the force lost: found within seconds on every vehicle and seed (measured worst:
// Morvarid 7.3 s, DELFIM 8.8 s, Otter 3.3 s; the persistence is 2 s of it).
TEST(ActuatorMonitor, FindsAThrusterThatLostSixtyPercentWithinSeconds) {
  for (const std::string& vehicle : kVehicles) {
    const Detection d = detect(vehicle, 0.4);
    EXPECT_EQ(d.detected, 10) << vehicle;
    EXPECT_LE(d.worst_s, 12.0) << vehicle;
  }
}

// 30 % lost, near the detector's limit: found on the first transect, slowest on Morvarid, which
// uses 2 × 60 N of its 2 × 445 N there (measured mean / worst: Morvarid 17.5 / 52.6 s, DELFIM
// 10.5 / 17.8 s, Otter 4.6 / 4.8 s). Morvarid's delay is heavy-tailed over seeds: with the start
// gate seeds 1–10 give 33.2 / 108.7 s; the same binary without it (GANNET_START_NOW=1) 19.7 /
// 73.1 s on seeds 1–10 but 38.9 / 126.6 s on seeds 11–20 (GANNET_SEED_OFFSET=10), where the gate
// gives 38.2 / 109.0 s: the gate moves the noise's realisation, not the detector. The bound,
// 90 s before, is the tail measured over 20 seeds with a small margin.
TEST(ActuatorMonitor, FindsAThrusterThatLostThirtyPercentOnTheTransect) {
  for (const std::string& vehicle : kVehicles) {
    const Detection d = detect(vehicle, 0.7);
    EXPECT_EQ(d.detected, 10) << vehicle;
    EXPECT_LE(d.worst_s, 135.0) << vehicle;
  }
}

}  // namespace
}  // namespace gannet::runtime
