#pragma once
// The battery supervisor (issue 13, "Supervisors that fire").

#include "gannet/math/energy.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// System task "supervisor.battery": integrates the electrical energy drawn (hotel load plus
/// each thruster's power for its applied thrust at the vehicle's surge speed, math/energy.hpp)
/// and, once a second, what returning home needs from where the vehicle is: the transit to
/// `home` against the estimated current (its components along and across the way), at
/// `return_speed_mps` through the water, or (0) at the most economical speed up to the top.
/// Low when what is left falls below that plus the battery's reserve: computed continuously,
/// never a fixed percentage. Raises Fault "battery.low" once when it becomes low (the runner
/// turns it into the net's `battery.low`), and "battery.empty" at zero. noexcept,
/// allocation-free; period = the control period so that no thrust sample is missed.
class BatteryMonitor final : public SystemTask {
 public:
  BatteryMonitor(const math::HullCoefficients& hull, const math::BatterySpec& battery) noexcept
      : hull_(hull), battery_(battery) {}
  std::string_view name() const noexcept override { return "supervisor.battery"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  /// What the thrusters apply now and how fast the hull moves through the water (+ ahead).
  void set_load(double port_n, double stbd_n, double surge_mps) noexcept {
    port_n_ = port_n, stbd_n_ = stbd_n, surge_mps_ = surge_mps;
  }
  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  /// Continues from energy already drawn (a resumed run).
  void set_used_j(double used_j) noexcept { used_j_ = used_j; }

  [[nodiscard]] bool present() const noexcept { return battery_.present(); }
  [[nodiscard]] double capacity_j() const noexcept { return battery_.capacity_j; }
  [[nodiscard]] double used_j() const noexcept { return used_j_; }
  [[nodiscard]] double remaining_j() const noexcept;
  /// Remaining / capacity, 0..1.
  [[nodiscard]] double state_of_charge() const noexcept;
  /// What returning home needs now (the last estimate), +inf if it cannot be made.
  [[nodiscard]] double return_need_j() const noexcept { return return_j_; }
  [[nodiscard]] double reserve_j() const noexcept { return battery_.reserve_j(); }
  /// Remaining (above the reserve) over the mean power of the last minute; < 0 unknown.
  [[nodiscard]] double endurance_s() const noexcept;
  [[nodiscard]] double mean_power_w() const noexcept { return power_w_; }
  [[nodiscard]] bool low() const noexcept { return low_; }

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  void estimate_return() noexcept;
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  math::HullCoefficients hull_;
  math::BatterySpec battery_;
  math::Vec2 home_ = math::Vec2::Zero();
  double max_speed_mps_ = 1.0;
  double return_speed_mps_ = 0.0;
  double initial_used_j_ = 0.0;
  double check_period_s_ = 1.0;
  double port_n_ = 0, stbd_n_ = 0, surge_mps_ = 0;
  math::NavState nav_{};
  double used_j_ = 0;
  double return_j_ = 0;
  double power_w_ = 0;  ///< exponentially averaged over a minute
  double since_check_s_ = 0;
  bool have_power_ = false;
  bool low_ = false, empty_ = false;
};

}  // namespace gannet::tasks
