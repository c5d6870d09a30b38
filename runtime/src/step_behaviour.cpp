#include "step_behaviour.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "gannet/math/angles.hpp"

namespace gannet::runtime {

namespace {

using Status = StepBehaviour::Status;
using tasks::GuidanceCommand;
constexpr double kDeg = std::numbers::pi / 180.0;

math::Vec2 vec(const missions::Point2& p) { return {p.north_m, p.east_m}; }

GuidanceCommand setpoint(math::Time now, double heading_rad, double speed_mps) {
  GuidanceCommand g;
  g.stamp = now;
  g.mode = GuidanceCommand::Mode::Setpoint;
  g.heading_rad = math::wrap_pi(heading_rad);
  g.speed_mps = speed_mps;
  return g;
}
double bearing(const math::Vec2& from, const math::Vec2& to) { return std::atan2(to.y() - from.y(), to.x() - from.x()); }

/// goto, follow_path, survey_grid: integral line-of-sight guidance along a path.
class PathBehaviour final : public StepBehaviour {
 public:
  /// `turn[i]`: point i is on a turn (not a straight line to be scored for cross-track).
  PathBehaviour(std::vector<math::Vec2> points, double speed_mps, double arrival_m, std::vector<bool> turn = {}) {
    turn.resize(points.size(), false);
    // Starting on (or next to) the first waypoint: fly from there.
    if (points.size() >= 2 && (points[1] - points[0]).norm() < std::max(1.0, arrival_m)) {
      points.erase(points.begin());
      turn.erase(turn.begin());
      dropped_ = 1;
    }
    if (points.size() < 2) {
      already_there_ = true;
      return;
    }
    std::vector<tasks::PathPoint> pts;
    for (std::size_t i = 0; i < points.size(); ++i) pts.push_back({points[i], speed_mps, turn[i]});
    tasks::ParamSet params{{"speed_mps", speed_mps}, {"arrival_radius_m", arrival_m}};
    ok_ = los_.configure(params).empty() && los_.set_path(tasks::Path(std::move(pts)));
    length_ = los_.path().length();
  }
  Status update(const BehaviourContext& c, GuidanceCommand& g) override {
    if (already_there_) return Status::Done;
    if (!ok_) return Status::Failed;
    if (!started_) {
      los_.start(c.now);
      started_ = true;
    }
    los_.set_nav(*c.nav);
    los_.update(c.now, std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(c.dt_s)));
    g = los_.command();
    tasks::TaskEvent e;
    while (los_.poll_event(e)) {
      if (e.kind == tasks::TaskEventKind::Failed) return Status::Failed;
    }
    return los_.finished() ? Status::Done : Status::Running;
  }
  bool motion() const override { return true; }
  std::optional<double> cross_track_m() const override {
    if (!started_ || los_.finished() || los_.progress().on_turn) return std::nullopt;
    return los_.progress().cross_track_m;
  }
  std::optional<double> cross_track_at(const math::Vec2& pos) const override {
    if (!cross_track_m()) return std::nullopt;
    const tasks::Path& path = los_.path();
    const std::size_t i = std::min(los_.progress().segment, path.segments() - 1);
    const math::Vec2 a = path.point(i).pos_ned_m, b = path.point(i + 1).pos_ned_m;
    const math::Vec2 ab = b - a, ap = pos - a;
    const double len = ab.norm();
    if (len < 1e-9) return std::nullopt;
    return (ab.x() * ap.y() - ab.y() * ap.x()) / len;  // positive to starboard of the track
  }
  double progress() const override { return length_ > 0 ? std::clamp(los_.progress().along_path_m / length_, 0.0, 1.0) : 0; }
  std::optional<std::size_t> path_segment() const override {
    if (!started_ || !ok_) return std::nullopt;
    return los_.progress().segment + dropped_ + offset_;
  }
  /// The path was built from `offset` points on (a resumed instance).
  void set_offset(std::size_t offset) { offset_ = offset; }

 private:
  tasks::LosGuidance los_;
  std::size_t dropped_ = 0;  ///< the start point, dropped when it was on the first waypoint
  std::size_t offset_ = 0;
  bool already_there_ = false;
  bool ok_ = false;
  bool started_ = false;
  double length_ = 0;
};

class HoldHeadingBehaviour final : public StepBehaviour {
 public:
  HoldHeadingBehaviour(double heading_rad, double speed, double duration) : h_(heading_rad), u_(speed), d_(duration) {}
  Status update(const BehaviourContext& c, GuidanceCommand& g) override {
    g = setpoint(c.now, h_, u_);
    return c.step_time_s >= d_ ? Status::Done : Status::Running;
  }
  bool motion() const override { return true; }
  double progress() const override { return 0; }

