#include "gannet/missions/compiler.hpp"

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <unordered_map>

namespace gannet::missions {

using engine::NetBuilder;
using engine::PlaceId;
using engine::TransitionId;
using primitives::kAbortPriority;

const CompiledStep* CompiledMission::step_by_id(const std::string& id) const {
  for (const CompiledStep& s : steps)
    if (s.id == id) return &s;
  return nullptr;
}

namespace {

/// Builds the mission net. Composition rule: every construct is compiled from an entry place
/// (a token there means "start me") and returns its exit place (a token there means "done").
class Compiler {
 public:
  explicit Compiler(const Plan& plan) : plan_(plan), b_(plan.name.empty() ? "mission" : plan.name) {}

  CompiledMission run() {
    auto& g = out_.places;
    g.idle = global_place("mission.idle", 1);
    g.active = global_place("mission.active");
    g.paused = global_place("mission.paused");
    g.abort_requested = global_place("mission.abort_requested");
    g.completed = global_place("mission.completed");
    g.aborted = global_place("mission.aborted");
    g.actuators = global_place("vehicle.actuators", 1);

    // idle -[start]-> active + main entry
    const PlaceId entry = mission_place("main.entry");
    const TransitionId start = mission_transition("mission.start");
    b_.add_input(start, g.idle);
    b_.add_output(start, g.active);
    b_.add_output(start, entry);
    b_.set_event(start, kEventStart);

    const PlaceId exit = sequence(plan_.steps, entry, false);
    const TransitionId complete = mission_transition("mission.complete");
    b_.add_input(complete, exit);
    b_.add_input(complete, g.active);
    b_.add_output(complete, g.completed);

    // Operator and supervisors: take `active` and request the abort.
    auto preemptor = [&](const std::string& id, const char* event) {
      const TransitionId t = mission_transition(id, kAbortPriority);
      b_.add_input(t, g.active);
      b_.add_output(t, g.abort_requested);
      b_.set_event(t, event);
      control(t, event);
    };
    preemptor("mission.abort", kEventAbort);
    for (const char* ev : kSupervisorEvents) preemptor(std::string("supervisor.") + ev, ev);

    // Pause and resume: a flag that inhibits every start (templates read `paused`).
    const TransitionId pause = mission_transition("mission.pause");
    b_.add_read(pause, g.active);
    b_.add_inhibitor(pause, g.paused);
    b_.add_output(pause, g.paused);
    b_.set_event(pause, kEventPause);
    control(pause, kEventPause);
    const TransitionId resume = mission_transition("mission.resume");
    b_.add_input(resume, g.paused);
    b_.set_event(resume, kEventResume);
    control(resume, kEventResume);

    // Abort: every token left in the main mission is drained (running steps preempt
    // themselves, stopping their tasks), at a priority above everything else; only then does
    // on_abort begin.
    main_places_.push_back(g.paused);
    for (const auto& [name, p] : signal_places_) main_places_.push_back(p);
    for (PlaceId p : main_places_) {
      const TransitionId d = mission_transition("drain." + b_place_id(p), kAbortPriority);
      b_.add_input(d, p);
      b_.add_read(d, g.abort_requested);
      source_[d] = place_src_[p];
    }
    const PlaceId abort_entry = abort_place("abort.entry");
    const TransitionId begin = mission_transition("mission.abort_begin");
    b_.add_input(begin, g.abort_requested);
    b_.add_output(begin, abort_entry);
    const PlaceId abort_exit = sequence(plan_.on_abort, abort_entry, true);
    const TransitionId aborted = mission_transition("mission.abort_end");
    b_.add_input(aborted, abort_exit);
    b_.add_output(aborted, g.aborted);

    out_.net = b_.build();
    out_.place_source.resize(out_.net.place_count());
    for (auto& [p, src] : place_src_) out_.place_source[p] = src;
    out_.transition_source.resize(out_.net.transition_count());
    for (auto& [t, src] : source_) out_.transition_source[t] = src;
    out_.signals.assign(signal_places_.begin(), signal_places_.end());
    for (const char* ev : {kEventAbort, kEventPause, kEventResume}) out_.control_events.emplace_back(ev);
    for (const char* ev : kSupervisorEvents) out_.control_events.emplace_back(ev);
    return std::move(out_);
  }

