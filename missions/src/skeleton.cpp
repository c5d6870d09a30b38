#include "gannet/missions/skeleton.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <optional>
#include <set>

namespace gannet::missions {

namespace {

using engine::PlaceId;
using engine::TransitionId;

class Builder {
 public:
  Builder(const Plan& plan, bool abort) : plan_(plan), abort_(abort), b_(plan.name + ".skeleton") {}

  Skeleton run() {
    const PlaceId start = b_.add_place("start", 1);
    if (abort_) out_.ended_by_failure = b_.add_place("ended_by_failure");
    const PlaceId exit = sequence(plan_.steps, start);
    out_.completed = b_.add_place("completed");
    const TransitionId done = b_.add_transition("complete");
    b_.add_input(done, exit);
    b_.add_output(done, out_.completed);
    out_.net = b_.build();
    return std::move(out_);
  }

 private:
  PlaceId fresh(const std::string& hint) { return b_.add_place(hint + "#" + std::to_string(counter_++)); }

  PlaceId signal(const std::string& name) {
    auto it = signals_.find(name);
    if (it != signals_.end()) return it->second;
    const PlaceId p = b_.add_place("signal." + name);
    signals_[name] = p;
    return p;
  }

  PlaceId sequence(const std::vector<PlanStep>& steps, PlaceId cur) {
    for (const PlanStep& s : steps) cur = step(s, cur);
    return cur;
  }

  PlaceId step(const PlanStep& s, PlaceId cur) {
    switch (s.type) {
      case PlanStep::Type::Primitive: {
        out_.positions.emplace_back(&s, cur);
        const std::string& kind = s.kind->name;
        if (kind == "signal") {
          const PlaceId sig = signal(s.text("name"));
          const PlaceId next = fresh(s.id + ".done");
          const TransitionId raise = b_.add_transition(s.id + ".raise");
          b_.add_input(raise, cur);
          b_.add_output(raise, next);
          b_.add_inhibitor(raise, sig);
          b_.add_output(raise, sig);
          const TransitionId again = b_.add_transition(s.id + ".raise_again");
          b_.add_input(again, cur);
          b_.add_output(again, next);
          b_.add_read(again, sig);
          return next;
        }
        if (kind == "wait_signal") {
          out_.waits.emplace_back(&s, cur);
          const PlaceId next = fresh(s.id + ".done");
          const TransitionId pass = b_.add_transition(s.id + ".pass");
          b_.add_input(pass, cur);
          b_.add_read(pass, signal(s.text("name")));
          b_.add_output(pass, next);
          return next;
        }
        if (abort_ && s.on_fail != OnFail::Continue) {
          // Its failure ends on_abort: it gets its own place, and two ways out.
          const PlaceId next = fresh(s.id + ".done");
          const TransitionId on = b_.add_transition(s.id + ".end");
          b_.add_input(on, cur);
          b_.add_output(on, next);
          const TransitionId fail = b_.add_transition(s.id + ".fail_end");
          b_.add_input(fail, cur);
          b_.add_output(fail, *out_.ended_by_failure);
          return next;
        }
        return cur;  // collapsed into the current run
      }
      case PlanStep::Type::Parallel: {
        const TransitionId fork = b_.add_transition(s.id + ".fork");
        const TransitionId join = b_.add_transition(s.id + ".join");
        b_.add_input(fork, cur);
        for (std::size_t k = 0; k < s.branches.size(); ++k) {
          const PlaceId entry = fresh(s.id + ".branch" + std::to_string(k));
          b_.add_output(fork, entry);
          b_.add_input(join, sequence(s.branches[k], entry));
        }
        const PlaceId next = fresh(s.id + ".done");
        b_.add_output(join, next);
        return next;
      }
      case PlanStep::Type::Repeat: {
        if (!contains_sync(s.body)) return sequence(s.body, cur);  // repeating cannot block
        const PlaceId loop = fresh(s.id + ".loop");
        std::vector<PlaceId> left;
        for (int k = 0; k <= s.repeat; ++k) left.push_back(fresh(s.id + ".left" + std::to_string(k)));
        const TransitionId begin = b_.add_transition(s.id + ".begin");
        b_.add_input(begin, cur);
        b_.add_output(begin, loop);
        b_.add_output(begin, left.back());
        const PlaceId body = fresh(s.id + ".body");
        for (int k = 1; k <= s.repeat; ++k) {
          const TransitionId it = b_.add_transition(s.id + ".iteration" + std::to_string(k));
          b_.add_input(it, loop);
          b_.add_input(it, left[static_cast<std::size_t>(k)]);
          b_.add_output(it, left[static_cast<std::size_t>(k - 1)]);
          b_.add_output(it, body);
        }
        const PlaceId body_exit = sequence(s.body, body);
        const TransitionId next_it = b_.add_transition(s.id + ".next");
        b_.add_input(next_it, body_exit);
        b_.add_output(next_it, loop);
        const PlaceId done = fresh(s.id + ".done");
        const TransitionId end = b_.add_transition(s.id + ".end");
        b_.add_input(end, loop);
        b_.add_input(end, left[0]);
        b_.add_output(end, done);
        return done;
      }
    }
    return cur;
  }

