#include "gannet/tasks/station_keeping.hpp"

#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

namespace {
/// Largest heading lean off the current line while stemming it.
constexpr double kMaxLean_rad = 0.6;
}  // namespace

const ParamSchema& StationKeeping::static_schema() {
  static const ParamSchema schema{
      {"north_m", ParamType::Real, "m", 0.0, -1e7, 1e7, "station, north in the local NED frame"},
      {"east_m", ParamType::Real, "m", 0.0, -1e7, 1e7, "station, east in the local NED frame"},
      {"radius_m", ParamType::Real, "m", 10.0, 0.5, 1e4, "hold radius: motor back when the drift reaches it"},
      {"return_fraction", ParamType::Real, "1", 0.3, 0.0, 0.95, "stop motoring within this fraction of the radius"},
      {"approach_speed_mps", ParamType::Real, "m/s", 1.0, 0.05, 20.0, "top speed when returning"},
      {"min_speed_mps", ParamType::Real, "m/s", 0.25, 0.0, 20.0, "lowest speed when returning (steerage)"},
      {"slow_gain", ParamType::Real, "1/s", 0.08, 0.001, 10.0, "speed = gain * distance near the station"},
      {"current_lead_s", ParamType::Real, "s", 10.0, 0.0, 600.0, "aim up-current by this many seconds of drift"},
      {"min_drift_time_s", ParamType::Real, "s", 30.0, 0.0, 3600.0,
       "hold actively (bow into the current, stemming it) when the current would carry the vehicle across the radius "
       "in less than this"},
      {"hold_gain", ParamType::Real, "1/s", 0.15, 0.001, 10.0, "active hold: ground-speed demand per metre from the station"},
  };
  return schema;
}

void StationKeeping::do_configure(const ParamSet& p) {
  point_ = {param_real(p, "north_m", 0.0), param_real(p, "east_m", 0.0)};
  radius_m_ = param_real(p, "radius_m", radius_m_);
  return_fraction_ = param_real(p, "return_fraction", return_fraction_);
  approach_speed_ = param_real(p, "approach_speed_mps", approach_speed_);
  min_speed_ = std::min(approach_speed_, param_real(p, "min_speed_mps", min_speed_));
  gain_ = param_real(p, "slow_gain", gain_);
  lead_s_ = param_real(p, "current_lead_s", lead_s_);
  min_drift_time_s_ = param_real(p, "min_drift_time_s", min_drift_time_s_);
  hold_gain_ = param_real(p, "hold_gain", hold_gain_);
}

void StationKeeping::do_start(math::Time now) noexcept {
  returning_ = true;
  out_ = {now};
}

void StationKeeping::do_update(math::Time now, math::Duration) noexcept {
  out_ = {now};
  if (!nav_.valid) {
    set_health(HealthLevel::Degraded, "station.nav_invalid", now);
    return;
  }
  math::Vec2 aim = point_;
  if (nav_.current_valid) {
    // Up-current lead, at most half the return radius so the aim stays inside the circle.
    math::Vec2 lead = -lead_s_ * nav_.current_ned_mps;
    const double max_lead = 0.5 * return_fraction_ * radius_m_;
    if (lead.norm() > max_lead) lead *= max_lead / lead.norm();
    aim += lead;
  }
  const double d_station = (nav_.pos_ned_m - point_).norm();
  if (nav_.current_valid && nav_.current_ned_mps.norm() * min_drift_time_s_ > radius_m_) {
    // Drifting would leave the circle within seconds: stem the current instead, bow into it
    // (weathervaning, as a moored boat lies). Along the current line the speed through the
    // water is the current's plus hold_gain × the distance to go (astern when past the
    // station); across it the heading leans towards the line as line-of-sight guidance with
    // a look-ahead of the radius.
    const math::Vec2 bow = -nav_.current_ned_mps.normalized();
    const math::Vec2 starboard(-bow.y(), bow.x());
    const math::Vec2 e = point_ - nav_.pos_ned_m;
    const double along = e.dot(bow), across = e.dot(starboard);
    const double lean = std::clamp(std::atan2(across, radius_m_), -kMaxLean_rad, kMaxLean_rad);
    out_.mode = GuidanceCommand::Mode::Setpoint;
    out_.heading_rad = math::wrap_pi(math::bearing_of(bow) + lean);
    // The speed through the water asked for along the bow, projected on the heading the hull
    // has: while it turns to the demanded heading it holds that component (astern when it
    // faces down-current) instead of driving on the way it faces.
    const double along_bow = nav_.current_ned_mps.norm() + hold_gain_ * along;
    out_.speed_mps = std::clamp(along_bow * std::cos(math::angle_difference(out_.heading_rad, nav_.heading_rad)),
                                -0.5 * approach_speed_, approach_speed_);
    returning_ = true;
    const bool outside = d_station > 1.5 * radius_m_;
    set_health(outside ? HealthLevel::Degraded : HealthLevel::Ok, outside ? "station.outside" : "", now);
    return;
  }
  const double d_aim = (aim - nav_.pos_ned_m).norm();
  if (returning_ && d_aim < return_fraction_ * radius_m_) returning_ = false;
  else if (!returning_ && d_station > radius_m_) returning_ = true;
  if (returning_) {
    out_.mode = GuidanceCommand::Mode::Setpoint;
    out_.heading_rad = math::bearing_of(aim - nav_.pos_ned_m);
    // Turn first: no more way than the heading already points at the aim.
    const double facing = std::max(0.0, std::cos(math::angle_difference(out_.heading_rad, nav_.heading_rad)));
    out_.speed_mps = std::clamp(gain_ * d_aim, min_speed_, approach_speed_) * facing;
  } else if (nav_.vel_water_body_mps.x() > min_speed_) {
    // Still under way (a pause or the end of a step at speed): brake to rest on the heading
    // first; coasting from cruise speed would carry the vehicle far past the radius.
    out_.mode = GuidanceCommand::Mode::Setpoint;
    out_.heading_rad = nav_.heading_rad;
    out_.speed_mps = 0.0;
  } else {
    out_.mode = GuidanceCommand::Mode::Stop;
  }
  const bool outside = d_station > 1.5 * radius_m_;
  set_health(outside ? HealthLevel::Degraded : HealthLevel::Ok, outside ? "station.outside" : "", now);
}

void StationKeeping::do_snapshot(StateWriter& out) const {
  out.put_matrix(point_), out.put(returning_);
}

RestoreResult StationKeeping::do_restore(StateReader& in) noexcept {
  math::Vec2 point;
  in.matrix(point);
  const bool returning = in.flag();
  if (!point.allFinite()) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  point_ = point, returning_ = returning;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