 private:
  double h_, u_, d_;
};

}  // namespace
GuidanceCommand hold_point(const BehaviourContext& c, const math::Vec2& at, double radius, double max_speed);
namespace {

class StationKeepBehaviour final : public StepBehaviour {
 public:
  StationKeepBehaviour(math::Vec2 at, double radius, double duration) : at_(at), r_(radius), d_(duration) {}
  Status update(const BehaviourContext& c, GuidanceCommand& g) override {
    g = hold_point(c, at_, r_, std::min(1.5, c.max_speed_mps));
    return c.step_time_s >= d_ ? Status::Done : Status::Running;
  }
  bool motion() const override { return true; }

 private:
  math::Vec2 at_;
  double r_, d_;
};

class WaitBehaviour final : public StepBehaviour {
 public:
  explicit WaitBehaviour(double duration) : d_(duration) {}
  Status update(const BehaviourContext& c, GuidanceCommand&) override {
    return c.step_time_s >= d_ ? Status::Done : Status::Running;
  }
  bool motion() const override { return false; }

 private:
  double d_;
};

/// Intercept a target moving on a straight line: steer for the collision point (the
/// constant-bearing course that proportional navigation converges to, REFERENCE.md §3).
class InterceptBehaviour final : public StepBehaviour {
 public:
  explicit InterceptBehaviour(missions::PlanTarget target) : target_(std::move(target)) {}
  Status update(const BehaviourContext& c, GuidanceCommand& g) override {
    const math::Vec2 pos = c.nav->pos_ned_m;
    const math::Vec2 tp = target_position(target_, c.t_s);
    const math::Vec2 tv = target_.speed_mps * math::Vec2(std::cos(target_.heading_rad), std::sin(target_.heading_rad));
    const double d = (tp - pos).norm();
    miss_ = std::min(miss_.value_or(1e18), d);
    if (d < kCapture_m) return Status::Done;
    const double v = 0.9 * c.max_speed_mps;
    // Solve |tp + tv t - pos| = v t for the earliest t > 0.
    const math::Vec2 r = tp - pos;
    const double a = tv.squaredNorm() - v * v, b = 2 * r.dot(tv), cc = r.squaredNorm();
    double t = d / std::max(v, 0.1);
    if (std::abs(a) > 1e-9) {
      const double disc = b * b - 4 * a * cc;
      if (disc >= 0) {
        const double t1 = (-b - std::sqrt(disc)) / (2 * a), t2 = (-b + std::sqrt(disc)) / (2 * a);
        const double best = t1 > 0 && t2 > 0 ? std::min(t1, t2) : std::max(t1, t2);
        if (best > 0) t = best;
      }
    }
    g = setpoint(c.now, bearing(pos, tp + tv * t), v);
    return Status::Running;
  }
  bool motion() const override { return true; }
  std::optional<double> miss_distance_m() const override { return miss_; }

 private:
  static constexpr double kCapture_m = 2.0;
  missions::PlanTarget target_;
  std::optional<double> miss_;
};

/// Dock alongside a moving target in three stages (REFERENCE.md §3): (1) 10 m astern and 20 m
/// out on the chosen side at target speed + 2 m/s, (2) 5 m alongside at + 1 m/s, (3) final
/// approach to 2.5 m alongside matching the target's speed; docked when within 1 m of the
/// berth with relative speed under 0.2 m/s for 3 s.
class DockBehaviour final : public StepBehaviour {
 public:
  DockBehaviour(missions::PlanTarget target, bool starboard) : target_(std::move(target)), side_(starboard ? 1.0 : -1.0) {}
  Status update(const BehaviourContext& c, GuidanceCommand& g) override {
    const double h = target_.heading_rad;
    const math::Vec2 fwd(std::cos(h), std::sin(h)), right(-std::sin(h), std::cos(h));
    const math::Vec2 tp = target_position(target_, c.t_s);
    const math::Vec2 tv = target_.speed_mps * fwd;
    const math::Vec2 pos = c.nav->pos_ned_m;
    const double vt = target_.speed_mps;
    const double offsets[3][2] = {{-10.0, 20.0}, {0.0, 5.0}, {0.0, 2.5}};
    const double extra[3] = {2.0, 1.0, 0.1};
    const math::Vec2 berth = tp + fwd * offsets[stage_][0] + right * (side_ * offsets[stage_][1]);
    const math::Vec2 to = berth - pos;
    const double d = to.norm();
    rel_speed_ = (c.nav->vel_ned_mps - tv).norm();
    if (stage_ < 2 && d < (stage_ == 0 ? 6.0 : 2.5)) ++stage_;
    if (stage_ == 2 && d < 1.0 && rel_speed_ < 0.2) {
      settled_s_ += c.dt_s;
      if (settled_s_ >= 3.0) {
        docked_ = true;
        return Status::Done;
      }
    } else {
      settled_s_ = 0;
    }
    // Steer for where the berth will be, close at a speed that falls to the target's.
    const double along = to.dot(fwd);
    const double lead = std::clamp(d / std::max(vt + extra[stage_], 0.5), 0.0, 20.0);
    const math::Vec2 ahead = stage_ == 2 ? math::Vec2(fwd * 6.0) : math::Vec2(math::Vec2::Zero());
    const math::Vec2 aim = berth + tv * (stage_ == 2 ? 0.0 : lead) + ahead;
    double speed = stage_ == 2 ? vt + std::clamp(0.4 * along, -0.5, extra[stage_] + 0.5) : vt + extra[stage_];
    speed = std::clamp(speed, 0.0, c.max_speed_mps);
    g = setpoint(c.now, bearing(pos, aim), speed);
    return Status::Running;
  }
  bool motion() const override { return true; }
  std::optional<bool> docked() const override { return docked_; }
  std::optional<double> dock_rel_speed_mps() const override { return rel_speed_; }