  static bool contains_sync(const std::vector<PlanStep>& steps) {
    for (const PlanStep& s : steps) {
      if (s.type == PlanStep::Type::Primitive &&
          (s.kind->name == "signal" || s.kind->name == "wait_signal"))
        return true;
      for (const auto& br : s.branches)
        if (contains_sync(br)) return true;
      if (contains_sync(s.body)) return true;
    }
    return false;
  }

  const Plan& plan_;
  bool abort_ = false;
  engine::NetBuilder b_;
  Skeleton out_;
  std::map<std::string, PlaceId> signals_;
  int counter_ = 0;
};

}  // namespace

Skeleton build_skeleton(const Plan& plan) { return Builder(plan, false).run(); }

Skeleton build_abort_skeleton(const Plan& plan) { return Builder(plan, true).run(); }

namespace {

using engine::Arc;
using engine::Net;
using engine::Transition;

bool only(const std::vector<Arc>& arcs, PlaceId p) { return arcs.size() == 1 && arcs[0].place == p && arcs[0].weight == 1; }

class ArgumentChecker {
 public:
  explicit ArgumentChecker(const CompiledMission& m) : m_(m), net_(m.net), g_(m.places) {
    const auto entry = net_.find_place("abort.entry");
    abort_entry_ = entry.value_or(engine::PlaceId(net_.place_count()));
    in_abort_.assign(net_.place_count(), false);
    for (PlaceId p = 0; p < net_.place_count(); ++p) {
      const int step = p < m.place_source.size() ? m.place_source[p].step : -1;
      in_abort_[p] = p == abort_entry_ || (step >= 0 && m.steps[static_cast<std::size_t>(step)].in_abort);
    }
    for (PlaceId p : {g_.idle, g_.active, g_.abort_requested, g_.completed, g_.aborted, g_.actuators}) global_.insert(p);
    signal_.assign(net_.place_count(), false);
    for (const auto& [name, p] : m.signals) signal_[p] = true;
    // A signal only on_abort steps raise belongs to on_abort (the compiler drains the signals
    // that exist when the main mission is compiled).
    std::vector<bool> raised_in_main(net_.place_count(), false);
    for (const Transition& tr : net_.transitions()) {
      const bool from_abort = std::any_of(tr.inputs.begin(), tr.inputs.end(), [&](const Arc& a) { return in_abort_[a.place]; });
      if (!from_abort)
        for (const Arc& a : tr.outputs) raised_in_main[a.place] = true;
    }
    for (const auto& [name, p] : m.signals)
      if (!raised_in_main[p]) in_abort_[p] = true;
    consumers_.resize(net_.place_count());
    for (TransitionId t = 0; t < net_.transition_count(); ++t)
      for (const Arc& a : net_.transition(t).inputs) consumers_[a.place].push_back(t);
  }

  std::vector<ArgumentCheck> run() const {
    return {abort_enabled_while_active(), one_phase_token(), drain_completes(), steps_as_instantiated()};
  }

 private:
  [[nodiscard]] const std::string& id(TransitionId t) const { return net_.transition(t).id; }
  [[nodiscard]] const std::string& pid(PlaceId p) const { return net_.place(p).id; }
  [[nodiscard]] bool main_place(PlaceId p) const { return global_.count(p) == 0 && !in_abort_[p]; }

