// hold_heading, station_keep, wait.

#include <array>

#include "behaviours.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/tasks/station_keeping.hpp"

namespace gannet::primitives::detail {

namespace {

using tasks::GuidanceCommand;

math::Duration seconds(double s) { return std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

/// hold_heading: a heading and speed setpoint for the loop's heading and speed controllers.
class HoldHeading final : public Behaviour {
 public:
  HoldHeading(double heading_rad, double speed_mps, double duration_s) : h_(heading_rad), u_(speed_mps), d_(duration_s) {}
  Status update(const BehaviourInput& in, GuidanceCommand& g) noexcept override {
    g.stamp = in.now;
    g.mode = GuidanceCommand::Mode::Setpoint;
    g.heading_rad = math::wrap_pi(h_);
    g.speed_mps = u_;
    return in.step_time_s >= d_ ? Status::Done : Status::Running;
  }
  double progress() const noexcept override { return 0.0; }

 private:
  double h_, u_, d_;
};

/// station_keep, wait (unless it drifts): the StationKeeping task about a point for a duration;
/// wait's point is where the vehicle is when the step starts (`here`).
class Station final : public Behaviour {
 public:
  Station(const tasks::ParamSet& params, double duration_s, bool motion, bool here)
      : d_(duration_s), motion_(motion), here_(here) {
    ok_ = task_.configure(params).empty();
    tasks_[0] = &task_;
  }
  void start(const BehaviourStart& s) noexcept override {
    task_.stop(s.now);  // a retry: the earlier attempt's task is still running
    tasks::TaskEvent e;
    while (task_.poll_event(e)) {
    }
    if (here_) task_.set_point(s.nav.valid ? s.nav.pos_ned_m : s.fallback_pos_ned_m);
  }
  Status update(const BehaviourInput& in, GuidanceCommand& g) noexcept override {
    if (!ok_) return Status::Failed;
    if (!task_.running()) task_.start(in.now);
    task_.set_nav(*in.nav);
    task_.update(in.now, seconds(in.dt_s));
    g = task_.command();
    tasks::TaskEvent e;
    while (task_.poll_event(e)) {
    }
    return in.step_time_s >= d_ ? Status::Done : Status::Running;
  }
  bool motion() const noexcept override { return motion_; }
  std::string_view failure() const noexcept override { return ok_ ? std::string_view() : "task.config"; }
  std::span<tasks::SystemTask* const> tasks() const noexcept override { return tasks_; }

 private:
  tasks::StationKeeping task_;
  std::array<tasks::SystemTask*, 1> tasks_{};
  double d_;
  bool motion_;
  bool here_;
  bool ok_ = false;
};

/// wait with "drift": true: nothing commanded, the vehicle coasts and drifts.
class Drift final : public Behaviour {
 public:
  explicit Drift(double duration_s) : d_(duration_s) {}
  Status update(const BehaviourInput& in, GuidanceCommand& g) noexcept override {
    g.stamp = in.now;
    g.mode = GuidanceCommand::Mode::Stop;
    return in.step_time_s >= d_ ? Status::Done : Status::Running;
  }
  bool motion() const noexcept override { return false; }

 private:
  double d_;
};

class Failed final : public Behaviour {
 public:
  Failed(std::string_view code, bool motion) : code_(code), motion_(motion) {}
  Status update(const BehaviourInput&, GuidanceCommand&) noexcept override { return Status::Failed; }
  bool motion() const noexcept override { return motion_; }
  std::string_view failure() const noexcept override { return code_; }

 private:
  std::string_view code_;
  bool motion_;
};

}  // namespace

std::unique_ptr<Behaviour> make_failed(std::string_view code, bool motion) { return std::make_unique<Failed>(code, motion); }

std::unique_ptr<Behaviour> make_hold_heading(const StepArgs& a, const BehaviourSetup&) {
  return std::make_unique<HoldHeading>(math::deg_to_rad(a.number("heading_deg")), a.number("speed_mps"),
                                       a.number("duration_s"));
}

std::unique_ptr<Behaviour> make_station_keep(const StepArgs& a, const BehaviourSetup&) {
  return std::make_unique<Station>(a.params_of("guidance.station_keep"), a.number("duration_s"), true, false);
}

std::unique_ptr<Behaviour> make_wait(const StepArgs& a, const BehaviourSetup&) {
  if (a.number("drift", 0.0) != 0.0) return std::make_unique<Drift>(a.number("duration_s"));
  // Station keeping where the wait began. wait does not own the actuators in the net (it may
  // run beside a motion step): the loop uses its command only while no motion step runs.
  return std::make_unique<Station>(a.params_of("guidance.station_keep"), a.number("duration_s"), false, true);
}

}  // namespace gannet::primitives::detail