 private:
  missions::PlanTarget target_;
  double side_;
  int stage_ = 0;
  double settled_s_ = 0;
  bool docked_ = false;
  double rel_speed_ = 0;
};

}  // namespace

/// Hold a point within a watch circle: steer back at a speed that grows with the distance
/// outside the circle; inside it, drift with zero thrust (minimal thrust inside the circle).
GuidanceCommand hold_point(const BehaviourContext& c, const math::Vec2& at, double radius, double max_speed) {
  const math::Vec2 pos = c.nav->pos_ned_m;
  const double d = (at - pos).norm();
  // Inside the circle: hold the heading at zero speed (the speed controller brakes with
  // astern thrust, then idles), rather than coasting on.
  if (d <= 0.6 * radius) return setpoint(c.now, c.nav->heading_rad, 0.0);
  return setpoint(c.now, bearing(pos, at), std::clamp(0.25 * (d - 0.5 * radius), 0.2, max_speed));
}

math::Vec2 target_position(const missions::PlanTarget& t, double t_s) {
  return vec(t.start.ned) + t.speed_mps * t_s * math::Vec2(std::cos(t.heading_rad), std::sin(t.heading_rad));
}

std::unique_ptr<StepBehaviour> make_behaviour(const missions::PlanStep& s, const math::NavState& nav,
                                              const BehaviourContext& c, std::optional<std::size_t> resume_segment) {
  const std::string& k = s.kind->name;
  auto points = [&](const char* name) {
    std::vector<math::Vec2> out;
    if (auto it = s.points.find(name); it != s.points.end())
      for (const auto& p : it->second) out.push_back(vec(p.ned));
    return out;
  };
  const math::Vec2 here = nav.valid ? nav.pos_ned_m : vec(c.plan->start);
  if (k == "goto") {
    auto to = points("to");
    return std::make_unique<PathBehaviour>(std::vector<math::Vec2>{here, to.at(0)}, s.number("speed_mps"),
                                           s.number("radius_m", 5));
  }
  if (k == "follow_path" || k == "survey_grid") {
    std::vector<math::Vec2> path{here};
    std::vector<bool> turn{true};  // the run-in to the first point is not scored
    if (k == "follow_path") {
      for (const auto& p : points("path")) path.push_back(p), turn.push_back(false);
    } else if (s.survey) {
      // Only the transects are straight lines to score; turns and transits are not.
      std::vector<bool> on_transect(s.survey->waypoints.size(), false);
      for (const auto& [first, last] : s.survey->transects)
        for (std::size_t i = first; i < last && i < on_transect.size(); ++i) on_transect[i] = true;
      for (std::size_t i = 0; i < s.survey->waypoints.size(); ++i) {
        path.push_back(vec(s.survey->waypoints[i]));
        turn.push_back(!on_transect[i]);
      }
    }
    std::size_t offset = 0;
    if (resume_segment && *resume_segment > 0 && *resume_segment + 1 < path.size()) {
      // Resumed: from here straight to the end of the segment that was being flown (a run-in,
      // not scored), then on along the path.
      offset = *resume_segment;
      path.erase(path.begin() + 1, path.begin() + static_cast<std::ptrdiff_t>(offset) + 1);
      turn.erase(turn.begin() + 1, turn.begin() + static_cast<std::ptrdiff_t>(offset) + 1);
      path[0] = here;
      turn[0] = true;
    }
    auto b = std::make_unique<PathBehaviour>(std::move(path), s.number("speed_mps"), 3.0, std::move(turn));
    b->set_offset(offset);
    return b;
  }
  if (k == "hold_heading")
    return std::make_unique<HoldHeadingBehaviour>(s.number("heading_deg") * kDeg, s.number("speed_mps"), s.number("duration_s"));
  if (k == "station_keep")
    return std::make_unique<StationKeepBehaviour>(points("at").at(0), s.number("radius_m", 5), s.number("duration_s"));
  if (k == "wait") return std::make_unique<WaitBehaviour>(s.number("duration_s"));
  if (k == "intercept") return std::make_unique<InterceptBehaviour>(c.plan->targets.at(s.text("target")));
  if (k == "dock") return std::make_unique<DockBehaviour>(c.plan->targets.at(s.text("target")), s.text("side") == "starboard");
  return nullptr;  // signal, wait_signal: the net alone
}

}  // namespace gannet::runtime