  ArgumentCheck abort_enabled_while_active() const {
    ArgumentCheck c{"abort_enabled_while_active", false, ""};
    const auto abort_label = net_.find_label(kEventAbort);
    bool operator_abort = false;
    for (TransitionId t : m_.control_transitions) {
      const Transition& tr = net_.transition(t);
      const bool preempts = std::any_of(tr.outputs.begin(), tr.outputs.end(), [&](const Arc& a) { return a.place == g_.abort_requested; });
      if (!preempts) continue;  // pause and resume
      if (!only(tr.inputs, g_.active) || !tr.reads.empty() || !tr.inhibitors.empty() || !only(tr.outputs, g_.abort_requested) ||
          tr.guard != engine::kNoLabel) {
        c.detail = "transition `" + tr.id + "` needs more than `mission.active` or does more than request the abort";
        return c;
      }
      operator_abort |= abort_label && tr.event == *abort_label;
    }
    if (!operator_abort) {
      c.detail = "no transition takes `mission.active` on the operator's `abort` event";
      return c;
    }
    c.holds = true;
    return c;
  }

  ArgumentCheck one_phase_token() const {
    ArgumentCheck c{"one_phase_token", false, ""};
    auto weight = [&](PlaceId p) -> engine::Tokens { return p == g_.idle || p == g_.active || p == g_.abort_requested ? 1 : 0; };
    engine::Tokens start = 0;
    for (PlaceId p = 0; p < net_.place_count(); ++p) start += weight(p) * net_.place(p).initial;
    if (start != 1) {
      c.detail = "`mission.idle + mission.active + mission.abort_requested` starts with " + std::to_string(start) + " tokens";
      return c;
    }
    for (TransitionId t = 0; t < net_.transition_count(); ++t) {
      const Transition& tr = net_.transition(t);
      engine::Tokens in = 0, out = 0;
      for (const Arc& a : tr.inputs) in += weight(a.place) * a.weight;
      for (const Arc& a : tr.outputs) out += weight(a.place) * a.weight;
      if (out > in) {
        c.detail = "transition `" + tr.id + "` adds a token to `mission.idle + mission.active + mission.abort_requested`";
        return c;
      }
    }
    c.holds = true;
    return c;
  }

  ArgumentCheck drain_completes() const {
    ArgumentCheck c{"drain_completes", false, ""};
    auto fail = [&](std::string why) {
      c.detail = std::move(why);
      return c;
    };
    std::int32_t top = std::numeric_limits<std::int32_t>::min();
    for (const Transition& tr : net_.transitions()) top = std::max(top, tr.priority);
    std::vector<bool> drained(net_.place_count(), false);
    std::optional<TransitionId> begin;
    for (TransitionId t = 0; t < net_.transition_count(); ++t) {
      const Transition& tr = net_.transition(t);
      const bool needs_active =
          std::any_of(tr.inputs.begin(), tr.inputs.end(), [&](const Arc& a) { return a.place == g_.active; }) ||
          std::any_of(tr.reads.begin(), tr.reads.end(), [&](const Arc& a) { return a.place == g_.active; });
      if (tr.inputs.empty() && !needs_active)
        return fail("transition `" + tr.id + "` consumes nothing and does not need `mission.active`: it could fire at any time");
      const bool reads_abort = std::any_of(tr.reads.begin(), tr.reads.end(), [&](const Arc& a) { return a.place == g_.abort_requested; });
      const bool from_abort = std::any_of(tr.inputs.begin(), tr.inputs.end(), [&](const Arc& a) { return in_abort_[a.place]; });
      if (tr.priority == top && tr.unconditional() && reads_abort) {
        // A drain (or a step's preempt): one main token out, only the actuators back.
        if (tr.inputs.size() != 1 || tr.inputs[0].weight != 1 || global_.count(tr.inputs[0].place) != 0)
          return fail("drain `" + tr.id + "` does not consume exactly one token of one step or mission place");
        if (tr.reads.size() != 1 || !tr.inhibitors.empty())
          return fail("drain `" + tr.id + "` tests more than `mission.abort_requested`");
        for (const Arc& a : tr.outputs)
          if (a.place != g_.actuators) return fail("drain `" + tr.id + "` produces a token in `" + pid(a.place) + "`");
        drained[tr.inputs[0].place] = true;
        continue;
      }
      if (tr.priority >= top && !needs_active)
        return fail("transition `" + tr.id + "` has the drain's priority but does not need `mission.active`: it could fire during the drain");
      if (only(tr.inputs, g_.abort_requested)) {
        if (begin) return fail("two transitions start on_abort: `" + id(*begin) + "` and `" + tr.id + "`");
        if (!only(tr.outputs, abort_entry_) || !tr.reads.empty() || !tr.inhibitors.empty() || !tr.unconditional())
          return fail("`" + tr.id + "` does not start on_abort unconditionally");
        begin = t;
        continue;
      }
      for (const Arc& a : tr.outputs) {
        if (in_abort_[a.place] && !from_abort)
          return fail("transition `" + tr.id + "` puts a token in the on_abort place `" + pid(a.place) + "` before on_abort begins");
        if (from_abort && main_place(a.place) && !signal_[a.place])
          return fail("on_abort transition `" + tr.id + "` puts a token back into the main mission (`" + pid(a.place) + "`)");
      }
    }
    if (!begin) return fail("no transition starts on_abort from `mission.abort_requested`");
    for (PlaceId p = 0; p < net_.place_count(); ++p) {
      if (in_abort_[p] && net_.place(p).initial != 0) return fail("on_abort place `" + pid(p) + "` is marked at the start");
      if (main_place(p) && !drained[p]) return fail("main-mission place `" + pid(p) + "` is not drained on abort");
    }
    c.holds = true;
    return c;
  }

