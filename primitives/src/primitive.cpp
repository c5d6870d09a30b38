#include "gannet/primitives/primitive.hpp"

#include <stdexcept>

namespace gannet::primitives {

const PrimitiveParam* PrimitiveKind::find_param(std::string_view n) const noexcept {
  for (const PrimitiveParam& p : params)
    if (p.name == n) return &p;
  return nullptr;
}

engine::Net PrimitiveKind::make_template() const {
  using engine::PlaceId;
  using engine::TransitionId;
  engine::NetBuilder b(name);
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
      auto finish = [&](const char* id, std::string_view event, PlaceId to) {
        const TransitionId t = b.add_transition(id);
        b.add_input(t, running);
        b.add_output(t, to);
        if (actuators) b.add_output(t, *actuators);
        b.set_event(t, event);
        b.add_action(t, kActionStop);
      };
      finish("finish", kEventDone, done);
      finish("fail", kEventFailed, failed);
      finish("time_out", kEventTimeout, failed);
      // Abort preempts the running step: stop its tasks, give the actuators back.
      const TransitionId preempt = b.add_transition("preempt", kAbortPriority);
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
      b.add_input(raise, ready);
      b.add_output(raise, done);
      b.add_inhibitor(raise, signal);
      b.add_output(raise, signal);
      b.add_inhibitor(raise, paused);
      const TransitionId again = b.add_transition("raise_again");
      b.add_input(again, ready);
      b.add_output(again, done);
      b.add_read(again, signal);
      b.add_inhibitor(again, paused);
      break;
    }
    case Lifecycle::WaitSignal: {
      const PlaceId signal = b.add_place("signal");
      const TransitionId pass = b.add_transition("pass");
      b.add_input(pass, ready);
      b.add_output(pass, done);
      b.add_read(pass, signal);
      b.add_inhibitor(pass, paused);
      break;
    }
  }
  (void)failed;
  return b.build();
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

PrimitiveParam speed() {
  return number("speed_mps", "m/s", 0.0, 20.0, "Speed through the water", std::nullopt, true);
}

PrimitiveRegistry make_builtin() {
  PrimitiveRegistry r;
  r.add({"goto",
         "Go to a point and finish within radius_m of it",
         {of_kind("to", ParamKind::Point, "Destination"), speed(),
          number("radius_m", "m", 0.5, 1000.0, "Arrival radius", 5.0)},
         Lifecycle::Tasks,
         true});
  r.add({"hold_heading",
         "Hold a heading at a speed for a duration",
         {number("heading_deg", "deg", 0.0, 360.0, "Heading, from north, clockwise"), speed(),
          number("duration_s", "s", 0.0, 86400.0, "How long", std::nullopt, true)},
         Lifecycle::Tasks,
         true});
  r.add({"follow_path",
         "Follow a path of waypoints at a speed",
         {of_kind("path", ParamKind::PointList, "Waypoints, in order", 2), speed()},
         Lifecycle::Tasks,
         true});
  {
    PrimitiveKind k{"survey_grid",
                    "Lawn-mower survey covering a polygon",
                    {of_kind("area", ParamKind::PointList, "Polygon to cover", 3),
                     number("spacing_m", "m", 0.0, 10000.0, "Distance between transects", std::nullopt, true), speed(),
                     number("heading_deg", "deg", 0.0, 360.0, "Transect direction (default: the longest edge)")},
                    Lifecycle::Tasks,
                    true};
    k.params.back().required = false;
    r.add(std::move(k));
  }
  r.add({"station_keep",
         "Hold a point within a radius for a duration, drifting with minimal thrust inside it",
         {of_kind("at", ParamKind::Point, "Station"), number("radius_m", "m", 0.5, 1000.0, "Watch circle radius", 5.0),
          number("duration_s", "s", 0.0, 86400.0, "How long", std::nullopt, true)},
         Lifecycle::Tasks,
         true});
  {
    PrimitiveParam side = of_kind("side", ParamKind::Choice, "Which side of the target to dock on");
    side.choices = {"port", "starboard"};
    r.add({"dock",
           "Dock alongside a moving target (three-stage LQR approach)",
           {of_kind("target", ParamKind::TargetRef, "Target to dock with"), side},
           Lifecycle::Tasks,
           true});
  }
  {
    PrimitiveParam guidance = of_kind("guidance", ParamKind::Choice, "Guidance law");
    guidance.choices = {"pn", "pursuit", "lqr"};
    guidance.required = false;
    guidance.default_text = "pn";
    r.add({"intercept",
           "Intercept a moving target",
           {of_kind("target", ParamKind::TargetRef, "Target to intercept"), guidance},
           Lifecycle::Tasks,
           true});
  }
  r.add({"wait",
         "Wait for a duration (the vehicle holds its position)",
         {number("duration_s", "s", 0.0, 86400.0, "How long")},
         Lifecycle::Tasks,
         false});
  r.add({"signal",
         "Raise a named signal (steps in other branches may wait for it)",
         {of_kind("name", ParamKind::SignalName, "Signal name")},
         Lifecycle::RaiseSignal,
         false});
  r.add({"wait_signal",
         "Block until a named signal has been raised",
         {of_kind("name", ParamKind::SignalName, "Signal name")},
         Lifecycle::WaitSignal,
         false});
  return r;
}

}  // namespace

const PrimitiveRegistry& PrimitiveRegistry::builtin() {
  static const PrimitiveRegistry registry = make_builtin();
  return registry;
}

}  // namespace gannet::primitives
