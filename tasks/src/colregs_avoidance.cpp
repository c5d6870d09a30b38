#include "gannet/tasks/colregs_avoidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"

namespace gannet::tasks {

namespace {
constexpr double kAbaftBeam = 1.9635;  // 112.5°: 22.5° abaft the beam (rule 13(b))
constexpr double kStep = 0.08726646259971647;  // 5°: the candidate headings' spacing
constexpr double kStationary_mps = 0.3;
constexpr double kUnknownLength_m = 10.0;

double bearing(const math::Vec2& v) noexcept { return std::atan2(v.y(), v.x()); }
}  // namespace

std::string_view encounter_name(Encounter e) noexcept {
  switch (e) {
    case Encounter::HeadOn: return "head_on";
    case Encounter::CrossingGiveWay: return "crossing_give_way";
    case Encounter::CrossingStandOn: return "crossing_stand_on";
    case Encounter::Overtaking: return "overtaking";
    case Encounter::Overtaken: return "overtaken";
    case Encounter::None: break;
  }
  return "none";
}

Encounter classify_encounter(const math::Vec2& d, const math::Vec2& vel_contact, double own_heading_rad, double own_speed_mps,
                             double head_on_sector_rad) noexcept {
  const double sog = vel_contact.norm();
  const double beta = math::angle_difference(bearing(d), own_heading_rad);  // contact from our bow, + starboard
  if (sog < kStationary_mps) return Encounter::Overtaking;                   // keep clear of it like any obstacle
  const double course = bearing(vel_contact);
  const double alpha = math::angle_difference(bearing(-d), course);  // us from its bow
  const double reciprocal = math::angle_difference(course, own_heading_rad + math::kPi);
  if (std::abs(beta) < head_on_sector_rad && std::abs(reciprocal) < head_on_sector_rad) return Encounter::HeadOn;
  if (std::abs(alpha) > kAbaftBeam && own_speed_mps > sog) return Encounter::Overtaking;
  if (std::abs(beta) > kAbaftBeam && sog > own_speed_mps) return Encounter::Overtaken;
  return beta > 0.0 ? Encounter::CrossingGiveWay : Encounter::CrossingStandOn;
}

const ParamSchema& ColregsAvoidance::static_schema() {
  static const ParamSchema schema{
      {"clearance_m", ParamType::Real, "m", 15.0, 0.0, 1000.0, "hull-to-hull distance to keep from a vessel (limits.safety_distance_m)"},
      {"hull_radius_m", ParamType::Real, "m", 1.9, 0.0, 100.0, "radius of the disc that covers the own hull (L/2)"},
      {"separation_margin", ParamType::Real, "1", 1.3, 1.0, 10.0, "the CPA aimed at, over the separation to keep (track errors)"},
      {"horizon_s", ParamType::Real, "s", 300.0, 10.0, 3600.0, "an encounter begins at most this long before the CPA"},
      {"detection_range_m", ParamType::Real, "m", 2000.0, 10.0, 1e5, "contacts farther away are not considered"},
      {"head_on_sector_rad", ParamType::Real, "rad", 0.3490658503988659, 0.01, 1.0, "bearing and reciprocal-course tolerance of a head-on situation"},
      {"stand_on_act_tcpa_s", ParamType::Real, "s", 60.0, 1.0, 3600.0, "the stand-on vessel acts when the CPA is still short this long before it"},
      {"min_action_rad", ParamType::Real, "rad", 0.3490658503988659, 0.0, 1.571, "smallest alteration of course: large enough to be apparent (rule 8(b))"},
      {"max_action_rad", ParamType::Real, "rad", 1.5707963267948966, 0.1, 3.14, "largest alteration of course"},
  };
  return schema;
}

void ColregsAvoidance::do_configure(const ParamSet& p) {
  clearance_m_ = param_real(p, "clearance_m", clearance_m_);
  hull_radius_m_ = param_real(p, "hull_radius_m", hull_radius_m_);
  margin_ = param_real(p, "separation_margin", margin_);
  horizon_s_ = param_real(p, "horizon_s", horizon_s_);
  detection_m_ = param_real(p, "detection_range_m", detection_m_);
  head_on_sector_rad_ = param_real(p, "head_on_sector_rad", head_on_sector_rad_);
  stand_on_tcpa_s_ = param_real(p, "stand_on_act_tcpa_s", stand_on_tcpa_s_);
  min_action_rad_ = param_real(p, "min_action_rad", min_action_rad_);
  max_action_rad_ = std::max(min_action_rad_, param_real(p, "max_action_rad", max_action_rad_));
}

void ColregsAvoidance::do_start(math::Time now) noexcept {
  records_ = {};
  acting_ = {};
  maneuver_ = false;
  delta_ = 0.0;
  out_ = {now};
}

EncounterRecord* ColregsAvoidance::record_for(std::uint32_t id) noexcept {
  for (auto& r : records_)
    if (r.id == id) return &r;
  for (std::size_t i = 0; i < kMax; ++i)
    if (records_[i].id == 0) {
      records_[i] = {};
      records_[i].id = id;
      acting_[i] = false;
      return &records_[i];
    }
  // Full: reuse the oldest closed encounter; with all open, none (the contact is not considered).
  for (std::size_t i = 0; i < kMax; ++i)
    if (!records_[i].active) {
      records_[i] = {};
      records_[i].id = id;
      acting_[i] = false;
      return &records_[i];
    }
  return nullptr;
}

double ColregsAvoidance::separation(const ContactTrack& t) const noexcept {
  const double half = std::isfinite(t.length_m) ? 0.5 * t.length_m : kUnknownLength_m;
  return clearance_m_ + hull_radius_m_ + half;
}

void ColregsAvoidance::do_update(math::Time now, math::Duration /*dt*/) noexcept {
  out_ = in_;
  out_.stamp = now;
  if (!nav_.valid || tracker_ == nullptr || in_.mode != GuidanceCommand::Mode::Setpoint) {
    maneuver_ = false;
    return;
  }
  const double speed = std::max(0.1, in_.speed_mps);
  const auto own_velocity = [&](double heading) -> math::Vec2 { return speed * math::Vec2(std::cos(heading), std::sin(heading)); };
  const math::Vec2 law_velocity = own_velocity(in_.heading_rad);
  const auto& tracks = tracker_->tracks();
  // 1. Open, classify, close encounters, and decide which contacts the manoeuvre must clear.
  // Rules 14, 15 and 17(c) bind the turn to starboard (head-on, give-way, stand-on in a crossing);
  // overtaking, or being overtaken by a vessel not keeping clear, either side is free: away from
  // a vessel coming up on the starboard quarter is to port.
  bool starboard_only = false, any_acting = false, any_free_side = false;
  for (std::size_t k = 0; k < ContactTracker::kMaxContacts; ++k) {
    if (!tracker_->used(k) || !tracks[k].has_state) continue;
    const ContactTrack& t = tracks[k];
    if (t.id == excluded_) {  // the vessel a step closes on: its encounter, if any, ends
      for (std::size_t i = 0; i < kMax; ++i)
        if (records_[i].id == t.id && records_[i].active) records_[i].active = false, acting_[i] = false;
      continue;
    }
    const math::Vec2 d = t.pos_ned_m - nav_.pos_ned_m;
    const double range = d.norm();
    double cpa = 0, tcpa = 0;
    closest_point_of_approach(d, t.vel_ned_mps - law_velocity, cpa, tcpa);
    const double sep = separation(t);
    EncounterRecord* existing = nullptr;
    for (auto& r : records_)
      if (r.id == t.id && r.active) existing = &r;
    if (existing == nullptr) {
      const bool threat = range < detection_m_ && tcpa >= 0.0 && tcpa <= horizon_s_ && cpa < margin_ * sep;
      if (!threat) continue;
      existing = record_for(t.id);
      if (existing == nullptr) continue;
      // The course the ship is steering, not its bow this instant: leaving a waypoint, or
      // still turning onto a line, the bow sweeps through every aspect of the contact.
      existing->situation = classify_encounter(d, t.vel_ned_mps, in_.heading_rad, speed, head_on_sector_rad_);
      existing->active = true;
      existing->entry_time = now;
    } else if (tcpa < 0.0 && range > sep) {
      existing->active = false;  // past, and the law's own course no longer closes on it
      acting_[static_cast<std::size_t>(existing - records_.data())] = false;
      continue;
    }
    const std::size_t i = static_cast<std::size_t>(existing - records_.data());
    const Encounter s = existing->situation;
    const bool stand_on = s == Encounter::CrossingStandOn || s == Encounter::Overtaken;
    if (!acting_[i]) {
      // Rule 17: the stand-on vessel keeps course and speed until the give-way vessel is
      // evidently not acting (the CPA still short this close to it).
      if (!stand_on || (tcpa <= stand_on_tcpa_s_ && cpa < margin_ * sep)) acting_[i] = true;
    }
    if (!acting_[i]) continue;
    any_acting = true;
    if (s == Encounter::Overtaking || s == Encounter::Overtaken) any_free_side = true;
    else starboard_only = true;
  }
  if (!any_acting) {
    maneuver_ = false;
    delta_ = 0.0;
    return;
  }
  if (!maneuver_) {
    maneuver_ = true;
    ref_heading_ = in_.heading_rad;
    delta_ = 0.0;
  }
  // 2. The smallest alteration (never less than the one under way) that clears every acting
  // contact, on the side the rules allow.
  const auto worst_margin = [&](double heading) {
    const math::Vec2 v = own_velocity(heading);
    double worst = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < kMax; ++i) {
      if (!records_[i].active || !acting_[i]) continue;
      const ContactTrack* t = tracker_->find(records_[i].id);
      if (t == nullptr || !t->has_state) continue;
      double cpa = 0, tcpa = 0;
      const math::Vec2 d = t->pos_ned_m - nav_.pos_ned_m;
      const math::Vec2 w = t->vel_ned_mps - v;
      closest_point_of_approach(d, w, cpa, tcpa);
      if (tcpa > horizon_s_) cpa = (d + horizon_s_ * w).norm();
      worst = std::min(worst, cpa / (margin_ * separation(*t)));
    }
    return worst;
  };
  const double floor = std::max(min_action_rad_, std::abs(delta_));
  double best = delta_ == 0.0 ? floor : delta_, best_margin = -1.0;
  bool found = false;
  for (double a = floor; a <= max_action_rad_ + 1e-9 && !found; a += kStep) {
    for (const double side : {1.0, -1.0}) {
      if (side < 0.0 && (starboard_only || !any_free_side)) continue;
      if (delta_ != 0.0 && side * delta_ < 0.0) continue;  // never swap sides mid-manoeuvre
      const double m = worst_margin(ref_heading_ + side * a);
      if (m >= 1.0) {
        best = side * a, found = true;
        break;
      }
      if (m > best_margin) best_margin = m, best = side * a;
    }
  }
  delta_ = best;
  out_.heading_rad = math::wrap_pi(ref_heading_ + delta_);
  out_.yaw_rate_ff_rps = 0.0;
  for (std::size_t i = 0; i < kMax; ++i) {
    EncounterRecord& r = records_[i];
    if (!r.active || !acting_[i] || r.acted) continue;
    r.acted = true;
    r.first_action_rad = math::angle_difference(out_.heading_rad, in_.heading_rad);
    r.action_time = now;
    if (const ContactTrack* t = tracker_->find(r.id)) {
      const math::Vec2 d = t->pos_ned_m - nav_.pos_ned_m;
      double cpa = 0, tcpa = 0;
      closest_point_of_approach(d, t->vel_ned_mps - law_velocity, cpa, tcpa);
      r.tcpa_at_action_s = tcpa;
      r.range_at_action_m = d.norm();
    }
  }
}

