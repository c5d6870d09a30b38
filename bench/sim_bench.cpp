// Simulator and navigation-filter costs (docs/performance.md, "Simulator and filters").
// Budget from issue 3: a full estimation + model cycle well under 5 µs, so that one hour at
// 50 Hz (180 000 cycles) simulates in under a second.

#include <benchmark/benchmark.h>

#include "gannet/drivers/simulated_sensors.hpp"
#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/tasks/complementary_filter.hpp"
#include "gannet/tasks/complementary_navigation_task.hpp"
#include "gannet/tasks/ekf_navigation_task.hpp"
#include "gannet/tasks/fading_filter_task.hpp"
#include "gannet/tasks/nav_ekf.hpp"

namespace {

using namespace gannet;
using std::chrono::milliseconds;

const drivers::VehicleDefinition& morvarid() {
  static const drivers::VehicleDefinition v = drivers::load_builtin_vehicle("morvarid").vehicle.value();
  return v;
}

drivers::SimulationConfig waves() {
  drivers::SimulationConfig c;
  c.disturbance.max_wrench = {15.0, 15.0, 10.0};
  return c;
}

// One 20 ms control period of the vehicle model: 2 RK4 sub-steps of 10 ms (8 states,
// 4 derivative evaluations each, with thruster lag, current and wave forces).
void BM_ModelStep20ms(benchmark::State& state) {
  drivers::SimulatedVehicle sim(morvarid(), waves());
  for (auto _ : state) {
    sim.step({sim.truth().stamp, 70.0, 50.0}, milliseconds(20));
    benchmark::DoNotOptimize(sim.truth().pos_ned_m.data());
  }
}
BENCHMARK(BM_ModelStep20ms);

tasks::NavEkf make_ekf() {
  tasks::NavEkf ekf(morvarid().hull, morvarid().thrusters);
  tasks::NavEkf::State x0;
  x0 << 0.0, 10.0, 0.0, 1.0, 0.0, 0.0;  // REFERENCE.md §2.2 example initial state
  ekf.initialise(math::Time{}, x0, tasks::NavEkf::Covariance::Identity());
  ekf.set_command({math::Time{}, 60.0, 60.0});
  return ekf;
}

// EKF predict over 20 ms (one Euler step with the analytic Jacobian) + one GPS update.
void BM_EkfPredictGpsUpdate(benchmark::State& state) {
  auto ekf = make_ekf();
  math::Time t{};
  for (auto _ : state) {
    t += milliseconds(20);
    ekf.predict_to(t);
    math::GpsFix fix;
    fix.stamp = t - milliseconds(100);
    fix.pos_ned_m = ekf.state().head<2>();
    benchmark::DoNotOptimize(ekf.update_gps(fix));
  }
}
BENCHMARK(BM_EkfPredictGpsUpdate);

// EKF predict over 20 ms + one IMU update (3-D: gyro + accelerometers through the model).
void BM_EkfPredictImuUpdate(benchmark::State& state) {
  auto ekf = make_ekf();
  math::Time t{};
  for (auto _ : state) {
    t += milliseconds(20);
    ekf.predict_to(t);
    math::ImuSample s;
    s.stamp = t;
    benchmark::DoNotOptimize(ekf.update_imu(s));
  }
}
BENCHMARK(BM_EkfPredictImuUpdate);

// One complementary-filter step (REFERENCE.md §1.1): a Doppler step, and the GPS correction
// on every other step as in the 2 Hz / 4 Hz design.
void BM_ComplementaryFilterStep(benchmark::State& state) {
  tasks::ComplementaryFilter cf;
  cf.initialise(math::Time{}, math::Vec2::Zero(), 2.25, 0.25);
  math::Time t{};
  int k = 0;
  for (auto _ : state) {
    t += milliseconds(250);
    math::DopplerSample d;
    d.stamp = t;
    d.vel_water_body_mps = {1.5, 0.02};
    cf.step(d, 0.3);
    if (++k % 2 == 0) {
      math::GpsFix g;
      g.stamp = t;
      g.pos_ned_m = cf.position();
      benchmark::DoNotOptimize(cf.update_gps(g));
    }
    benchmark::DoNotOptimize(cf.state().data());
  }
}
BENCHMARK(BM_ComplementaryFilterStep);

// A full 50 Hz cycle: model step, sensor sampling and delivery, and the EKF, complementary
// and fading filter tasks each consuming the period's samples and publishing a NavState.
void BM_FullCycleModelSensorsThreeFilters(benchmark::State& state) {
  const auto& def = morvarid();
  drivers::SimulatedVehicle sim(def, waves());
  drivers::SimulatedSensorSuite sensors;
  tasks::EkfNavigationTask ekf(def.hull, def.thrusters);
  tasks::ComplementaryNavigationTask cf;
  tasks::FadingFilterTask fkf(def.hull, def.thrusters);
  tasks::NavigationFilter* filters[] = {&ekf, &cf, &fkf};
  for (auto* f : filters) {
    (void)f->configure({});
    f->start(math::Time{});
  }
  for (auto _ : state) {
    const math::ThrusterCommand cmd{sim.truth().stamp, 70.0, 50.0};
    for (auto* f : filters) f->push(cmd);
    sim.step(cmd, milliseconds(20));
    sensors.sample(sim.truth());
    const math::Time now = sim.truth().stamp;
    math::GpsFix g;
    math::HeadingSample h;
    math::ImuSample m;
    math::DopplerSample d;
    while (sensors.pop_gps(now, g)) for (auto* f : filters) f->push(g);
    while (sensors.pop_heading(now, h)) for (auto* f : filters) f->push(h);
    while (sensors.pop_imu(now, m)) for (auto* f : filters) f->push(m);
    while (sensors.pop_doppler(now, d)) for (auto* f : filters) f->push(d);
    for (auto* f : filters) f->update(now, milliseconds(20));
    benchmark::DoNotOptimize(ekf.nav_state().pos_ned_m.data());
  }
}
BENCHMARK(BM_FullCycleModelSensorsThreeFilters);

// The same cycle with the EKF only (the filter a typical mission runs).
void BM_FullCycleModelSensorsEkf(benchmark::State& state) {
  const auto& def = morvarid();
  drivers::SimulatedVehicle sim(def, waves());
  drivers::SimulatedSensorSuite sensors;
  tasks::EkfNavigationTask ekf(def.hull, def.thrusters);
  (void)ekf.configure({});
  ekf.start(math::Time{});
  for (auto _ : state) {
    const math::ThrusterCommand cmd{sim.truth().stamp, 70.0, 50.0};
    ekf.push(cmd);
    sim.step(cmd, milliseconds(20));
    sensors.sample(sim.truth());
    const math::Time now = sim.truth().stamp;
    math::GpsFix g;
    math::HeadingSample h;
    math::ImuSample m;
    math::DopplerSample d;
    while (sensors.pop_gps(now, g)) ekf.push(g);
    while (sensors.pop_heading(now, h)) ekf.push(h);
    while (sensors.pop_imu(now, m)) ekf.push(m);
    while (sensors.pop_doppler(now, d)) ekf.push(d);
    ekf.update(now, milliseconds(20));
    benchmark::DoNotOptimize(ekf.nav_state().pos_ned_m.data());
  }
}
BENCHMARK(BM_FullCycleModelSensorsEkf);

}  // namespace

BENCHMARK_MAIN();
