// intercept and dock: the target's track (TargetTracker) feeding InterceptGuidance or the
// three-stage LQR DockingGuidance (REFERENCE.md §3), whose turn-rate demands become heading
// setpoints for the surface vehicle's heading and speed controllers.

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <utility>

#include "behaviours.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/tasks/docking_guidance.hpp"
#include "gannet/tasks/intercept_guidance.hpp"

namespace gannet::primitives::detail {

namespace {

using tasks::GuidanceCommand;

math::Duration seconds(double s) { return std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

/// Below this speed over ground the course is taken as the heading (the course of a vessel
/// at rest is noise).
constexpr double kCourseMinSpeed_mps = 0.3;

/// The own vehicle as the kinematic model of REFERENCE.md §3 sees it: at the surface, moving
/// along its course over ground at its speed over ground (so the relative velocity the laws
/// use is the true one under a current).
math::KinematicState3D kinematic(const math::NavState& nav) noexcept {
  math::KinematicState3D k;
  k.pos_ned_m = {nav.pos_ned_m.x(), nav.pos_ned_m.y(), 0.0};
  const double sog = nav.vel_ned_mps.norm();
  k.heading_rad = sog > kCourseMinSpeed_mps ? std::atan2(nav.vel_ned_mps.y(), nav.vel_ned_mps.x()) : nav.heading_rad;
  k.speed_mps = sog;
  return k;
}

/// Turns the laws' turn-rate demand into a heading setpoint for the heading controller. The
/// laws of REFERENCE.md §3 are kinematic: the turn rate is their vehicle's input. Here it drives
/// a reference course (the demand integrated, which the laws steer as their own course, so the
/// law and its reference form the thesis's kinematic loop), held within max_lead_rad of the
/// course flown (no wind-up when the hull lags), plus the crab angle the vehicle flies at
/// (heading − course), with the rate as the controller's feed-forward. The hull follows a
/// reference that turns no faster than the laws' rate bound (half the hull's), instead of
/// closing the laws' loop through its own heading lag: pursuit's 3 /s gain through Morvarid's
/// heading loop chattered ±25–100° at full moment and never caught a 0.3 m/s drifter
/// (docs/validation.md).
class CourseReference {
 public:
  /// The course the laws steer: the reference once set, else the course flown.
  double course(const math::NavState& nav) const noexcept { return have_ ? ref_ : kinematic(nav).heading_rad; }
  /// A new attempt: the reference starts again from the course flown.
  void reset() noexcept { ref_ = 0.0, have_ = false; }

  GuidanceCommand setpoint(const tasks::TurnRateCommand& c, const math::NavState& nav, double dt_s, math::Time now,
                           double speed_mps) noexcept {
    const math::KinematicState3D k = kinematic(nav);
    if (!have_) ref_ = k.heading_rad, have_ = true;
    const double ahead = math::angle_difference(math::wrap_pi(ref_ + c.yaw_rate_rps * dt_s), k.heading_rad);
    ref_ = math::wrap_pi(k.heading_rad + std::clamp(ahead, -kMaxLead_rad, kMaxLead_rad));
    const double crab = nav.vel_ned_mps.norm() > kCourseMinSpeed_mps ? math::angle_difference(nav.heading_rad, k.heading_rad) : 0.0;
    GuidanceCommand g;
    g.stamp = now;
    g.mode = GuidanceCommand::Mode::Setpoint;
    g.heading_rad = math::wrap_pi(ref_ + crab);
    g.yaw_rate_ff_rps = c.yaw_rate_rps;
    g.speed_mps = speed_mps;
    return g;
  }

 private:
  static constexpr double kMaxLead_rad = 0.8;
  double ref_ = 0.0;
  bool have_ = false;
};

/// Turns a velocity demand over the ground into the heading and speed through the water that
/// give it: the water velocity v_d − current (the estimate's), its direction and norm. A demand
/// too slow to have a direction keeps the last heading.
class VelocityReference {
 public:
  void reset() noexcept { heading_ = 0.0, have_ = false; }
  GuidanceCommand setpoint(const tasks::TurnRateCommand& c, const math::NavState& nav, math::Time now) noexcept {
    math::Vec2 water(c.velocity_ned_mps.x(), c.velocity_ned_mps.y());
    if (nav.current_valid) water -= nav.current_ned_mps;
    const double speed = water.norm();
    if (speed > kMinSpeed_mps) heading_ = std::atan2(water.y(), water.x()), have_ = true;
    else if (!have_) heading_ = nav.heading_rad, have_ = true;
    GuidanceCommand g;
    g.stamp = now;
    g.mode = GuidanceCommand::Mode::Setpoint;
    g.heading_rad = heading_;
    g.yaw_rate_ff_rps = c.yaw_rate_rps;  // the rate the demand turns at (a turning platform's)
    g.speed_mps = speed;
    return g;
  }

 private:
  static constexpr double kMinSpeed_mps = 0.05;
  double heading_ = 0.0;
  bool have_ = false;
};

/// What intercept and dock share: the target's track, its staleness, the course reference.
/// An observed target is filtered by the step's own track.target; a tracked one (a contact)
/// comes filtered by track.contacts and the step takes its estimate.
class TargetBehaviour : public Behaviour {
 protected:
  TargetBehaviour(const StepArgs& a, tasks::SystemTask& guidance)
      : source_(a.target), guidance_(guidance), timeout_s_(a.number("target_timeout_s", 30.0)) {
    tracked_ = source_ != nullptr && source_->tracked();
    ok_ = source_ != nullptr && (tracked_ || tracker_.configure(a.params_of("track.target")).empty());
    if (source_ == nullptr) failure_ = "target.none";
    else if (!ok_) failure_ = "task.config";
    if (tracked_) tasks_ = {&guidance, nullptr}, task_count_ = 1;
    else tasks_ = {&tracker_, &guidance}, task_count_ = 2;
  }

  /// Called by the derived start() once its law has its parameters (ok_ and failure_ final).
  void start_tracking(const BehaviourStart& s) noexcept {
    for (tasks::SystemTask* t : {static_cast<tasks::SystemTask*>(&tracker_), &guidance_}) {
      t->stop(s.now);  // a retry: the earlier attempt's tasks are still running
      tasks::TaskEvent e;
      while (t->poll_event(e)) {
      }
    }
    course_.reset();
    velocity_.reset();
    have_target_ = false;
    target_pos_ = target_vel_ = math::Vec3::Zero();
    rel_own_ = math::Vec2::Zero();
    have_rel_own_ = false;
    silence_from_s_ = s.resumed ? -1.0 : 0.0;
    last_obs_ = 0.0;
    seen_ = false;
  }

  /// Updates the target's estimate (have_target_, target_pos_, target_vel_); false (and the
  /// failure set) when the target has not been reported for target_timeout_s.
  bool track(const BehaviourInput& in) noexcept {
    // Never reported: since the step started, or, re-created after a restore (the observation
    // times died with the earlier process), since its first update here.
    if (silence_from_s_ < 0) silence_from_s_ = in.step_time_s;
    double silent_s = in.step_time_s - silence_from_s_;
    if (tracked_) {
      TargetEstimate e;
      if (source_->estimate(in.now, e)) {
        have_target_ = true;
        target_pos_ = {e.pos_ned_m.x(), e.pos_ned_m.y(), 0.0};
        target_vel_ = {e.vel_ned_mps.x(), e.vel_ned_mps.y(), 0.0};
        silent_s = std::chrono::duration<double>(in.now - e.last_report).count();
      }
    } else {
      if (!tracker_.running()) tracker_.start(in.now);
      tasks::TargetObservation obs;
      const math::Vec3 own = relative_own(in);
      while (source_->observe(in.now, *in.nav, obs)) {
        obs.own_pos_ned_m = own;
        tracker_.push(obs);
        last_obs_ = in.step_time_s;
        seen_ = true;
      }
      tracker_.update(in.now, seconds(in.dt_s));
      if (seen_) silent_s = in.step_time_s - last_obs_;
      have_target_ = tracker_.initialised();
      target_pos_ = tracker_.position_ned_m();
      target_vel_ = tracker_.velocity_ned_mps();
    }
    if (silent_s > timeout_s_) {
      failure_ = "target.lost";
      return false;
    }
    return true;
  }

  /// Where the own vehicle is for a target it measures itself (range and bearing): its
  /// navigation's velocity integrated, pulled to the navigated position over kRelativeTime_s.
  /// The target is placed from it and the laws steer from it, so the navigation's fast position
  /// noise (GPS steps through a filter) cancels out of the relative geometry instead of moving
  /// the goal error; its slow drift is common to both. A tracked target (a contact, absolute
  /// positions) is steered from the navigated position.
  math::Vec3 relative_own(const BehaviourInput& in) noexcept {
    const math::Vec2 nav = in.nav->pos_ned_m;
    if (!have_rel_own_) rel_own_ = nav, have_rel_own_ = true;
    else rel_own_ += in.dt_s * in.nav->vel_ned_mps + std::min(1.0, in.dt_s / kRelativeTime_s) * (nav - rel_own_);
    return {rel_own_.x(), rel_own_.y(), 0.0};
  }
  /// The own position the laws use (see relative_own).
  math::NavState own_nav(const math::NavState& nav) const noexcept {
    math::NavState n = nav;
    if (!tracked_ && have_rel_own_) n.pos_ned_m = rel_own_;
    return n;
  }

  bool ok_ = false;
  std::string_view failure_;
  TargetSource* source_;
  tasks::SystemTask& guidance_;
  tasks::TargetTracker tracker_;
  CourseReference course_;
  VelocityReference velocity_;
  bool have_target_ = false;
  math::Vec3 target_pos_ = math::Vec3::Zero(), target_vel_ = math::Vec3::Zero();

 public:
  std::string_view failure() const noexcept override { return failure_; }
  std::span<tasks::SystemTask* const> tasks() const noexcept override { return {tasks_.data(), task_count_}; }

 private:
  std::array<tasks::SystemTask*, 2> tasks_{};
  std::size_t task_count_ = 0;
  static constexpr double kRelativeTime_s = 60.0;
  math::Vec2 rel_own_ = math::Vec2::Zero();
  bool have_rel_own_ = false;

 protected:
  bool tracked_ = false;

 private:
  double timeout_s_;
  double silence_from_s_ = 0;  ///< step time from which a never-reported target counts as silent
  double last_obs_ = 0.0;
  bool seen_ = false;
};

class Intercept final : public TargetBehaviour {
 public:
  Intercept(const StepArgs& a, const BehaviourSetup& s, double speed_mps) : TargetBehaviour(a, law_), speed_(speed_mps) {
    tasks::ParamSet p = a.params_of("guidance.intercept");
    p["max_turn_rate_rps"] = std::min(tasks::param_real(p, "max_turn_rate_rps", 0.5), 0.5 * s.max_turn_rate_rps);
    if (ok_ && !law_.configure(p).empty()) {
      ok_ = false;
      failure_ = "task.config";
    }
    law_.set_turn_rate_curve(s.turn_rate);
    configured_ = {ok_, failure_};
  }
  void start(const BehaviourStart& s) noexcept override {
    std::tie(ok_, failure_) = configured_;
    start_tracking(s);
  }
  Status update(const BehaviourInput& in, GuidanceCommand& g) noexcept override {
    if (!ok_ || !track(in)) return Status::Failed;
    if (!law_.running()) law_.start(in.now);
    math::KinematicState3D own = kinematic(*in.nav);
    own.heading_rad = course_.course(*in.nav);  // the law's own course is its reference's
    tasks::TurnRateCommand c;
    if (have_target_) {
      law_.set_own(own);
      const math::Vec3 own_vel = own.speed_mps * math::body_x_ned(own.heading_rad, 0.0);
      law_.set_target(target_pos_ - own.pos_ned_m, target_vel_ - own_vel);
      law_.update(in.now, seconds(in.dt_s));
      c = law_.command();
    }
    g = course_.setpoint(c, *in.nav, in.dt_s, in.now, speed_);
    // Slow for a turn the hull cannot make at the speed asked, as the dock does.
    if (in.nav->valid)
      g.speed_mps = std::min(g.speed_mps, law_.turn_limited_speed_mps(math::angle_difference(g.heading_rad, in.nav->heading_rad)));
    tasks::TaskEvent e;
    while (law_.poll_event(e)) {
      if (e.kind == tasks::TaskEventKind::Done) return Status::Done;
      if (e.kind == tasks::TaskEventKind::Fault || e.kind == tasks::TaskEventKind::Failed) {
        failure_ = e.code;
        return Status::Failed;
      }
    }
    return Status::Running;
  }

 private:
  tasks::InterceptGuidance law_;
  double speed_;
  std::pair<bool, std::string_view> configured_;  ///< ok_ and failure_ once configured
};

class Dock final : public TargetBehaviour {
 public:
  Dock(const StepArgs& a, const BehaviourSetup& s) : TargetBehaviour(a, law_) {
    tasks::ParamSet p = a.params_of("guidance.dock");
    // The docking vehicle's own dynamics come from its model, not from the plan.
    p["max_speed_mps"] = s.max_speed_mps;
    p["speed_lag_per_s"] = s.speed_lag_per_s;
    p["min_speed_mps"] = std::min(tasks::param_real(p, "min_speed_mps", 0.3), s.max_speed_mps);
    p["max_turn_rate_rps"] = std::min(tasks::param_real(p, "max_turn_rate_rps", 0.5), 0.5 * s.max_turn_rate_rps);
    // A contact's position comes from its own reports (AIS: metres of GNSS noise, a step at
    // each report), so the goal error cannot stay inside 0.2 m for a dwell, and its integral
    // learns that noise rather than a bias of the velocity flown: the contact is declared on
    // the first sample inside, as seed 002 does, and the law has no integral (measured over
    // the envelope, DELFIM: 0 of 100 with both, 72 with neither; docs/validation.md).
    if (tracked_) p["dock_dwell_s"] = 0.0, p["cb_integral_per_s2"] = 0.0;
    if (ok_ && !law_.configure(p).empty()) {
      ok_ = false;
      failure_ = "task.config";
    }
    law_.set_turn_rate_curve(s.turn_rate);
    configured_ = {ok_, failure_};
  }
  void start(const BehaviourStart& s) noexcept override {
    std::tie(ok_, failure_) = configured_;
    start_tracking(s);
  }
  Status update(const BehaviourInput& in, GuidanceCommand& g) noexcept override {
    if (!ok_ || !track(in)) return Status::Failed;
    if (!law_.running()) law_.start(in.now);
    tasks::TurnRateCommand c;
    double speed = 0.0;
    if (have_target_) {
      law_.set_own(kinematic(own_nav(*in.nav)));
      law_.set_platform(target_pos_, target_vel_);
      law_.update(in.now, seconds(in.dt_s));
      c = law_.command();
      speed = c.speed_mps;
    }
    g = c.has_velocity ? velocity_.setpoint(c, *in.nav, in.now) : course_.setpoint(c, *in.nav, in.dt_s, in.now, speed);
    // Slow for a turn the hull cannot make at the speed asked; make way once on course.
    if (c.has_velocity && in.nav->valid)
      g.speed_mps = std::min(g.speed_mps, law_.turn_limited_speed_mps(math::angle_difference(g.heading_rad, in.nav->heading_rad)));
    tasks::TaskEvent e;
    while (law_.poll_event(e))
      if (e.kind == tasks::TaskEventKind::Done) return Status::Done;
    return Status::Running;
  }
  int dock_stage() const noexcept override { return static_cast<int>(law_.stage()); }

 private:
  tasks::DockingGuidance law_;
  std::pair<bool, std::string_view> configured_;  ///< ok_ and failure_ once configured
};

}  // namespace

std::unique_ptr<Behaviour> make_intercept(const StepArgs& a, const BehaviourSetup& s) {
  const double speed = a.numbers.count("speed_mps") ? a.number("speed_mps") : 0.8 * s.max_speed_mps;
  return std::make_unique<Intercept>(a, s, speed);
}

std::unique_ptr<Behaviour> make_dock(const StepArgs& a, const BehaviourSetup& s) { return std::make_unique<Dock>(a, s); }

}  // namespace gannet::primitives::detail