void ColregsAvoidance::do_snapshot(StateWriter& out) const {
  // The records in use only (id 0: a free slot).
  std::uint32_t n = 0;
  for (const EncounterRecord& e : records_) n += e.id != 0 ? 1 : 0;
  out.put(n);
  for (std::size_t i = 0; i < kMax; ++i) {
    const EncounterRecord& e = records_[i];
    if (e.id == 0) continue;
    out.put(static_cast<std::uint32_t>(i));
    out.put(e.id), out.put(static_cast<int>(e.situation)), out.put(e.active), out.put(e.acted);
    out.put(e.first_action_rad), out.put(e.tcpa_at_action_s), out.put(e.range_at_action_m);
    out.put(e.action_time), out.put(e.entry_time), out.put(acting_[i]);
  }
  out.put(maneuver_), out.put(ref_heading_), out.put(delta_);
}

RestoreResult ColregsAvoidance::do_restore(StateReader& in) noexcept {
  std::array<EncounterRecord, kMax> records{};
  std::array<bool, kMax> acting{};
  bool fits = true;
  const auto n = static_cast<std::size_t>(in.integer(0, kMax));
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(in.integer(0, kMax - 1));
    EncounterRecord& e = records[i];
    fits = fits && e.id == 0;
    e.id = static_cast<std::uint32_t>(in.integer(1, 0xffffffffLL));
    e.situation = static_cast<Encounter>(in.integer(0, static_cast<int>(Encounter::Overtaken)));
    e.active = in.flag(), e.acted = in.flag();
    e.first_action_rad = in.real(), e.tcpa_at_action_s = in.real(), e.range_at_action_m = in.real();
    e.action_time = in.time(), e.entry_time = in.time();
    acting[i] = in.flag();
    fits = fits && std::isfinite(e.first_action_rad) && std::isfinite(e.tcpa_at_action_s) && !std::isnan(e.range_at_action_m);
  }
  const bool maneuver = in.flag();
  const double ref_heading = in.real(), delta = in.real();
  if (!fits || !std::isfinite(ref_heading) || !std::isfinite(delta)) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  records_ = records, acting_ = acting;
  maneuver_ = maneuver, ref_heading_ = ref_heading, delta_ = delta;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