  ArgumentCheck steps_as_instantiated() const {
    ArgumentCheck c{"steps_as_instantiated", false, ""};
    const std::vector<bool>& signal = signal_;
    for (const CompiledStep& s : m_.steps) {
      if (s.plan == nullptr || s.plan->type != PlanStep::Type::Primitive || !s.ready) continue;
      const bool motion = s.plan->kind != nullptr && s.plan->kind->motion;
      auto fail = [&](const std::string& t, const std::string& why) {
        c.detail = "step `" + s.id + "`, transition `" + t + "`: " + why;
        return c;
      };
      if (s.starts.empty()) return fail("", "nothing starts it");
      std::set<PlaceId> started;  // the places the starts lead to
      for (TransitionId t : s.starts) {
        const Transition& tr = net_.transition(t);
        std::size_t control = 0, actuators = 0;
        for (const Arc& a : tr.inputs) {
          if (a.place == *s.ready && a.weight == 1) ++control;
          else if (a.place == g_.actuators && a.weight == 1) ++actuators;
          else return fail(tr.id, "also consumes `" + pid(a.place) + "` (hold-and-wait)");
        }
        if (control != 1) return fail(tr.id, "does not take the step's entry token");
        if (actuators != (s.running && motion ? 1u : 0u))
          return fail(tr.id, motion ? "does not take the actuators when it starts" : "takes the actuators but is not a motion step");
        for (const Arc& a : tr.reads)
          if (!signal[a.place]) return fail(tr.id, "waits for `" + pid(a.place) + "`");
        for (const Arc& a : tr.inhibitors)
          if (a.place != g_.paused && !signal[a.place]) return fail(tr.id, "is blocked by `" + pid(a.place) + "`");
        std::size_t out = 0;
        for (const Arc& a : tr.outputs) {
          if (signal[a.place]) continue;
          if (a.weight != 1) return fail(tr.id, "puts more than one token in `" + pid(a.place) + "`");
          ++out;
          started.insert(a.place);
        }
        if (out != 1) return fail(tr.id, "does not pass on exactly one control token");
      }
      if (!s.running) continue;
      if (started != std::set<PlaceId>{*s.running}) return fail(net_.transition(s.starts[0]).id, "does not lead to `running`");
      bool finishes = false;
      for (TransitionId t : consumers_[*s.running]) {
        const Transition& tr = net_.transition(t);
        std::size_t actuators = 0, control = 0;
        for (const Arc& a : tr.outputs) {
          if (a.place == g_.actuators) actuators += a.weight;
          else control += a.weight;
        }
        if (actuators != (motion ? 1u : 0u)) return fail(tr.id, "leaves `running` without handing the actuators back");
        if (control > 1) return fail(tr.id, "leaves `running` with more than one control token");
        // Out of `running` only by the step's own task events, needing nothing else (so
        // enabled whenever the step runs), or by the abort's preempt.
        const bool preempt = tr.unconditional() && tr.reads.size() == 1 && tr.reads[0].place == g_.abort_requested;
        if (preempt) continue;
        if (tr.event == engine::kNoLabel || net_.label(tr.event).rfind(s.id + ".", 0) != 0 ||
            tr.guard != engine::kNoLabel || !only(tr.inputs, *s.running) ||
            !tr.reads.empty() || !tr.inhibitors.empty() || control != 1)
          return fail(tr.id, "leaves `running` on more than its own task event");
        finishes = true;
      }
      if (!finishes) return fail("", "has no task event that ends it whenever it runs");
    }
    c.holds = true;
    return c;
  }