 private:
  PlaceId global_place(const std::string& id, engine::Tokens initial = 0) {
    const PlaceId p = b_.add_place(id, initial);
    place_src_[p] = {};
    ids_[p] = id;
    return p;
  }
  // A place of the main mission (drained on abort) or of on_abort.
  PlaceId mission_place(const std::string& id) {
    const PlaceId p = b_.add_place(id);
    place_src_[p] = {current_step_, current_pointer_};
    ids_[p] = id;
    main_places_.push_back(p);
    return p;
  }
  PlaceId abort_place(const std::string& id) {
    const PlaceId p = b_.add_place(id);
    place_src_[p] = {current_step_, current_pointer_};
    ids_[p] = id;
    return p;
  }
  PlaceId place(const std::string& id, bool in_abort) { return in_abort ? abort_place(id) : mission_place(id); }
  TransitionId mission_transition(const std::string& id, std::int32_t priority = 0) {
    const TransitionId t = b_.add_transition(id, priority);
    source_[t] = {current_step_, current_pointer_};
    return t;
  }
  void control(TransitionId t, const char* event) {
    (void)event;
    out_.control_transitions.push_back(t);
  }
  std::string b_place_id(PlaceId p) { return ids_.at(p); }

  PlaceId sequence(const std::vector<PlanStep>& steps, PlaceId entry, bool in_abort) {
    for (const PlanStep& s : steps) entry = step(s, entry, in_abort);
    return entry;
  }

  PlaceId step(const PlanStep& s, PlaceId entry, bool in_abort) {
    const int index = static_cast<int>(out_.steps.size());
    out_.steps.push_back({s.id, s.pointer, &s, in_abort, std::nullopt, std::nullopt, {}, {}});
    const int saved_step = current_step_;
    const std::string saved_ptr = current_pointer_;
    current_step_ = index;
    current_pointer_ = s.pointer;
    PlaceId exit = entry;
    switch (s.type) {
      case PlanStep::Type::Primitive: exit = primitive(s, index, entry, in_abort); break;
      case PlanStep::Type::Parallel: exit = parallel(s, index, entry, in_abort); break;
      case PlanStep::Type::Repeat: exit = repeat(s, index, entry, in_abort); break;
    }
    current_step_ = saved_step;
    current_pointer_ = saved_ptr;
    return exit;
  }

