#include "gannet/primitives/primitive.hpp"

#include <cmath>
#include <stdexcept>

#include "behaviours.hpp"
#include "gannet/primitives/behaviour.hpp"
#include "gannet/tasks/docking_guidance.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "gannet/tasks/intercept_guidance.hpp"
#include "gannet/tasks/los_guidance.hpp"
#include "gannet/tasks/search_ball_guidance.hpp"
#include "gannet/tasks/serret_frenet_guidance.hpp"
#include "gannet/tasks/station_keeping.hpp"
#include "gannet/tasks/target_tracker.hpp"

namespace gannet::primitives {

const PrimitiveParam* PrimitiveKind::find_param(std::string_view n) const noexcept {
  for (const PrimitiveParam& p : params)
    if (p.name == n) return &p;
  return nullptr;
}

const TaskUse* PrimitiveKind::find_task(std::string_view task) const noexcept {
  for (const TaskUse& t : tasks)
    if (t.task == task) return &t;
  return nullptr;
}

std::string_view role_name(TransitionRole role) noexcept {
  switch (role) {
    case TransitionRole::None: return "none";
    case TransitionRole::Start: return "start";
    case TransitionRole::Finish: return "finish";
    case TransitionRole::Fail: return "fail";
    case TransitionRole::Timeout: return "timeout";
    case TransitionRole::Preempt: return "preempt";
    case TransitionRole::Raise: return "raise";
    case TransitionRole::Pass: return "pass";
    case TransitionRole::Begin: return "begin";
    case TransitionRole::End: return "end";
  }
  return "none";
}

namespace {

/// Builds the template of `k` and, if `roles` is set, the role of each transition.
engine::Net build_template(const PrimitiveKind& k, std::vector<TransitionRole>* roles) {
  using engine::PlaceId;
  using engine::TransitionId;
  const Lifecycle lifecycle = k.lifecycle;
  const bool motion = k.motion;
  engine::NetBuilder b(k.name);
  auto role = [&](TransitionId t, TransitionRole r) {
    if (roles == nullptr) return;
    if (roles->size() <= t) roles->resize(t + 1, TransitionRole::None);
    (*roles)[t] = r;
  };
  const PlaceId ready = b.add_place("ready");
  const PlaceId done = b.add_place("done");
  const PlaceId failed = b.add_place("failed");
  const PlaceId paused = b.add_place("paused");
  const PlaceId abort = b.add_place("abort_requested");

  switch (lifecycle) {
    case Lifecycle::Tasks: {
      const PlaceId running = b.add_place("running");
      std::optional<PlaceId> actuators;
      if (motion) actuators = b.add_place("actuators");
      const TransitionId start = b.add_transition("start");
      b.add_input(start, ready);
      b.add_output(start, running);
      b.add_inhibitor(start, paused);  // a paused mission starts nothing new
      if (actuators) b.add_input(start, *actuators);
      b.add_action(start, kActionStart);
      role(start, TransitionRole::Start);
      auto finish = [&](const char* id, std::string_view event, PlaceId to, TransitionRole r) {
        const TransitionId t = b.add_transition(id);
        role(t, r);
        b.add_input(t, running);
        b.add_output(t, to);
        if (actuators) b.add_output(t, *actuators);
        b.set_event(t, event);
        b.add_action(t, kActionStop);
      };
      finish("finish", kEventDone, done, TransitionRole::Finish);
      finish("fail", kEventFailed, failed, TransitionRole::Fail);
      finish("time_out", kEventTimeout, failed, TransitionRole::Timeout);
      // Abort preempts the running step: stop its tasks, give the actuators back.
      const TransitionId preempt = b.add_transition("preempt", kAbortPriority);
      role(preempt, TransitionRole::Preempt);
      b.add_input(preempt, running);
      b.add_read(preempt, abort);
      if (actuators) b.add_output(preempt, *actuators);
      b.add_action(preempt, kActionStop);
      break;
    }
    case Lifecycle::RaiseSignal: {
      const PlaceId signal = b.add_place("signal");
      // The signal place holds at most one token: raising an already raised signal keeps it.
      const TransitionId raise = b.add_transition("raise");
      role(raise, TransitionRole::Raise);
      b.add_input(raise, ready);
      b.add_output(raise, done);
      b.add_inhibitor(raise, signal);
      b.add_output(raise, signal);
      b.add_inhibitor(raise, paused);
      const TransitionId again = b.add_transition("raise_again");
      role(again, TransitionRole::Raise);
      b.add_input(again, ready);
      b.add_output(again, done);
      b.add_read(again, signal);
      b.add_inhibitor(again, paused);
      break;
    }
    case Lifecycle::WaitSignal: {
      const PlaceId signal = b.add_place("signal");
      const TransitionId pass = b.add_transition("pass");
      role(pass, TransitionRole::Pass);
      b.add_input(pass, ready);
      b.add_output(pass, done);
      b.add_read(pass, signal);
      b.add_inhibitor(pass, paused);
      break;
    }
  }
  (void)failed;
  engine::Net net = b.build();
  if (roles != nullptr) roles->resize(net.transition_count(), TransitionRole::None);
  return net;
}

}  // namespace

engine::Net PrimitiveKind::make_template() const { return build_template(*this, nullptr); }

std::vector<TransitionRole> PrimitiveKind::transition_roles() const {
  std::vector<TransitionRole> roles;
  (void)build_template(*this, &roles);
  return roles;
}

double StepArgs::number(std::string_view name, double fallback) const {
  auto it = numbers.find(name);
  return it == numbers.end() ? fallback : it->second;
}

std::string_view StepArgs::text(std::string_view name) const {
  auto it = texts.find(name);
  return it == texts.end() ? std::string_view() : std::string_view(it->second);
}

const tasks::ParamSet& StepArgs::params_of(std::string_view task) const {
  static const tasks::ParamSet kNone;
  auto it = task_params.find(task);
  return it == task_params.end() ? kNone : it->second;
}

math::Diagnostics resolve_task_params(const TaskUse& use, const StepArgs& step, const tasks::ParamSet& vehicle,
                                      const tasks::ParamSet& overrides, tasks::ParamSet& out) {
  tasks::ParamSet p = use.defaults;
  for (const auto& [k, v] : vehicle) p[k] = v;
  for (const ParamBinding& b : use.from_step) {
    const tasks::ParamSpec* spec = use.schema->find(b.task_param);
    if (spec == nullptr) continue;
    std::string_view name = b.step_param;
    int component = -1;  // a Point's north (0) or east (1)
    if (name.ends_with(".n")) component = 0, name.remove_suffix(2);
    else if (name.ends_with(".e")) component = 1, name.remove_suffix(2);
    if (component >= 0) {
      if (auto it = step.points.find(name); it != step.points.end() && !it->second.empty())
        p[b.task_param] = it->second.front()[component];
    } else if (auto n = step.numbers.find(name); n != step.numbers.end()) {
      const double v = n->second * b.scale;
      if (spec->type == tasks::ParamType::Integer) p[b.task_param] = static_cast<std::int64_t>(v);
      else if (spec->type == tasks::ParamType::Boolean) p[b.task_param] = v != 0.0;
      else p[b.task_param] = v;
    } else if (auto t = step.texts.find(name); t != step.texts.end()) {
      p[b.task_param] = t->second;
    }
  }
  for (const auto& [k, v] : overrides) p[k] = v;
  math::Diagnostics d = use.schema->validate(p);
  if (d.empty()) out = use.schema->with_defaults(p);
  return d;
}

const PrimitiveKind* PrimitiveRegistry::find(std::string_view n) const noexcept {
  for (const PrimitiveKind& k : kinds_)
    if (k.name == n) return &k;
  return nullptr;
}

std::string PrimitiveRegistry::names() const {
  std::string out;
  for (const PrimitiveKind& k : kinds_) {
    if (!out.empty()) out += ", ";
    out += k.name;
  }
  return out;
}

void PrimitiveRegistry::add(PrimitiveKind kind) {
  if (find(kind.name) != nullptr) throw std::invalid_argument("primitive '" + kind.name + "' registered twice");
  kinds_.push_back(std::move(kind));
}

namespace {

PrimitiveParam number(std::string name, std::string unit, std::optional<double> min, std::optional<double> max,
                      std::string description, std::optional<double> default_value = std::nullopt,
                      bool exclusive_min = false) {
  PrimitiveParam p;
  p.name = std::move(name);
  p.kind = ParamKind::Number;
  p.unit = std::move(unit);
  p.min = min;
  p.max = max;
  p.exclusive_min = exclusive_min;
  p.required = !default_value.has_value();
  p.default_number = default_value;
  p.description = std::move(description);
  return p;
}

PrimitiveParam of_kind(std::string name, ParamKind kind, std::string description, std::size_t min_items = 0) {
  PrimitiveParam p;
  p.name = std::move(name);
  p.kind = kind;
  p.min_items = min_items;
  p.description = std::move(description);
  return p;
}

constexpr double kShipProcessIntensity = 0.05;
/// Dock's tracker: a mothership holding course and speed for the vehicle to come alongside
/// (white-noise acceleration √q ≈ 0.03 m/s² per √s): the velocity estimate the constant-
/// bearing law matches must be steady. Measured over the 100-encounter envelope
/// (docs/validation.md): q 0.001 docks the most on both vehicles; 0.01 loses DELFIM.
constexpr double kMothershipProcessIntensity = 0.001;
/// ... and tracked on a steady turn (track.target turn_rate_time_s): at that q a
/// constant-velocity filter lags a mothership turning 1.5°/s at 1 m/s by ~4 m, so the vehicle
/// held the estimated goal 1–2 m from her instead of 5 m off (docs/validation.md).
constexpr double kMothershipTurnRateTime_s = 60.0;
/// Dock declares contact once inside 0.2 m and 0.2 m/s for this long: on the first sample
/// inside, the vehicle was as often swinging through the point (true contact speeds
/// 0.20–0.28 m/s, docs/validation.md).
constexpr double kDockDwell_s = 3.0;
/// ... and goes back to the alongside stage when set more than this off the docking point
/// (twice the 5 m the goal moves at the alongside → final switch, so the switch itself never
/// undoes it): the final stage's 0.1 m/s margin cannot bring back a vehicle that a current
/// estimate's error carried away (DELFIM with its complementary filter, docs/validation.md).
constexpr double kDockFallback_m = 10.0;
/// ... and turns the goals' frame with a mothership's course down to 0.15 m/s (the task's
/// default holds it below 0.3 m/s): with the tracker's steady velocity estimate, a 0.2 m/s
/// mothership on an 8 m circle was otherwise followed with a frozen frame, 0.3–0.9 m off.
constexpr double kDockCourseMinSpeed_mps = 0.15;
/// ... and, like an intercept, asks for no more speed than the hull can turn at, at this gain on
/// the heading error: the heading loop's reference bandwidth (control.heading's
/// `reference_bandwidth_rps`, as the runtime configures it: its default), the turn it will ask
/// of the hull (Morvarid, unstable at speed, asked for 2.9–3.4 m/s while turning, lost the
/// heading into a ±70° limit cycle for the rest of the step; intercepting at its default
/// 3.0 m/s with pursuit or LQR the same, ±100° at full moment until the timeout,
/// docs/validation.md).
double heading_bandwidth_rps() {
  static const double w = tasks::param_real(tasks::HeadingController::static_schema().with_defaults({}),
                                            "reference_bandwidth_rps", 0.25);
  return w;
}
/// The intercept's LQR (REFERENCE.md §3) is designed on the relative double integrator with R = 1;
/// the thesis's Q = 500 (for a 20 m/s torpedo) gives a position gain of about √500 = 22 /s²,
/// so hundreds of metres out its turn demand is saturated: bang-bang on the filtered bearing's
/// noise, it walked the reference course to its 0.8 rad limit and back, and the turn limit held
/// DELFIM to 0.95 m/s over the ground behind a 1.5 m/s vessel (lost on Morvarid and DELFIM,
/// docs/validation.md). Here the loop's natural frequency q^¼ is the heading loop's reference
/// bandwidth: q = ω⁴, the turn the hull will make.
double lqr_position_weight() { return std::pow(heading_bandwidth_rps(), 4); }
/// ... and places the approach goal round a turning mothership where the hull can follow it
/// (approach_turn_limit: DELFIM, sustaining 0.033 rad/s at 1.64 m/s, never caught a goal 20 m
/// outside a 2 °/s turn that circles at about 1.9 m/s, docs/validation.md).
constexpr bool kDockApproachTurnLimit = true;

PrimitiveParam speed() {
  return number("speed_mps", "m/s", 0.0, 20.0, "Speed through the water", std::nullopt, true);
}

PrimitiveParam choice(std::string name, std::vector<std::string> choices, std::string fallback, std::string description) {
  PrimitiveParam p = of_kind(std::move(name), ParamKind::Choice, std::move(description));
  p.choices = std::move(choices);
  p.required = fallback.empty();
  if (!fallback.empty()) p.default_text = std::move(fallback);
  return p;
}

PrimitiveParam path_law() {
  return choice("guidance", {"ilos", "search_ball", "serret_frenet"}, "ilos",
                "Path-following law (REFERENCE.md §2.3): integral LOS, the Morvarid search ball, or Serret-Frenet");
}

/// The three path laws, each started when the step's `guidance` selects it.
std::vector<TaskUse> path_tasks(const std::vector<ParamBinding>& bindings) {
  auto law = [&](const char* task, const tasks::ParamSchema& schema, const char* choice) {
    TaskUse t{task, &schema, bindings};
    t.when_param = "guidance";
    t.when_value = choice;
    return t;
  };
  return {law("guidance.ilos", tasks::LosGuidance::static_schema(), "ilos"),
          law("guidance.search_ball", tasks::SearchBallGuidance::static_schema(), "search_ball"),
          law("guidance.serret_frenet", tasks::SerretFrenetGuidance::static_schema(), "serret_frenet")};
}

/// The target tracker of intercept, its process noise set for vessels (a ship turning at 2°/s
/// at 1.5 m/s accelerates at 0.05 m/s²; the thesis's q = 1 is for a 20 m/s torpedo and lets
/// the velocity estimate wander by ~1 m/s at these speeds). Dock's is steadier still
/// (kMothershipProcessIntensity).
TaskUse ship_tracker() {
  TaskUse t{"track.target", &tasks::TargetTracker::static_schema()};
  t.defaults = {{"process_intensity", kShipProcessIntensity}};
  return t;
}

PrimitiveParam target_timeout() {
  return number("target_timeout_s", "s", 1.0, 3600.0, "Fail with target.lost after this long without a report of the target",
                30.0);
}

PrimitiveKind kind(std::string name, std::string description, std::vector<PrimitiveParam> params, Lifecycle lifecycle,
                   bool motion, std::vector<TaskUse> uses = {}, BehaviourFactory factory = nullptr) {
  PrimitiveKind k;
  k.name = std::move(name);
  k.description = std::move(description);
  k.params = std::move(params);
  k.lifecycle = lifecycle;
  k.motion = motion;
  k.tasks = std::move(uses);
  k.make_behaviour = factory;
  return k;
}

PrimitiveRegistry make_builtin() {
  using detail::make_dock;
  PrimitiveRegistry r;
  r.add(kind("goto", "Go to a point and finish within radius_m of it",
             {of_kind("to", ParamKind::Point, "Destination"), speed(),
              number("radius_m", "m", 0.5, 1000.0, "Arrival radius", 5.0), path_law()},
             Lifecycle::Tasks, true,
             path_tasks({{"speed_mps", "speed_mps"}, {"radius_m", "arrival_radius_m"}}), detail::make_goto));
  r.add(kind("hold_heading", "Hold a heading at a speed for a duration (the loop's heading and speed controllers)",
             {number("heading_deg", "deg", 0.0, 360.0, "Heading, from north, clockwise"), speed(),
              number("duration_s", "s", 0.0, 86400.0, "How long", std::nullopt, true)},
             Lifecycle::Tasks, true, {}, detail::make_hold_heading));
  r.add(kind("follow_path", "Follow a path of waypoints at a speed",
             {of_kind("path", ParamKind::PointList, "Waypoints, in order", 2), speed(), path_law()}, Lifecycle::Tasks,
             true, path_tasks({{"speed_mps", "speed_mps"}}), detail::make_follow_path));
  {
    PrimitiveKind k = kind("survey_grid", "Lawn-mower survey covering a polygon",
                           {of_kind("area", ParamKind::PointList, "Polygon to cover", 3),
                            number("spacing_m", "m", 0.0, 10000.0, "Distance between transects", std::nullopt, true),
                            speed(),
                            number("heading_deg", "deg", 0.0, 360.0, "Transect direction (default: the longest edge)"),
                            path_law()},
                           Lifecycle::Tasks, true, path_tasks({{"speed_mps", "speed_mps"}}), detail::make_survey_grid);
    k.params[3].required = false;
    r.add(std::move(k));
  }
  r.add(kind("station_keep", "Hold a point within a radius for a duration, drifting with minimal thrust inside it",
             {of_kind("at", ParamKind::Point, "Station"), number("radius_m", "m", 0.5, 1000.0, "Watch circle radius", 5.0),
              number("duration_s", "s", 0.0, 86400.0, "How long", std::nullopt, true)},
             Lifecycle::Tasks, true,
             {{"guidance.station_keep",
               &tasks::StationKeeping::static_schema(),
               {{"at.n", "north_m"}, {"at.e", "east_m"}, {"radius_m", "radius_m"}}}},
             detail::make_station_keep));
  r.add(kind("dock", "Dock alongside a moving target (the three stages of REFERENCE.md §3, flown with a constant-bearing velocity law)",
             {of_kind("target", ParamKind::TargetRef, "Target to dock with"),
              choice("side", {"port", "starboard"}, "", "Which side of the target to dock on"), target_timeout()},
             Lifecycle::Tasks, true,
             {{"track.target", &tasks::TargetTracker::static_schema(), {}, {{"process_intensity", kMothershipProcessIntensity}, {"turn_rate_time_s", kMothershipTurnRateTime_s}}},
              // The same stages as the thesis, with the constant-bearing velocity law: the
              // LQR's turn-rate demands drive a surface vehicle's heading loop into a limit
              // cycle (docs/validation.md, docking envelope).
              {"guidance.dock", &tasks::DockingGuidance::static_schema(), {{"side", "side"}}, {{"law", std::string("constant_bearing")}, {"dock_dwell_s", kDockDwell_s}, {"final_fallback_m", kDockFallback_m},
                {"course_min_speed_mps", kDockCourseMinSpeed_mps}, {"turn_gain_per_s", heading_bandwidth_rps()},
                {"approach_turn_limit", kDockApproachTurnLimit}}}},
             make_dock));
  PrimitiveKind intercept = kind("intercept", "Intercept a moving target",
             {of_kind("target", ParamKind::TargetRef, "Target to intercept"),
              choice("guidance", {"pn", "pursuit", "lqr"}, "pn",
                     "Guidance law (REFERENCE.md §3): proportional navigation, pursuit or LQR"),
              number("speed_mps", "m/s", 0.0, 20.0, "Speed through the water (default: 80 % of the vehicle's top speed)",
                     std::nullopt, true),
              target_timeout(),
              number("capture_radius_m", "m", 0.5, 1000.0, "The step is done when the target has been passed within this", 5.0)},
             Lifecycle::Tasks, true,
             {ship_tracker(),
              {"guidance.intercept",
               &tasks::InterceptGuidance::static_schema(),
               {{"guidance", "law"}, {"capture_radius_m", "capture_radius_m"}},
               {{"turn_gain_per_s", heading_bandwidth_rps()}, {"lqr_position_weight", lqr_position_weight()}}}},
             detail::make_intercept);
  intercept.params[2].required = false;
  r.add(std::move(intercept));
  {
    PrimitiveKind k = kind("wait", "Wait for a duration, keeping station where the wait began (or drifting)",
                           {number("duration_s", "s", 0.0, 86400.0, "How long"),
                            number("radius_m", "m", 0.5, 1000.0, "Watch circle radius", 5.0),
                            of_kind("drift", ParamKind::Boolean, "Drift with the thrusters off instead of keeping station")},
                           Lifecycle::Tasks, false,
                           {{"guidance.station_keep", &tasks::StationKeeping::static_schema(), {{"radius_m", "radius_m"}}}},
                           detail::make_wait);
    k.params[1].required = false;
    k.params[2].required = false;
    k.params[2].default_number = 0.0;
    r.add(std::move(k));
  }
  r.add(kind("signal", "Raise a named signal (steps in other branches may wait for it)",
             {of_kind("name", ParamKind::SignalName, "Signal name")}, Lifecycle::RaiseSignal, false));
  r.add(kind("wait_signal", "Block until a named signal has been raised",
             {of_kind("name", ParamKind::SignalName, "Signal name")}, Lifecycle::WaitSignal, false));
  return r;
}

}  // namespace

const PrimitiveRegistry& PrimitiveRegistry::builtin() {
  static const PrimitiveRegistry registry = make_builtin();
  return registry;
}

}  // namespace gannet::primitives