  const CompiledMission& m_;
  const Net& net_;
  const CompiledMission::Places& g_;
  PlaceId abort_entry_ = 0;
  std::vector<bool> in_abort_;
  std::vector<std::vector<TransitionId>> consumers_;  // place -> transitions with an input arc on it
  std::vector<bool> signal_;  // signal places: drained on abort, raised again by on_abort steps
  std::set<PlaceId> global_;
};

}  // namespace

std::vector<ArgumentCheck> check_skeleton_argument(const CompiledMission& mission) { return ArgumentChecker(mission).run(); }

// The failure exits of the main mission as the reduced method needs them: each takes one
// step's failure token and `mission.active`, tests nothing else and only requests the abort,
// and nothing else takes that failure token; so once a failure exit is enabled it stays so
// until it fires or the mission ends.
ArgumentCheck check_failure_exits(const CompiledMission& mission) {
  ArgumentCheck c{"failure_exits", false, ""};
  const engine::Net& net = mission.net;
  const auto& g = mission.places;
  std::vector<bool> control(net.transition_count(), false);
  for (TransitionId t : mission.control_transitions) control[t] = true;
  std::int32_t top = std::numeric_limits<std::int32_t>::min();
  for (const engine::Transition& tr : net.transitions()) top = std::max(top, tr.priority);
  // Per place: the transitions below the drain's priority that take from it or test it
  // with an inhibitor arc (the drain takes every main token, but only once abort began).
  std::vector<std::vector<TransitionId>> takers(net.place_count());
  for (TransitionId u = 0; u < net.transition_count(); ++u) {
    const engine::Transition& other = net.transition(u);
    for (const engine::Arc& a : other.inputs)
      if (other.priority < top) takers[a.place].push_back(u);
    for (const engine::Arc& a : other.inhibitors) takers[a.place].push_back(u);
  }
  for (TransitionId t = 0; t < net.transition_count(); ++t) {
    const engine::Transition& tr = net.transition(t);
    const bool requests = std::any_of(tr.outputs.begin(), tr.outputs.end(),
                                      [&](const engine::Arc& a) { return a.place == g.abort_requested; });
    if (control[t] || !requests) continue;
    const bool shape = tr.inputs.size() == 2 && tr.outputs.size() == 1 && tr.reads.empty() && tr.inhibitors.empty() &&
                       tr.unconditional() &&
                       std::count_if(tr.inputs.begin(), tr.inputs.end(), [&](const engine::Arc& a) { return a.place == g.active && a.weight == 1; }) == 1 &&
                       tr.outputs[0].weight == 1;
    if (!shape) {
      c.detail = "transition `" + tr.id + "` requests the abort but is not a failure exit (one failure token and `mission.active`)";
      return c;
    }
    const engine::Arc& token = tr.inputs[0].place == g.active ? tr.inputs[1] : tr.inputs[0];
    for (TransitionId u : takers[token.place]) {
      if (u == t) continue;
      c.detail = "`" + net.transition(u).id + "` also takes or tests `" + net.place(token.place).id +
                 "`, the failure token of `" + tr.id + "`";
      return c;
    }
  }
  c.holds = true;
  return c;
}




}  // namespace gannet::missions
