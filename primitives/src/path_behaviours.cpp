// goto, follow_path, survey_grid: a path-following law of tasks/ along the step's path.

#include <algorithm>
#include <array>
#include <cmath>

#include "behaviours.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/tasks/los_guidance.hpp"
#include "gannet/tasks/search_ball_guidance.hpp"
#include "gannet/tasks/serret_frenet_guidance.hpp"

namespace gannet::primitives::detail {

namespace {

using tasks::GuidanceCommand;

/// The path law the step selects: ILOS (default), the Morvarid search ball, or Serret–Frenet
/// (REFERENCE.md §2.3, §1.2).
std::unique_ptr<tasks::PathFollower> make_law(std::string_view name) {
  if (name == "search_ball") return std::make_unique<tasks::SearchBallGuidance>();
  if (name == "serret_frenet") return std::make_unique<tasks::SerretFrenetGuidance>();
  return std::make_unique<tasks::LosGuidance>();
}

class PathBehaviour final : public Behaviour {
 public:
  /// Configured once, when the mission is loaded: the law, its parameters, the waypoints and
  /// room for the path of every start (the run-in from where the vehicle is, then `points`).
  /// A step that ends the mission comes to rest at the end of its path (the law's
  /// `stop_decel_mps2`, unless the plan or the vehicle file set one): nothing follows to carry
  /// its speed on, and the hold that does cannot stop every hull from cruise speed within its
  /// watch circle (DELFIM: 56 N astern per thruster, docs/validation.md).
  PathBehaviour(std::vector<PathVertex> points, const StepArgs& args, const BehaviourSetup& setup)
      : points_(std::move(points)), law_(make_law(args.text("guidance"))) {
    tasks::ParamSet params = args.params_of(law_->name());
    if (setup.ends_mission && setup.stop_decel_mps2 > 0.0 && law_->schema().find("stop_decel_mps2") != nullptr &&
        tasks::param_real(params, "stop_decel_mps2", 0.0) <= 0.0)
      params["stop_decel_mps2"] = setup.stop_decel_mps2;
    arrival_m_ = tasks::param_real(params, "arrival_radius_m", 2.0);
    speed_mps_ = args.number("speed_mps", 1.0);
    configured_ = law_->configure(params).empty();
    scratch_.reserve(points_.size() + 1);
    law_->reserve_path(points_.size() + 1);
    task_[0] = law_.get();
  }

  void start(const BehaviourStart& s) noexcept override {
    law_->stop(s.now);  // a retry: the earlier attempt's law is still running
    tasks::TaskEvent e;
    while (law_->poll_event(e)) {
    }
    already_there_ = false;
    started_ = false;
    dropped_ = 0;
    offset_ = 0;
    failure_ = {};
    length_ = 0;
    const math::Vec2 from = s.nav.valid ? s.nav.pos_ned_m : s.fallback_pos_ned_m;
    // The run-in from where the vehicle is to the first point is not scored (a turn).
    std::span<const PathVertex> rest(points_);
    if (s.resume_segment && *s.resume_segment > 0 && *s.resume_segment < points_.size()) {
      // Resumed: from here straight to the end of the segment that was being flown (a run-in,
      // not scored), then on along the path.
      offset_ = *s.resume_segment;
      rest = rest.subspan(offset_);
    }
    scratch_.clear();
    scratch_.push_back({from, speed_mps_, true});
    // Starting on (or next to) the first waypoint: fly from there.
    if (!rest.empty() && (rest.front().pos_ned_m - from).norm() < std::max(1.0, arrival_m_)) scratch_.clear(), dropped_ = 1;
    for (const PathVertex& v : rest) scratch_.push_back({v.pos_ned_m, speed_mps_, v.turn});
    if (scratch_.size() < 2) {
      already_there_ = true;
      ok_ = false;
      return;
    }
    ok_ = configured_ && law_->refill_path(scratch_);
    if (!ok_) failure_ = configured_ ? "path.invalid" : "task.config";
    else length_ = law_->path().length();
  }

