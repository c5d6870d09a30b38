#include "gannet/tasks/thrust_allocation.hpp"

#include <algorithm>
#include <cmath>

namespace gannet::tasks {

AllocationResult allocate_differential(double surge_n, double yaw_nm, double separation_m, double max_forward_n,
                                       double max_reverse_n, bool yaw_priority, bool keep_surge_direction) noexcept {
  AllocationResult r;
  if (!std::isfinite(surge_n) || !std::isfinite(yaw_nm) || !(separation_m > 0.0)) return r;
  const double common = 0.5 * surge_n;
  double half_diff = yaw_nm / separation_m;  // T_port − T_stbd = 2 τr / B
  if (!yaw_priority) {
    r.port_n = std::clamp(common + half_diff, -max_reverse_n, max_forward_n);
    r.stbd_n = std::clamp(common - half_diff, -max_reverse_n, max_forward_n);
    r.yaw_limited = r.port_n != common + half_diff || r.stbd_n != common - half_diff;
    r.surge_limited = r.yaw_limited;
    return r;
  }
  // The largest difference any pair can give is (max_forward + max_reverse); beyond it the yaw
  // moment itself is cut and the common mode is the centre of the feasible range.
  const double max_half_diff = 0.5 * (max_forward_n + max_reverse_n);
  if (std::abs(half_diff) > max_half_diff) {
    half_diff = std::copysign(max_half_diff, half_diff);
    r.yaw_limited = true;
  }
  // With unequal limits the full moment comes with a surge of (max_forward − max_reverse) ahead
  // (DELFIM: +38 N at its full moment, reverse 60 % of forward): a turn in place asked to stem
  // a current astern would be driven ahead instead. Keeping the surge's direction cuts the
  // moment to the most that leaves no surge against the one demanded (zero when none is).
  if (keep_surge_direction) {
    const double most = common <= 0.0 ? max_reverse_n : max_forward_n;
    if (std::abs(half_diff) > most) {
      half_diff = std::copysign(most, half_diff);
      r.yaw_limited = true;
    }
  }
  // Both |common ± half_diff| inside [−rev, fwd] ⇔ common ∈ [−rev + |h|, fwd − |h|].
  const double lo = -max_reverse_n + std::abs(half_diff);
  const double hi = max_forward_n - std::abs(half_diff);
  const double c = std::clamp(common, lo, hi);
  r.surge_limited = c != common;
  r.port_n = c + half_diff;
  r.stbd_n = c - half_diff;
  return r;
}

const ParamSchema& ThrustAllocation::static_schema() {
  static const ParamSchema schema{
      {"max_forward_n", ParamType::Real, "N", 0.0, 0.0, 1e5, "per-thruster limit ahead; 0 = the vehicle's rating"},
      {"max_reverse_n", ParamType::Real, "N", 0.0, 0.0, 1e5, "per-thruster limit astern; 0 = the vehicle's rating"},
      {"yaw_priority", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "keep the yaw moment and give up surge when a thruster saturates (false: clip each thruster)"},
      {"keep_surge_direction", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "with yaw priority, cut the yaw moment rather than give a surge against the one demanded (unequal "
       "forward and reverse limits give a surge ahead at the full moment)"},
  };
  return schema;
}

ThrustAllocation::ThrustAllocation(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept
    : hull_(hull), thrusters_(thrusters) {}

void ThrustAllocation::do_configure(const ParamSet& p) {
  const double f = param_real(p, "max_forward_n", 0.0);
  const double r = param_real(p, "max_reverse_n", 0.0);
  max_fwd_ = f > 0.0 ? std::min(f, thrusters_.max_forward_n) : thrusters_.max_forward_n;
  max_rev_ = r > 0.0 ? std::min(r, thrusters_.max_reverse_n) : thrusters_.max_reverse_n;
  yaw_priority_ = param_bool(p, "yaw_priority", true);
  keep_surge_direction_ = param_bool(p, "keep_surge_direction", keep_surge_direction_);
}

void ThrustAllocation::do_start(math::Time now) noexcept {
  out_ = {now, 0.0, 0.0};
  result_ = {};
}

void ThrustAllocation::do_update(math::Time now, math::Duration dt) noexcept {
  result_ = {};
  switch (guidance_.mode) {
    case GuidanceCommand::Mode::Setpoint:
      result_ = allocate_differential(wrench_.surge_n, wrench_.yaw_nm, hull_.thruster_separation_m, max_fwd_, max_rev_,
                                      yaw_priority_, keep_surge_direction_);
      break;
    case GuidanceCommand::Mode::Thrust:
      result_.port_n = std::isfinite(guidance_.port_n) ? std::clamp(guidance_.port_n, -max_rev_, max_fwd_) : 0.0;
      result_.stbd_n = std::isfinite(guidance_.stbd_n) ? std::clamp(guidance_.stbd_n, -max_rev_, max_fwd_) : 0.0;
      break;
    case GuidanceCommand::Mode::Idle:
    case GuidanceCommand::Mode::Stop:
      break;
  }
  // The vehicle file's command rate limit (its gearboxes and motors): the output slews towards
  // the allocation. Both thrusters slew by the same fraction of their steps, so the ratio of
  // surge to yaw the allocation chose is kept while slewing.
  const double dt_s = math::to_seconds(dt);
  if (thrusters_.max_rate_nps > 0.0 && dt_s > 0.0) {
    const double dp = result_.port_n - out_.port_n, ds = result_.stbd_n - out_.stbd_n;
    const double step = thrusters_.max_rate_nps * dt_s;
    const double worst = std::max(std::abs(dp), std::abs(ds));
    if (worst > step) {
      const double f = step / worst;
      result_.port_n = out_.port_n + f * dp;
      result_.stbd_n = out_.stbd_n + f * ds;
    }
  }
  out_ = {now, result_.port_n, result_.stbd_n};
  set_health(result_.yaw_limited ? HealthLevel::Degraded : HealthLevel::Ok,
             result_.yaw_limited ? "allocation.saturated" : "", now);
}

}  // namespace gannet::tasks
