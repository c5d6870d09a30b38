#pragma once
// Closed loop for guidance and control tests: the simulated Morvarid (REFERENCE.md §2.1), a
// NavState taken from the simulator's truth (so a test isolates the law from the filter),
// heading + speed controllers and the allocation, stepped at 20 ms with a simulated clock.

#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "gannet/tasks/speed_controller.hpp"
#include "gannet/tasks/thrust_allocation.hpp"

namespace gannet::tasks::testing {

inline drivers::VehicleDefinition morvarid() { return drivers::load_builtin_vehicle("morvarid").vehicle.value(); }

/// NavState equal to the simulator's truth (perfect navigation).
inline math::NavState truth_nav(const drivers::VehicleTruth& t) {
  math::NavState n;
  n.stamp = t.stamp;
  n.valid = true;
  n.pos_ned_m = t.pos_ned_m;
  n.heading_rad = t.heading_rad;
  n.yaw_rate_rps = t.nu_water.z();
  n.vel_water_body_mps = t.nu_water.head<2>();
  n.vel_ned_mps = t.vel_ned_mps;
  n.current_valid = true;
  n.current_ned_mps = t.current_ned_mps;
  n.pos_sigma_m.setZero();
  n.heading_sigma_rad = 0.0;
  return n;
}

class ControlLoop {
 public:
  static constexpr std::chrono::milliseconds kStep{20};

  explicit ControlLoop(const drivers::SimulationConfig& cfg = {}, const drivers::VehicleDefinition& def = morvarid())
      : def_(def), sim(def, cfg), heading(def.hull, def.thrusters), speed(def.hull, def.thrusters),
        allocation(def.hull, def.thrusters) {
    (void)heading.configure({});
    (void)speed.configure({});
    (void)allocation.configure({});
  }

  void start(const drivers::VehicleInitialState& init = {}) {
    sim.reset(math::Time{}, init);
    heading.start(now());
    speed.start(now());
    allocation.start(now());
    first_ = true;
  }

  math::Time now() const { return sim.truth().stamp; }
  double t_s() const { return math::seconds_since_epoch(now()); }
  math::NavState nav() const { return truth_nav(sim.truth()); }

  /// One period: controllers act on `cmd`, allocation, then the vehicle moves.
  void step(const GuidanceCommand& cmd) {
    const math::Duration dt = first_ ? math::Duration::zero() : math::Duration(kStep);
    first_ = false;
    const math::NavState n = nav();
    heading.set_nav(n);
    heading.set_command(cmd);
    heading.update(now(), dt);
    speed.set_nav(n);
    speed.set_command(cmd);
    speed.update(now(), dt);
    allocation.set_demand(cmd, {now(), speed.wrench().surge_n, heading.wrench().yaw_nm});
    allocation.update(now(), dt);
    last_thrust = allocation.command();
    sim.step(last_thrust, kStep);
  }

  drivers::VehicleDefinition def_;
  drivers::SimulatedVehicle sim;
  HeadingController heading;
  SpeedController speed;
  ThrustAllocation allocation;
  math::ThrusterCommand last_thrust{};

 private:
  bool first_ = true;
};

inline GuidanceCommand setpoint(double heading_rad, double speed_mps) {
  GuidanceCommand c;
  c.mode = GuidanceCommand::Mode::Setpoint;
  c.heading_rad = heading_rad;
  c.speed_mps = speed_mps;
  return c;
}

}  // namespace gannet::tasks::testing
