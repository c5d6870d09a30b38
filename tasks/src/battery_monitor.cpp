#include "gannet/tasks/battery_monitor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace gannet::tasks {

namespace {
/// The endurance's power average: a minute, long enough to see through a turn.
constexpr double kPowerAverage_s = 60.0;
}  // namespace

const ParamSchema& BatteryMonitor::static_schema() {
  static const ParamSchema schema{
      {"home_north_m", ParamType::Real, "m", 0.0, -1e7, 1e7, "where the vehicle returns to, north in the local NED frame"},
      {"home_east_m", ParamType::Real, "m", 0.0, -1e7, 1e7, "where the vehicle returns to, east in the local NED frame"},
      {"max_speed_mps", ParamType::Real, "m/s", 1.0, 0.05, 30.0, "fastest return speed through the water"},
      {"return_speed_mps", ParamType::Real, "m/s", 0.0, 0.0, 30.0,
       "speed of the way home through the water (0: the most economical up to max_speed_mps)"},
      {"initial_charge", ParamType::Real, "1", 1.0, 0.0, 1.0, "state of charge at the start (1 = full)"},
      {"check_period_s", ParamType::Real, "s", 1.0, 0.02, 60.0, "how often the return need is estimated"},
  };
  return schema;
}

void BatteryMonitor::do_configure(const ParamSet& p) {
  home_ = {param_real(p, "home_north_m", 0.0), param_real(p, "home_east_m", 0.0)};
  max_speed_mps_ = param_real(p, "max_speed_mps", max_speed_mps_);
  return_speed_mps_ = param_real(p, "return_speed_mps", 0.0);
  initial_used_j_ = (1.0 - param_real(p, "initial_charge", 1.0)) * battery_.capacity_j;
  check_period_s_ = param_real(p, "check_period_s", check_period_s_);
}

void BatteryMonitor::do_start(math::Time now) noexcept {
  used_j_ = initial_used_j_;
  return_j_ = 0;
  power_w_ = 0;
  have_power_ = false;
  since_check_s_ = check_period_s_;  // estimate at the first update
  low_ = empty_ = false;
  set_health(battery_.present() ? HealthLevel::Ok : HealthLevel::Degraded, battery_.present() ? "" : "battery.not_modelled",
             now);
}

double BatteryMonitor::remaining_j() const noexcept { return std::max(0.0, battery_.capacity_j - used_j_); }

double BatteryMonitor::state_of_charge() const noexcept {
  return battery_.present() ? remaining_j() / battery_.capacity_j : 0.0;
}

double BatteryMonitor::endurance_s() const noexcept {
  if (!battery_.present() || !(power_w_ > 0.0)) return -1.0;
  return std::max(0.0, remaining_j() - battery_.reserve_j()) / power_w_;
}

void BatteryMonitor::estimate_return() noexcept {
  if (!nav_.valid) return;  // keep the last estimate
  const math::Vec2 way = home_ - nav_.pos_ned_m;
  const double distance = way.norm();
  double along = 0, across = 0;
  if (distance > 1e-6 && nav_.current_valid) {
    const math::Vec2 dir = way / distance;
    along = nav_.current_ned_mps.dot(dir);
    across = nav_.current_ned_mps.x() * dir.y() - nav_.current_ned_mps.y() * dir.x();
  }
  return_j_ = math::way_home(battery_, hull_, max_speed_mps_, return_speed_mps_, distance, along, across).energy_j;
}

void BatteryMonitor::do_update(math::Time now, math::Duration dt) noexcept {
  if (!battery_.present()) return;
  const double dt_s = std::chrono::duration<double>(dt).count();
  const double power = battery_.hotel_w + math::thruster_power_w(battery_, port_n_, surge_mps_) +
                       math::thruster_power_w(battery_, stbd_n_, surge_mps_);
  if (dt_s > 0.0) {
    used_j_ += power * dt_s;
    const double a = std::min(1.0, dt_s / kPowerAverage_s);
    power_w_ = have_power_ ? power_w_ + a * (power - power_w_) : power;
    have_power_ = true;
  }
  since_check_s_ += dt_s;
  if (since_check_s_ >= check_period_s_) {
    since_check_s_ = 0;
    estimate_return();
  }
  if (!low_ && remaining_j() < return_j_ + battery_.reserve_j()) {
    low_ = true;
    set_health(HealthLevel::Degraded, "battery.low", now);
    raise(TaskEventKind::Fault, now, "battery.low");
  }
  if (!empty_ && remaining_j() <= 0.0) {
    empty_ = true;
    set_health(HealthLevel::Fault, "battery.empty", now);  // raises the Fault event
  }
}

void BatteryMonitor::do_snapshot(StateWriter& out) const {
  out.put(used_j_), out.put(return_j_), out.put(power_w_), out.put(since_check_s_), out.put(have_power_);
  out.put(low_), out.put(empty_);
}

RestoreResult BatteryMonitor::do_restore(StateReader& in) noexcept {
  const double used = in.real(), ret = in.real(), power = in.real(), since = in.real();
  const bool have_power = in.flag(), low = in.flag(), empty = in.flag();
  if (!(used >= 0.0) || !std::isfinite(used) || std::isnan(ret) || !std::isfinite(power) || !std::isfinite(since)) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  used_j_ = used, return_j_ = ret, power_w_ = power, since_check_s_ = since, have_power_ = have_power;
  low_ = low, empty_ = empty;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
