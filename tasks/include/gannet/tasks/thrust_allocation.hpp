#pragma once
// Thrust allocation for a differential-thrust craft (issue 4, "Controllers and allocation").

#include "gannet/math/maneuvering_model.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// The split of (τu, τr) into thruster forces: REFERENCE.md §2.1 inverted,
/// T_port = τu/2 + τr/B, T_stbd = τu/2 − τr/B.
struct AllocationResult {
  double port_n = 0.0;
  double stbd_n = 0.0;
  bool yaw_limited = false;    ///< the yaw moment itself had to be reduced
  bool surge_limited = false;  ///< the surge force was reduced to keep the yaw moment
};

/// Allocation with yaw priority: the thrust difference (the yaw moment) is kept whole if any
/// feasible pair gives it, and only the common mode (the surge force) is moved to fit both
/// thrusters inside [−max_reverse, max_forward]; steering authority matters more than speed
/// when a thruster saturates. With `yaw_priority` false, each thruster is clipped on its own
/// (the naive scheme, kept for comparison). With `keep_surge_direction` (and yaw priority) the
/// moment is cut, before the surge would have to oppose the demanded one: at most max_reverse
/// per side of difference when the demand is astern or zero, max_forward when it is ahead.
/// Pure function: noexcept, no allocation.
AllocationResult allocate_differential(double surge_n, double yaw_nm, double separation_m, double max_forward_n,
                                       double max_reverse_n, bool yaw_priority = true,
                                       bool keep_surge_direction = false) noexcept;

/// System task "control.allocation": set_demand(guidance, wrench) then update(); command()
/// is the thruster demand to send. Setpoint commands allocate the wrench; Thrust commands
/// pass the law's forces through saturation; Stop and Idle give zero thrust.
/// Health Degraded "allocation.saturated" while the yaw moment cannot be met.
class ThrustAllocation final : public SystemTask {
 public:
  ThrustAllocation(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept;

  std::string_view name() const noexcept override { return "control.allocation"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_demand(const GuidanceCommand& guidance, const WrenchCommand& wrench) noexcept {
    guidance_ = guidance;
    wrench_ = wrench;
  }
  const math::ThrusterCommand& command() const noexcept { return out_; }
  const AllocationResult& result() const noexcept { return result_; }

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  double max_fwd_ = 0.0;
  double max_rev_ = 0.0;
  bool yaw_priority_ = true;
  bool keep_surge_direction_ = true;
  GuidanceCommand guidance_{};
  WrenchCommand wrench_{};
  math::ThrusterCommand out_{};
  AllocationResult result_{};
};

}  // namespace gannet::tasks