  Status update(const BehaviourInput& in, GuidanceCommand& g) noexcept override {
    if (already_there_) return Status::Done;
    if (!ok_) return Status::Failed;
    // Already running: a restored run started it to feed back its checkpointed state.
    if (!started_) started_ = law_->running() || law_->start(in.now);
    law_->set_nav(*in.nav);
    law_->update(in.now, std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(in.dt_s)));
    g = law_->command();
    tasks::TaskEvent e;
    while (law_->poll_event(e))
      if (e.kind == tasks::TaskEventKind::Failed) {
        failure_ = e.code;
        return Status::Failed;
      }
    return law_->finished() ? Status::Done : Status::Running;
  }
  std::string_view failure() const noexcept override { return failure_; }
  std::span<tasks::SystemTask* const> tasks() const noexcept override {
    return ok_ ? std::span<tasks::SystemTask* const>(task_) : std::span<tasks::SystemTask* const>();
  }
  std::optional<double> cross_track_at(const math::Vec2& pos) const noexcept override {
    if (!started_ || !ok_ || law_->finished()) return std::nullopt;
    const tasks::Path& path = law_->path();
    const std::size_t i = std::min(law_->progress().segment, path.segments() - 1);
    // Turns and the run-in are not scored (read from the path itself: the law's progress is
    // not computed before its first update).
    if (path.point(i).turn) return std::nullopt;
    const math::Vec2 a = path.point(i).pos_ned_m, b = path.point(i + 1).pos_ned_m;
    const math::Vec2 ab = b - a, ap = pos - a;
    const double len = ab.norm();
    if (len < 1e-9) return std::nullopt;
    return (ab.x() * ap.y() - ab.y() * ap.x()) / len;  // positive to starboard of the track
  }
  double progress() const noexcept override {
    if (already_there_) return 1.0;
    return length_ > 0 && started_ ? std::clamp(law_->progress().along_path_m / length_, 0.0, 1.0) : 0.0;
  }
  std::size_t path_ahead(double distance_m, std::span<math::Vec2> out) const noexcept override {
    if (!started_ || !ok_ || law_->finished() || out.size() < 2) return 0;
    const tasks::Path& path = law_->path();
    const std::size_t seg = std::min(law_->progress().segment, path.segments() - 1);
    const double along = std::clamp(law_->progress().along_segment_m, 0.0, path.segment_length(seg));
    const math::Vec2 a = path.point(seg).pos_ned_m, b = path.point(seg + 1).pos_ned_m;
    const double len = path.segment_length(seg);
    out[0] = len > 1e-9 ? math::Vec2(a + (b - a) * (along / len)) : a;
    std::size_t n = 1;
    double left = distance_m;
    // Dense paths (a survey's turns are sampled every few metres) are thinned so the horizon,
    // not the sampling, bounds what is tested: a point is kept once it is 1/out.size() of the
    // distance from the last kept one, and always at a corner (> 20°).
    const double min_gap = distance_m / static_cast<double>(out.size());
    math::Vec2 last = out[0];
    for (std::size_t k = seg + 1; k < path.size() && left > 0 && n < out.size(); ++k) {
      const math::Vec2 p = path.point(k).pos_ned_m;
      const double step = (p - last).norm();
      const bool final = k + 1 == path.size() || step >= left;
      const bool corner =
          k + 1 < path.size() && std::abs(math::angle_difference(path.segment_angle(k), path.segment_angle(k - 1))) > 0.35;
      if (step < min_gap && !final && !corner) continue;
      if (step >= left) {
        out[n++] = last + (p - last) * (left / step);
        break;
      }
      left -= step;
      out[n++] = p;
      last = p;
    }
    return n;
  }
  std::optional<std::size_t> path_segment() const noexcept override {
    if (!started_ || !ok_) return std::nullopt;
    return law_->progress().segment + dropped_ + offset_;
  }

 private:
  std::vector<PathVertex> points_;        ///< the step's waypoints
  std::vector<tasks::PathPoint> scratch_;  ///< the path of a start (reserved: refilled in place)
  double arrival_m_ = 2.0, speed_mps_ = 1.0;
  bool configured_ = false;  ///< the law took its parameters
  std::size_t dropped_ = 0;  ///< the start point, dropped when it was on the first waypoint
  std::size_t offset_ = 0;   ///< the path was built from this segment on (a resumed instance)
  std::unique_ptr<tasks::PathFollower> law_;
  std::array<tasks::SystemTask*, 1> task_{};
  bool already_there_ = false;
  bool ok_ = false;
  bool started_ = false;
  double length_ = 0;
  std::string_view failure_;
};

std::vector<PathVertex> vertices(const StepArgs& a, std::string_view name) {
  std::vector<PathVertex> out;
  if (auto it = a.points.find(name); it != a.points.end())
    for (const math::Vec2& p : it->second) out.push_back({p, false});
  return out;
}

}  // namespace

std::unique_ptr<Behaviour> make_goto(const StepArgs& a, const BehaviourSetup& s) {
  auto to = vertices(a, "to");
  if (to.empty()) return make_failed("goto.no_point", true);
  return std::make_unique<PathBehaviour>(std::move(to), a, s);
}

std::unique_ptr<Behaviour> make_follow_path(const StepArgs& a, const BehaviourSetup& s) {
  return std::make_unique<PathBehaviour>(vertices(a, "path"), a, s);
}

std::unique_ptr<Behaviour> make_survey_grid(const StepArgs& a, const BehaviourSetup& s) {
  return std::make_unique<PathBehaviour>(a.generated_path, a, s);
}

}  // namespace gannet::primitives::detail
