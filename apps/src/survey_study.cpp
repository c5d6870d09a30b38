#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "gannet/drivers/simulated_sensors.hpp"
#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/tasks/complementary_navigation_task.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "gannet/tasks/los_guidance.hpp"
#include "gannet/tasks/obstacle_avoidance.hpp"
#include "gannet/tasks/search_ball_guidance.hpp"
#include "gannet/tasks/serret_frenet_guidance.hpp"
#include "gannet/tasks/speed_controller.hpp"
#include "gannet/tasks/thrust_allocation.hpp"
#include "studies.hpp"

namespace gannet::apps {
namespace {

constexpr std::chrono::milliseconds kStep{20};
constexpr double kLineSpacing = 150.0;
constexpr double kLineLength = 800.0;
constexpr double kZoneMargin = 80.0;   // m beyond an obstacle's edge, along the line, counted as its zone
constexpr double kCaptureLength = 100.0;  // m at the start of line 1: capture of the 10 m initial offset
constexpr double kHullRadius = 1.9;    // Morvarid hull 3.8 m long: a disc of L/2 covers it

std::unique_ptr<tasks::PathFollower> make_law(const SurveyConfig& c) {
  std::unique_ptr<tasks::PathFollower> law;
  tasks::ParamSet p;
  if (c.law == "search-ball") {
    law = std::make_unique<tasks::SearchBallGuidance>();
    p["faithful_end"] = c.faithful_end;
  } else {
    if (c.law == "serret-frenet") law = std::make_unique<tasks::SerretFrenetGuidance>();
    else law = std::make_unique<tasks::LosGuidance>();
    // The study's obstacle avoidance steers after the path law; the capture law (which slows
    // the vehicle by the path law's heading error) would slow it in front of the obstacle,
    // where the avoidance's thrust offsets then drive it in (docs/validation.md). Off here.
    p["corner_radius_m"] = 0.0;
  }
  if (!law->configure(p).empty()) return nullptr;
  return law;
}

struct Accumulator {
  double sum2 = 0.0;
  double max = 0.0;
  long n = 0;
  void add(double e) {
    sum2 += e * e;
    max = std::max(max, std::abs(e));
    ++n;
  }
  double rms() const { return n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0; }
};

}  // namespace

SurveyResult run_survey_study(const SurveyConfig& c) {
  SurveyResult r;
  const drivers::VehicleDefinition def = drivers::load_builtin_vehicle("morvarid").vehicle.value();
  drivers::SimulationConfig sim_cfg;
  sim_cfg.current.mean_ned_mps = math::current_velocity_ned(c.current_speed_mps, c.current_towards_rad);
  // The sea state the navigation filters were tuned in (bounded waves: 15 N, 15 N, 10 N·m).
  sim_cfg.disturbance.max_wrench = {15.0, 15.0, 10.0};
  sim_cfg.seed = c.seed;
  drivers::SensorSuiteConfig sensor_cfg;
  sensor_cfg.gps.sigma_m = c.gps_sigma_m;
  sensor_cfg.seed = c.seed;
  drivers::SimulatedVehicle sim(def, sim_cfg);
  drivers::SimulatedSensorSuite sensors(sensor_cfg);

  // REFERENCE.md §2.3: three 800 m lines 150 m apart joined by U-turns at 1 m/s. Lines run
  // east (the seed's ψ = 0 is east), the turns go north; 0.8 × speed in the turns.
  tasks::SurveySpec spec;
  spec.line_heading_rad = math::kPi / 2;
  spec.line_length_m = kLineLength;
  spec.line_spacing_m = kLineSpacing;
  spec.lines = 3;
  spec.first_turn_to_port = true;
  spec.line_speed_mps = c.speed_mps;
  spec.turn_speed_mps = 0.8 * c.speed_mps;
  const tasks::Path path = tasks::make_survey_path(spec);

  // Obstacles 70 m and 100 m wide centred on the first and second lines at mid-line.
  std::vector<tasks::Obstacle> obstacles;
  if (c.obstacles) {
    obstacles.push_back({1, {0.0, 400.0}, 70.0, {0.0, 0.0}});
    obstacles.push_back({2, {kLineSpacing, 400.0}, 100.0, {0.0, 0.0}});
  }

  tasks::ComplementaryNavigationTask nav;
  auto law = make_law(c);
  tasks::ObstacleAvoidance avoid;
  tasks::HeadingController heading(def.hull, def.thrusters);
  tasks::SpeedController speed(def.hull, def.thrusters);
  tasks::ThrustAllocation allocation(def.hull, def.thrusters);
  if (!law || !nav.configure({}).empty() || !avoid.configure({}).empty() || !heading.configure({}).empty() ||
      !speed.configure({}).empty() || !allocation.configure({}).empty() || !law->set_path(path)) {
    return r;
  }
  // Seed 000 starts the boat 10 m off the first line (x0 = [0, 10, 0, 1, 0, 0]).
  sim.reset(math::Time{}, {{10.0, 0.0}, math::kPi / 2, {c.speed_mps, 0.0, 0.0}});
  const math::Time t0 = sim.truth().stamp;
  for (tasks::SystemTask* t : std::initializer_list<tasks::SystemTask*>{&nav, law.get(), &avoid, &heading, &speed, &allocation}) {
    t->start(t0);
  }
  tasks::PathTracker truth_tracker;
  Accumulator line, turn, zone;
  r.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  double done_at = -1.0;
  double distance_after_done = 0.0;
  double thrust_after_done = 0.0;
  long steps_after_done = 0;
  double distance = 0.0;
  math::ThrusterCommand cmd{t0, 0.0, 0.0};
  bool first = true;
  for (;;) {
    const double t = math::seconds_since_epoch(sim.truth().stamp);
    if (done_at < 0.0 && t > c.time_limit_s) break;
    if (done_at >= 0.0 && t > done_at + 60.0) break;
    const math::Vec2 before = sim.truth().pos_ned_m;
    nav.push(cmd);
    sim.step(cmd, kStep);
    sensors.sample(sim.truth());
    const math::Time now = sim.truth().stamp;
    math::GpsFix g;
    math::HeadingSample h;
    math::ImuSample m;
    math::DopplerSample d;
    while (sensors.pop_gps(now, g)) nav.push(g);
    while (sensors.pop_heading(now, h)) nav.push(h);
    while (sensors.pop_imu(now, m)) nav.push(m);
    while (sensors.pop_doppler(now, d)) nav.push(d);
    const math::Duration dt = first ? math::Duration::zero() : math::Duration(kStep);
    first = false;
    nav.update(now, kStep);
    const math::NavState& ns = nav.nav_state();
    law->set_nav(ns);
    law->update(now, dt);
    avoid.set_nav(ns);
    avoid.set_obstacles(obstacles.data(), obstacles.size());
    avoid.set_command(law->command());
    avoid.update(now, dt);
    const tasks::GuidanceCommand& gc = avoid.command();
    r.emergency_stop = r.emergency_stop || avoid.emergency();
    heading.set_nav(ns);
    heading.set_command(gc);
    heading.update(now, dt);
    speed.set_nav(ns);
    speed.set_command(gc);
    speed.update(now, dt);
    allocation.set_demand(gc, {now, speed.wrench().surge_n, heading.wrench().yaw_nm});
    allocation.update(now, dt);
    cmd = allocation.command();

    // Scoring on the truth.
    const math::Vec2 p = sim.truth().pos_ned_m;
    const double step_len = (p - before).norm();
    distance += step_len;
    for (const tasks::Obstacle& o : obstacles) {
      r.min_obstacle_clearance_m =
          std::min(r.min_obstacle_clearance_m, (p - o.centre_ned_m).norm() - 0.5 * o.width_m - kHullRadius);
    }
    {
      tasks::TaskEvent ev;
      while (law->poll_event(ev)) {
        if (ev.kind == tasks::TaskEventKind::Done && done_at < 0.0) {
          done_at = math::seconds_since_epoch(ev.time);
          r.completed = true;
          r.time_s = done_at;
          r.mean_speed_mps = distance / std::max(1.0, done_at);
        }
      }
    }
    if (done_at >= 0.0) {
      distance_after_done += step_len;
      thrust_after_done += std::abs(cmd.port_n) + std::abs(cmd.stbd_n);
      ++steps_after_done;
      continue;
    }
    const tasks::PathProgress pr = truth_tracker.update(path, p, 0.0, 2.0);
    if (pr.on_turn) {
      turn.add(pr.cross_track_m);
      continue;
    }
    bool in_zone = false;
    for (const tasks::Obstacle& o : obstacles) {
      in_zone = in_zone || (std::abs(p.x() - o.centre_ned_m.x()) < 0.5 * kLineSpacing &&
                            std::abs(p.y() - o.centre_ned_m.y()) < 0.5 * o.width_m + kZoneMargin);
    }
    const bool capture = pr.along_path_m < kCaptureLength;
    if (in_zone) zone.add(pr.cross_track_m);
    else if (!capture) line.add(pr.cross_track_m);
  }
  r.line_rms_m = line.rms();
  r.line_max_m = line.max;
  r.turn_rms_m = turn.rms();
  r.turn_max_m = turn.max;
  r.obstacle_zone_max_m = zone.max;
  r.end_drift_m = distance_after_done;
  r.end_mean_thrust_n = steps_after_done > 0 ? thrust_after_done / static_cast<double>(steps_after_done) : 0.0;
  return r;
}

}  // namespace gannet::apps
