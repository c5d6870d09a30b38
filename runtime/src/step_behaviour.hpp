#pragma once
// What each primitive kind does while its step runs: the system tasks it drives and when it
// reports done or failed. Created by the start_step action, dropped by stop_step.

#include <memory>
#include <optional>

#include "gannet/math/signals.hpp"
#include "gannet/missions/plan.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/los_guidance.hpp"

namespace gannet::runtime {

struct BehaviourContext {
  double t_s = 0;              ///< mission time
  double step_time_s = 0;      ///< time the step has been running (frozen while paused)
  double dt_s = 0;
  math::Time now{};
  const math::NavState* nav = nullptr;
  const missions::Plan* plan = nullptr;
  double max_speed_mps = 1;
};

class StepBehaviour {
 public:
  enum class Status { Running, Done, Failed };
  virtual ~StepBehaviour() = default;
  /// One period. Motion behaviours fill `guidance`; others leave it alone.
  virtual Status update(const BehaviourContext& c, tasks::GuidanceCommand& guidance) = 0;
  [[nodiscard]] virtual bool motion() const = 0;
  /// Cross-track error of path-following behaviours from the position the guidance sees.
  [[nodiscard]] virtual std::optional<double> cross_track_m() const { return std::nullopt; }
  /// The same for a given (true) position, on the segment the guidance is tracking; nullopt
  /// where it is not scored (turns, transits, not a path).
  [[nodiscard]] virtual std::optional<double> cross_track_at(const math::Vec2& pos) const {
    (void)pos;
    return std::nullopt;
  }
  [[nodiscard]] virtual double progress() const { return 0; }  ///< 0..1 of the step
  /// Dock/intercept results.
  [[nodiscard]] virtual std::optional<double> miss_distance_m() const { return std::nullopt; }
  [[nodiscard]] virtual std::optional<bool> docked() const { return std::nullopt; }
  /// Path behaviours: the segment being flown, numbered on the path as make_behaviour builds
  /// it ([start, p0, p1, ...]: segment k flies towards point k+1). For checkpoints.
  [[nodiscard]] virtual std::optional<std::size_t> path_segment() const { return std::nullopt; }
  [[nodiscard]] virtual std::optional<double> dock_rel_speed_mps() const { return std::nullopt; }
};

/// Creates the behaviour of a primitive step from the vehicle's estimated position. With
/// `resume_segment` (a path_segment() of an earlier instance, after a restart) a path
/// behaviour flies from here straight to that segment's end and on, instead of from the start.
std::unique_ptr<StepBehaviour> make_behaviour(const missions::PlanStep& step, const math::NavState& nav,
                                              const BehaviourContext& c,
                                              std::optional<std::size_t> resume_segment = std::nullopt);

/// Station keeping about `at` within `radius_m` (also used to hold position while paused).
tasks::GuidanceCommand hold_point(const BehaviourContext& c, const math::Vec2& at, double radius_m, double max_speed_mps);

/// Position of a plan target at mission time t (straight line, constant speed).
math::Vec2 target_position(const missions::PlanTarget& target, double t_s);

}  // namespace gannet::runtime