  PlaceId primitive(const PlanStep& s, int index, PlaceId entry, bool in_abort) {
    const engine::Net tpl = s.kind->make_template();
    PlaceId ready = entry;
    std::vector<PlaceId> counters;  // retry:N: counters[k] = "k retries left"
    if (s.on_fail == OnFail::Retry) {
      // Arm the retry counter each time the step is entered.
      ready = place(s.id + ".try", in_abort);
      for (int k = 0; k <= s.retries; ++k) counters.push_back(place(s.id + ".retries_left" + std::to_string(k), in_abort));
      const TransitionId arm = mission_transition(s.id + ".arm");
      b_.add_input(arm, entry);
      b_.add_output(arm, ready);
      b_.add_output(arm, counters.back());
    }
    std::unordered_map<std::string, PlaceId> fuse{{"ready", ready},
                                                  {"paused", out_.places.paused},
                                                  {"abort_requested", out_.places.abort_requested}};
    if (tpl.find_place("actuators")) fuse["actuators"] = out_.places.actuators;
    if (tpl.find_place("signal")) fuse["signal"] = signal_place(s.text("name"));
    const auto map = b_.add_subnet(tpl, s.id, fuse,
                                   [&](std::string_view label) -> std::string {
                                     // Task events are per step; actions stay generic (the
                                     // runtime finds the step from the transition).
                                     if (label == primitives::kEventDone || label == primitives::kEventFailed ||
                                         label == primitives::kEventTimeout)
                                       return s.id + "." + std::string(label);
                                     return std::string(label);
                                   });
    CompiledStep& cs = out_.steps[static_cast<std::size_t>(index)];
    cs.ready = ready;
    for (PlaceId i = 0; i < tpl.place_count(); ++i) {
      const PlaceId p = map.places[i];
      const std::string& local = tpl.place(i).id;
      if (fuse.count(local) != 0 && local != "ready") continue;
      if (local != "ready") {
        ids_[p] = s.id + "." + local;
        place_src_[p] = {index, s.pointer};
        // Running places preempt themselves (stopping their tasks); others are drained.
        if (local == "running") cs.running = p;
        else if (!in_abort) main_places_.push_back(p);
      }
      cs.places.push_back(p);
    }
    const std::vector<primitives::TransitionRole> roles = s.kind->transition_roles();
    for (engine::TransitionId i = 0; i < tpl.transition_count(); ++i) {
      source_[map.transitions[i]] = {index, s.pointer, roles[i]};
      if (primitives::starts_step(roles[i])) cs.starts.push_back(map.transitions[i]);
    }
    for (PlaceId c : counters) cs.places.push_back(c);
    const PlaceId done = map.places[*tpl.find_place("done")];
    const PlaceId failed = map.places[*tpl.find_place("failed")];

    PlaceId exit = done;
    PlaceId give_up = failed;
    if (s.on_fail == OnFail::Retry) {
      exit = place(s.id + ".exit", in_abort);
      give_up = place(s.id + ".gave_up", in_abort);
      for (int k = 0; k <= s.retries; ++k) {
        const TransitionId clear = mission_transition(s.id + ".succeeded" + std::to_string(k));
        b_.add_input(clear, done);
        b_.add_input(clear, counters[static_cast<std::size_t>(k)]);
        b_.add_output(clear, exit);
        if (k == 0) {
          const TransitionId stop = mission_transition(s.id + ".give_up");
          b_.add_input(stop, failed);
          b_.add_input(stop, counters[0]);
          b_.add_output(stop, give_up);
        } else {
          const TransitionId retry = mission_transition(s.id + ".retry" + std::to_string(k));
          b_.add_input(retry, failed);
          b_.add_input(retry, counters[static_cast<std::size_t>(k)]);
          b_.add_output(retry, ready);
          b_.add_output(retry, counters[static_cast<std::size_t>(k - 1)]);
        }
      }
    }
    // Failure routing.
    if (s.on_fail == OnFail::Continue) {
      const TransitionId t = mission_transition(s.id + ".fail_continue");
      b_.add_input(t, give_up);
      b_.add_output(t, exit);
    } else if (in_abort) {
      // A failing on_abort step ends the abort sequence: the mission is aborted.
      const TransitionId t = mission_transition(s.id + ".fail_end");
      b_.add_input(t, give_up);
      b_.add_output(t, out_.places.aborted);
    } else {
      const TransitionId t = mission_transition(s.id + ".fail_abort");
      b_.add_input(t, give_up);
      b_.add_input(t, out_.places.active);
      b_.add_output(t, out_.places.abort_requested);
    }
    return exit;
  }

  PlaceId parallel(const PlanStep& s, int index, PlaceId entry, bool in_abort) {
    const TransitionId fork = mission_transition(s.id + ".fork");
    const TransitionId join = mission_transition(s.id + ".join");
    b_.add_input(fork, entry);
    source_[fork].role = primitives::TransitionRole::Begin;
    source_[join].role = primitives::TransitionRole::End;
    CompiledStep& cs = out_.steps[static_cast<std::size_t>(index)];
    cs.ready = entry;
    cs.starts.push_back(fork);
    for (std::size_t k = 0; k < s.branches.size(); ++k) {
      const PlaceId branch_entry = place(s.id + ".branch" + std::to_string(k), in_abort);
      b_.add_output(fork, branch_entry);
      const PlaceId branch_exit = sequence(s.branches[k], branch_entry, in_abort);
      b_.add_input(join, branch_exit);
    }
    const PlaceId done = place(s.id + ".done", in_abort);
    b_.add_output(join, done);
    return done;
  }

