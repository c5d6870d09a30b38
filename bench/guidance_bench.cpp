// One guidance + control + allocation cycle of the onboard loop (issue 4: well under 2 µs),
// and each law's update on its own. The navigation input moves every iteration so no branch
// is frozen; the path is the 2.9 km survey of REFERENCE.md §2.3.
#include <benchmark/benchmark.h>

#include <cmath>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/tasks/dlqr.hpp"
#include "gannet/tasks/docking_guidance.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "gannet/tasks/intercept_guidance.hpp"
#include "gannet/tasks/los_guidance.hpp"
#include "gannet/tasks/obstacle_avoidance.hpp"
#include "gannet/tasks/search_ball_guidance.hpp"
#include "gannet/tasks/serret_frenet_guidance.hpp"
#include "gannet/tasks/speed_controller.hpp"
#include "gannet/tasks/target_tracker.hpp"
#include "gannet/tasks/thrust_allocation.hpp"

namespace {

using namespace gannet;

constexpr auto kPeriod = std::chrono::milliseconds(20);

math::NavState nav_at(int i) {
  math::NavState n;
  n.valid = true;
  const double s = 0.02 * (i % 35000);  // stays on the first 700 m line
  n.pos_ned_m = {1.5 * std::sin(0.05 * s), s};  // along the first line, weaving ±1.5 m
  n.heading_rad = math::kPi / 2 + 0.05 * std::cos(0.05 * s);
  n.yaw_rate_rps = 0.002;
  n.vel_water_body_mps = {1.0, 0.02};
  n.vel_ned_mps = math::body_to_ned({1.0, 0.02}, n.heading_rad);
  return n;
}

struct Stack {
  drivers::VehicleDefinition def = drivers::load_builtin_vehicle("morvarid").vehicle.value();
  tasks::HeadingController heading{def.hull, def.thrusters};
  tasks::SpeedController speed{def.hull, def.thrusters};
  tasks::ThrustAllocation allocation{def.hull, def.thrusters};
  tasks::ObstacleAvoidance avoid;
  tasks::Obstacle obstacles[2] = {{1, {0.0, 400.0}, 70.0, {0.0, 0.0}}, {2, {150.0, 400.0}, 100.0, {0.0, 0.0}}};
  Stack() {
    for (tasks::SystemTask* t : std::initializer_list<tasks::SystemTask*>{&heading, &speed, &allocation, &avoid}) {
      (void)t->configure({});
      t->start(math::Time{});
    }
  }
  void run(const tasks::GuidanceCommand& law_cmd, const math::NavState& n, math::Time t) {
    avoid.set_nav(n);
    avoid.set_obstacles(obstacles, 2);
    avoid.set_command(law_cmd);
    avoid.update(t, kPeriod);
    heading.set_nav(n);
    heading.set_command(avoid.command());
    heading.update(t, kPeriod);
    speed.set_nav(n);
    speed.set_command(avoid.command());
    speed.update(t, kPeriod);
    allocation.set_demand(avoid.command(), {t, speed.wrench().surge_n, heading.wrench().yaw_nm});
    allocation.update(t, kPeriod);
  }
};

template <class Law>
void BM_Cycle(benchmark::State& state) {
  Stack stack;
  Law law;
  (void)law.configure({});
  (void)law.set_path(tasks::make_survey_path({{0.0, 0.0}, math::kPi / 2}));
  law.start(math::Time{});
  int i = 0;
  for (auto _ : state) {
    const math::NavState n = nav_at(i);
    const math::Time t = math::time_at(0.02 * i);
    law.set_nav(n);
    law.update(t, kPeriod);
    stack.run(law.command(), n, t);
    benchmark::DoNotOptimize(stack.allocation.command());
    ++i;
  }
}
BENCHMARK_TEMPLATE(BM_Cycle, tasks::LosGuidance)->Name("cycle/ilos+avoid+heading+speed+allocation");
BENCHMARK_TEMPLATE(BM_Cycle, tasks::SerretFrenetGuidance)->Name("cycle/serret_frenet+avoid+heading+speed+allocation");
BENCHMARK_TEMPLATE(BM_Cycle, tasks::SearchBallGuidance)->Name("cycle/search_ball+avoid+allocation");

void BM_ControllersOnly(benchmark::State& state) {
  Stack stack;
  tasks::GuidanceCommand cmd;
  cmd.mode = tasks::GuidanceCommand::Mode::Setpoint;
  cmd.speed_mps = 1.0;
  int i = 0;
  for (auto _ : state) {
    cmd.heading_rad = 1.5 + 0.01 * std::sin(0.1 * i);
    const math::NavState n = nav_at(i);
    const math::Time t = math::time_at(0.02 * i);
    stack.heading.set_nav(n);
    stack.heading.set_command(cmd);
    stack.heading.update(t, kPeriod);
    stack.speed.set_nav(n);
    stack.speed.set_command(cmd);
    stack.speed.update(t, kPeriod);
    stack.allocation.set_demand(cmd, {t, stack.speed.wrench().surge_n, stack.heading.wrench().yaw_nm});
    stack.allocation.update(t, kPeriod);
    benchmark::DoNotOptimize(stack.allocation.command());
    ++i;
  }
}
BENCHMARK(BM_ControllersOnly)->Name("control/heading+speed+allocation");

void BM_TrackerRangeAngle(benchmark::State& state) {
  tasks::TargetTracker tr;
  (void)tr.configure({});
  tr.start(math::Time{});
  int i = 0;
  for (auto _ : state) {
    const math::Time t = math::time_at(0.1 * i);
    tasks::TargetObservation o = tasks::observe({0, 0, 10}, {1000.0 - 2.0 * (i % 400), 200.0, 50.0}, t);
    tr.push(o);
    tr.update(t, std::chrono::milliseconds(100));
    benchmark::DoNotOptimize(tr.position_ned_m());
    ++i;
  }
}
BENCHMARK(BM_TrackerRangeAngle)->Name("intercept/tracker_range_angle_update");

void BM_InterceptPn(benchmark::State& state) {
  tasks::InterceptGuidance g;
  (void)g.configure({{"law", std::string("pn")}});
  g.start(math::Time{});
  math::KinematicState3D own;
  own.speed_mps = 20.0;
  int i = 0;
  for (auto _ : state) {
    own.heading_rad = 0.001 * (i % 1000);
    g.set_own(own);
    g.set_target({800.0, 50.0 + 0.01 * (i % 100), -30.0}, {-40.0, 2.0, 0.5});
    g.update(math::time_at(0.1 * i), std::chrono::milliseconds(100));
    benchmark::DoNotOptimize(g.command());
    ++i;
  }
}
BENCHMARK(BM_InterceptPn)->Name("intercept/pn_update");

void BM_Docking(benchmark::State& state) {
  tasks::DockingGuidance d;
  (void)d.configure({});
  d.start(math::Time{});
  math::KinematicState3D own;
  own.speed_mps = 2.0;
  int i = 0;
  for (auto _ : state) {
    own.pos_ned_m = {0.01 * (i % 1000), -30.0, 0.0};
    d.set_own(own);
    d.set_platform({100.0, 0.0, 0.0}, {1.0, 0.0, 0.0});
    d.update(math::time_at(0.1 * i), std::chrono::milliseconds(100));
    benchmark::DoNotOptimize(d.command());
    ++i;
  }
}
BENCHMARK(BM_Docking)->Name("dock/update");

void BM_DlqrDesign(benchmark::State& state) {
  math::Mat<6, 6> f;
  math::Mat<6, 3> h;
  tasks::double_integrator_3d(1.0, f, h);
  math::Vec<6> q;
  q << 500, 500, 500, 0, 0, 0;
  const math::Mat<6, 6> qm = q.asDiagonal();
  const math::Mat3 r = math::Mat3::Identity();
  for (auto _ : state) {
    auto res = tasks::solve_dlqr<6, 3>(f, h, qm, r);
    benchmark::DoNotOptimize(res);
  }
}
BENCHMARK(BM_DlqrDesign)->Name("design/dlqr_6x3_doubling");

}  // namespace

BENCHMARK_MAIN();
