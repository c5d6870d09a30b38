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
  /// `vertices[0]` is where the vehicle starts (a run-in, not scored).
  PathBehaviour(std::vector<PathVertex> vertices, const StepArgs& args, std::size_t offset)
      : offset_(offset), law_(make_law(args.text("guidance"))) {
    // Starting on (or next to) the first waypoint: fly from there.
    const tasks::ParamSet& params = args.params_of(law_->name());
    const double arrival = tasks::param_real(params, "arrival_radius_m", 2.0);
    if (vertices.size() >= 2 && (vertices[1].pos_ned_m - vertices[0].pos_ned_m).norm() < std::max(1.0, arrival)) {
      vertices.erase(vertices.begin());
      dropped_ = 1;
    }
    if (vertices.size() < 2) {
      already_there_ = true;
      return;
    }
    const double speed = args.number("speed_mps", 1.0);
    std::vector<tasks::PathPoint> pts;
    pts.reserve(vertices.size());
    for (const PathVertex& v : vertices) pts.push_back({v.pos_ned_m, speed, v.turn});
    const auto diags = law_->configure(params);
    ok_ = diags.empty() && law_->set_path(tasks::Path(std::move(pts)));
    if (!ok_) failure_ = diags.empty() ? "path.invalid" : "task.config";
    length_ = law_->path().length();
    task_[0] = law_.get();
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

math::Vec2 start_of(const BehaviourSetup& s) { return s.nav.valid ? s.nav.pos_ned_m : s.fallback_pos_ned_m; }

/// Builds the path behaviour from the vehicle's position and `points` (turn flags of each),
/// resuming at `setup.resume_segment` if set.
std::unique_ptr<Behaviour> path_from(std::vector<PathVertex> points, const StepArgs& a, const BehaviourSetup& s) {
  std::vector<PathVertex> path;
  path.reserve(points.size() + 1);
  path.push_back({start_of(s), true});  // the run-in to the first point is not scored
  for (const PathVertex& p : points) path.push_back(p);
  std::size_t offset = 0;
  if (s.resume_segment && *s.resume_segment > 0 && *s.resume_segment + 1 < path.size()) {
    // Resumed: from here straight to the end of the segment that was being flown (a run-in,
    // not scored), then on along the path.
    offset = *s.resume_segment;
    path.erase(path.begin() + 1, path.begin() + static_cast<std::ptrdiff_t>(offset) + 1);
    path[0] = {start_of(s), true};
  }
  return std::make_unique<PathBehaviour>(std::move(path), a, offset);
}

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
  return path_from(std::move(to), a, s);
}

std::unique_ptr<Behaviour> make_follow_path(const StepArgs& a, const BehaviourSetup& s) {
  return path_from(vertices(a, "path"), a, s);
}

std::unique_ptr<Behaviour> make_survey_grid(const StepArgs& a, const BehaviourSetup& s) {
  return path_from(a.generated_path, a, s);
}

}  // namespace gannet::primitives::detail