  PlaceId repeat(const PlanStep& s, int index, PlaceId entry, bool in_abort) {
    // One copy of the body and a one-safe counter: exactly one of count0..countN is marked.
    const PlaceId loop = place(s.id + ".loop", in_abort);
    std::vector<PlaceId> count;
    for (int k = 0; k <= s.repeat; ++k) count.push_back(place(s.id + ".left" + std::to_string(k), in_abort));
    const TransitionId begin = mission_transition(s.id + ".begin");
    b_.add_input(begin, entry);
    b_.add_output(begin, loop);
    b_.add_output(begin, count.back());
    source_[begin].role = primitives::TransitionRole::Begin;
    CompiledStep& cs = out_.steps[static_cast<std::size_t>(index)];
    cs.ready = entry;
    cs.starts.push_back(begin);
    const PlaceId body_entry = place(s.id + ".body", in_abort);
    for (int k = 1; k <= s.repeat; ++k) {
      const TransitionId iter = mission_transition(s.id + ".iteration" + std::to_string(s.repeat - k + 1));
      b_.add_input(iter, loop);
      b_.add_input(iter, count[static_cast<std::size_t>(k)]);
      b_.add_output(iter, count[static_cast<std::size_t>(k - 1)]);
      b_.add_output(iter, body_entry);
    }
    const PlaceId body_exit = sequence(s.body, body_entry, in_abort);
    const TransitionId next = mission_transition(s.id + ".next");
    b_.add_input(next, body_exit);
    b_.add_output(next, loop);
    const PlaceId done = place(s.id + ".done", in_abort);
    const TransitionId end = mission_transition(s.id + ".end");
    b_.add_input(end, loop);
    b_.add_input(end, count[0]);
    b_.add_output(end, done);
    source_[end].role = primitives::TransitionRole::End;
    return done;
  }

  PlaceId signal_place(const std::string& name) {
    for (const auto& [n, p] : signal_places_)
      if (n == name) return p;
    const PlaceId p = b_.add_place("signal." + name);
    place_src_[p] = {};
    ids_[p] = "signal." + name;
    signal_places_.emplace_back(name, p);
    return p;
  }

  const Plan& plan_;
  NetBuilder b_;
  CompiledMission out_;
  int current_step_ = -1;
  std::string current_pointer_;
  std::unordered_map<PlaceId, SourceRef> place_src_;
  std::unordered_map<TransitionId, SourceRef> source_;
  std::unordered_map<PlaceId, std::string> ids_;
  std::vector<PlaceId> main_places_;
  std::vector<std::pair<std::string, PlaceId>> signal_places_;
};

}  // namespace

bool step_ends_mission(const CompiledMission& mission, std::size_t step) {
  const engine::Net& net = mission.net;
  if (step >= mission.steps.size() || mission.steps[step].plan == nullptr || mission.steps[step].plan->kind == nullptr)
    return false;
  auto moves = [&](TransitionId t) {
    const SourceRef& src = mission.transition_source[t];
    if (src.role != primitives::TransitionRole::Start || src.step < 0) return false;
    const PlanStep* s = mission.steps[static_cast<std::size_t>(src.step)].plan;
    return s != nullptr && s->kind != nullptr && s->kind->motion;
  };
  std::vector<bool> seen(net.place_count(), false);
  std::vector<PlaceId> frontier;
  for (TransitionId t = 0; t < net.transition_count(); ++t) {
    const SourceRef& src = mission.transition_source[t];
    if (src.step == static_cast<int>(step) && src.role == primitives::TransitionRole::Finish)
      for (const engine::Arc& a : net.transition(t).outputs)
        if (a.place != mission.places.actuators) frontier.push_back(a.place);  // handed back, not a way on
  }
  if (frontier.empty()) return false;
  for (PlaceId p : frontier) seen[p] = true;
  while (!frontier.empty()) {
    const PlaceId p = frontier.back();
    frontier.pop_back();
    for (TransitionId t = 0; t < net.transition_count(); ++t) {
      const engine::Transition& tr = net.transition(t);
      if (std::none_of(tr.inputs.begin(), tr.inputs.end(), [&](const engine::Arc& a) { return a.place == p; })) continue;
      if (moves(t)) return false;
      for (const engine::Arc& a : tr.outputs)
        if (!seen[a.place]) seen[a.place] = true, frontier.push_back(a.place);
    }
  }
  return true;
}

CompiledMission compile_plan(std::shared_ptr<const Plan> plan) {
  if (!plan || plan->steps.empty()) throw std::invalid_argument("compile_plan: the plan has no steps");
  CompiledMission m = Compiler(*plan).run();
  m.plan = std::move(plan);
  return m;
}

}  // namespace gannet::missions
