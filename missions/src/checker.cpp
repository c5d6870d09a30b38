#include "gannet/missions/checker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "gannet/engine/analyser.hpp"
#include "gannet/missions/skeleton.hpp"

namespace gannet::missions {

namespace {

using engine::PlaceId;
using engine::Tokens;
using engine::TransitionId;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double dist(Point2 a, Point2 b) { return std::hypot(a.north_m - b.north_m, a.east_m - b.east_m); }

/// Length and duration estimates, walking the plan from the start point.
struct Estimator {
  const Plan& plan;
  VehicleLimits vehicle;
  PlanStats stats;
  Point2 pos;
  Diagnostics* warnings = nullptr;
  const PlanStep* current = nullptr;
  std::set<std::pair<const PlanStep*, std::size_t>> warned;

  // A straight leg from `a` to `b` that passes through a (static) obstacle is worth a warning:
  // the vehicle's obstacle avoidance will have to detour.
  void leg(Point2 a, Point2 b) {
    if (warnings == nullptr || current == nullptr) return;
    for (std::size_t k = 0; k < plan.obstacles.size(); ++k) {
      const PlanObstacle& ob = plan.obstacles[k];
      const double dn = b.north_m - a.north_m, de = b.east_m - a.east_m, len2 = dn * dn + de * de;
      double t = len2 > 0 ? ((ob.center.ned.north_m - a.north_m) * dn + (ob.center.ned.east_m - a.east_m) * de) / len2 : 0;
      t = std::clamp(t, 0.0, 1.0);
      const double d = std::hypot(a.north_m + t * dn - ob.center.ned.north_m, a.east_m + t * de - ob.center.ned.east_m);
      if (d < ob.radius_m && warned.insert({current, k}).second)
        warnings->push_back({"step.crosses_obstacle", current->pointer,
                             "step \"" + current->id + "\" runs through obstacle " + std::to_string(k) + " (" + ob.pointer +
                                 "); the vehicle will have to detour",
                             plan.source});
    }
  }
  void move(Point2 to) {
    leg(pos, to);
    pos = to;
  }

  double transit_speed() const { return std::max(0.1, 0.8 * vehicle.max_speed_mps); }

  // Returns {length, duration} of a sequence, moving pos.
  std::pair<double, double> sequence(const std::vector<PlanStep>& steps, std::vector<std::pair<const PlanStep*, double>>* durations) {
    double len = 0, dur = 0;
    for (const PlanStep& s : steps) {
      auto [l, d] = step(s, durations);
      len += l;
      dur += d;
    }
    return {len, dur};
  }

  std::pair<double, double> step(const PlanStep& s, std::vector<std::pair<const PlanStep*, double>>* durations) {
    ++stats.steps;
    current = &s;
    double len = 0, dur = 0, motion_dur = 0;
    switch (s.type) {
      case PlanStep::Type::Parallel: {
        const Point2 from = pos;
        double longest = 0;
        for (const auto& branch : s.branches) {
          pos = from;
          auto [l, d] = sequence(branch, durations);
          len += l;
          longest = std::max(longest, d);
        }
        dur = longest;
        break;
      }
      case PlanStep::Type::Repeat:
        for (int k = 0; k < s.repeat; ++k) {
          auto [l, d] = sequence(s.body, k == 0 ? durations : nullptr);
          len += l;
          dur += d;
        }
        break;
      case PlanStep::Type::Primitive: {
        const std::string& k = s.kind->name;
        const double speed = s.number("speed_mps", transit_speed());
        auto pts = [&](const char* name) -> std::vector<Point2> {
          std::vector<Point2> out;
          if (auto it = s.points.find(name); it != s.points.end())
            for (const auto& p : it->second) out.push_back(p.ned);
          return out;
        };
        if (k == "goto") {
          const auto to = pts("to");
          if (!to.empty()) len = dist(pos, to[0]), move(to[0]);
          dur = len / speed;
        } else if (k == "follow_path" || k == "survey_grid") {
          std::vector<Point2> path = k == "follow_path" ? pts("path") : std::vector<Point2>{};
          if (k == "survey_grid" && s.survey) {
            path = s.survey->waypoints;
            stats.survey_lines += s.survey->transects.size();
          }
          for (const Point2& p : path) len += dist(pos, p), move(p);
          dur = len / speed;
        } else if (k == "hold_heading") {
          const double h = s.number("heading_deg") * kDeg;
          len = s.number("speed_mps") * s.number("duration_s");
          pos.north_m += len * std::cos(h);
          pos.east_m += len * std::sin(h);
          dur = s.number("duration_s");
        } else if (k == "station_keep") {
          const auto at = pts("at");
          if (!at.empty()) len = dist(pos, at[0]), move(at[0]);
          dur = len / transit_speed() + s.number("duration_s");
        } else if (k == "dock" || k == "intercept") {
          if (auto it = plan.targets.find(s.text("target")); it != plan.targets.end()) {
            // Closing on a target that moves at its own speed: time to close the initial gap.
            const double gap = dist(pos, it->second.start.ned);
            const double closing = std::max(0.1, transit_speed() - 0.5 * it->second.speed_mps);
            dur = gap / closing;
            len = dur * transit_speed();
            pos = it->second.start.ned;
            pos.north_m += dur * it->second.speed_mps * std::cos(it->second.heading_rad);
            pos.east_m += dur * it->second.speed_mps * std::sin(it->second.heading_rad);
          }
        } else if (k == "wait") {
          dur = s.number("duration_s");
        }
        motion_dur = s.kind->motion ? dur : 0;
        break;
      }
    }
    (void)motion_dur;
    if (durations != nullptr) durations->emplace_back(&s, dur);
    return {len, dur};
  }
};

/// The net without some transitions (same places, same ids).
engine::Net without(const engine::Net& net, const std::vector<bool>& drop) {
  engine::NetBuilder b(std::string(net.name()));
  for (const engine::Place& p : net.places()) b.add_place(p.id, p.initial, p.name);
  for (TransitionId t = 0; t < net.transition_count(); ++t) {
    if (drop[t]) continue;
    const engine::Transition& tr = net.transition(t);
    const TransitionId n = b.add_transition(tr.id, tr.priority, tr.name);
    for (const auto& a : tr.inputs) b.add_input(n, a.place, a.weight);
    for (const auto& a : tr.outputs) b.add_output(n, a.place, a.weight);
    for (const auto& a : tr.reads) b.add_read(n, a.place, a.weight);
    for (const auto& a : tr.inhibitors) b.add_inhibitor(n, a.place, a.weight);
    if (tr.event != engine::kNoLabel) b.set_event(n, net.label(tr.event));
    if (tr.guard != engine::kNoLabel) b.set_guard(n, net.label(tr.guard));
    for (auto a : tr.actions) b.add_action(n, net.label(a));
  }
  return b.build();
}

std::vector<Tokens> replay(const engine::Net& net, const std::vector<TransitionId>& trace) {
  std::vector<Tokens> m = net.initial_marking();
  for (TransitionId t : trace) {
    for (const auto& a : net.transition(t).inputs) m[a.place] -= a.weight;
    for (const auto& a : net.transition(t).outputs) m[a.place] += a.weight;
  }
  return m;
}

std::string quote(const std::string& id) { return "`" + id + "`"; }

class Verifier {
 public:
  Verifier(const CompiledMission& m, CheckReport& report, const CheckOptions& options)
      : m_(m), report_(report), options_(options) {}

  void run() {
    const auto started = std::chrono::steady_clock::now();
    Verification& v = report_.verification;
    v.ran = true;
    const auto& g = m_.places;
    const PlaceId completed = g.completed, aborted = g.aborted, active = g.active, idle = g.idle;
    auto final = [=](std::span<const Tokens> mk) { return mk[completed] > 0 || mk[aborted] > 0; };

    // 1. The net as it runs, operator and supervisors free to act at any time.
    engine::AnalysisOptions full;
    full.max_states = options_.method == CheckOptions::Method::Exhaustive ? options_.max_states
                                                                          : std::min(options_.max_states, options_.exhaustive_states);
    if (options_.method == CheckOptions::Method::Compositional) {
      compositional(started);
      return;
    }
    full.is_final = final;
    full.queries.push_back({"can_always_finish", {}, final});
    full.queries.push_back({"abort_always_reachable", [=](std::span<const Tokens> mk) { return mk[active] > 0; },
                            [=](std::span<const Tokens> mk) { return mk[aborted] > 0; }});
    const engine::AnalysisResult r = engine::analyse(m_.net, full);
    if (!r.complete && options_.method == CheckOptions::Method::Auto) {
      compositional(started);
      return;
    }
    v.method = "exhaustive";
    v.complete = r.complete;
    v.states = r.states;
    if (!r.complete) {
      error("verify.state_space_too_large", "",
            "the compiled net has more than " + std::to_string(full.max_states) +
                " reachable markings; verification is incomplete (reduce parallel branches or raise --max-states)");
      finish(started);
      return;
    }
    v.bounded = r.bounded == true;
    v.one_safe = r.one_safe;
    if (!v.one_safe) error("verify.not_one_safe", "", "a place of the compiled net can hold more than one token");
    v.can_always_finish = r.queries[0].holds == true;
    v.abort_always_reachable = r.queries[1].holds == true;
    if (!v.can_always_finish)
      error("verify.cannot_finish", pointer_of_trace(r.queries[0].trace),
            "from some reachable state the mission can neither complete nor abort: " +
                explain_marking(m_.net, replay(m_.net, r.queries[0].trace)) + trace_text(m_.net, r.queries[0].trace));
    if (!v.abort_always_reachable)
      error("verify.abort_unreachable", pointer_of_trace(r.queries[1].trace),
            "abort cannot be reached from some running state" + trace_text(m_.net, r.queries[1].trace));

    // A step is dead when it can never be reached (its entry place is never marked).
    Diagnostics dead_errors;
    for (const CompiledStep& s : m_.steps) {
      if (!s.ready || s.plan->type != PlanStep::Type::Primitive) continue;
      if (r.place_max[*s.ready] == 0) {
        v.dead_steps.push_back(s.id);
        dead_errors.push_back({"verify.dead_step", s.pointer, "step " + quote(s.id) + " can never start", report_.plan->source});
      }
    }

    // 2. The plan's own logic: without operator and supervisor events, every run must end in
    // "completed" or "aborted" (a step failure may still abort), and completing must be possible.
    std::vector<bool> drop(m_.net.transition_count(), false);
    for (TransitionId t : m_.control_transitions) drop[t] = true;
    const engine::Net progress = without(m_.net, drop);
    engine::AnalysisOptions popt;
    popt.max_states = options_.max_states;
    popt.is_final = final;
    popt.queries.push_back({"can_complete", [=](std::span<const Tokens> mk) { return mk[idle] > 0; },
                            [=](std::span<const Tokens> mk) { return mk[completed] > 0; }});
    const engine::AnalysisResult p = engine::analyse(progress, popt);
    v.deadlock_free = p.complete && p.deadlocks == p.final_deadlocks && r.deadlocks == r.final_deadlocks;
    v.can_complete = p.complete && p.queries[0].holds == true;
    if (p.complete && p.deadlocks != p.final_deadlocks) {
      for (TransitionId t : p.deadlock_trace) v.deadlock_trace.push_back(progress.transition(t).id);
      const auto mk = replay(progress, p.deadlock_trace);
      error("verify.deadlock", pointer_of_marking(mk), "deadlock: " + explain_marking(progress, mk) + trace_text(progress, p.deadlock_trace));
    } else if (!v.can_complete && p.complete) {
      error("verify.cannot_complete", "", "the mission can never complete (every run aborts)");
    }

    report_.errors.insert(report_.errors.end(), dead_errors.begin(), dead_errors.end());

    // 3. One motion primitive owns the actuators at a time: a P-invariant of the net.
    actuator_invariant();
    finish(started);
  }

 private:
  // Exhaustive exploration of the plan's synchronisation skeletons (main mission and
  // on_abort) instead of the full net; see skeleton.hpp for why the verdicts carry over.
  void compositional(std::chrono::steady_clock::time_point started) {
    Verification& v = report_.verification;
    v.method = "compositional";
    const Plan& plan = *m_.plan;
    const Skeleton main = build_skeleton(plan);
    Plan abort_plan;
    abort_plan.name = plan.name + ".on_abort";
    abort_plan.steps = plan.on_abort;  // copies: the skeleton keeps pointers into abort_plan only briefly
    const Skeleton abort = build_skeleton(abort_plan);

    auto explore = [&](const Skeleton& sk) {
      engine::AnalysisOptions o;
      o.max_states = options_.max_states;
      const PlaceId done = sk.completed;
      o.is_final = [done](std::span<const Tokens> mk) { return mk[done] > 0; };
      return engine::analyse(sk.net, o);
    };
    const engine::AnalysisResult rm = explore(main);
    const engine::AnalysisResult ra = explore(abort);
    v.complete = rm.complete && ra.complete;
    v.states = rm.states + ra.states;
    if (!v.complete) {
      error("verify.state_space_too_large", "",
            "even the plan's synchronisation skeleton has more than " + std::to_string(options_.max_states) +
                " reachable markings; verification is incomplete (reduce parallel branches or raise --max-states)");
      finish(started);
      return;
    }
    v.bounded = rm.bounded == true && ra.bounded == true;
    v.one_safe = rm.one_safe && ra.one_safe;  // templates are one-safe (verified per primitive in tests)
    const bool main_ok = rm.deadlocks == rm.final_deadlocks;
    const bool abort_ok = ra.deadlocks == ra.final_deadlocks;
    v.deadlock_free = main_ok && abort_ok;
    v.can_complete = main_ok && rm.final_deadlocks > 0;
    // While the mission runs, abort is always enabled (it needs only `active`) and drains the
    // main mission; so finishing and aborting are always possible iff on_abort always ends.
    v.abort_always_reachable = abort_ok;
    v.can_always_finish = abort_ok;
    if (!main_ok) {
      for (TransitionId t : rm.deadlock_trace) v.deadlock_trace.push_back(main.net.transition(t).id);
      error("verify.deadlock", "", "deadlock: " + explain_waits(main, replay(main.net, rm.deadlock_trace)));
    } else if (!v.can_complete) {
      error("verify.cannot_complete", "", "the mission can never complete");
    }
    if (!abort_ok)
      error("verify.cannot_finish", "", "on_abort can get stuck, so an aborted mission may never finish: " +
                                            explain_waits(abort, replay(abort.net, ra.deadlock_trace)));
    for (const auto& [step, place] : main.positions) {
      if (rm.place_max[place] == 0) {
        v.dead_steps.push_back(step->id);
        error("verify.dead_step", step->pointer, "step " + quote(step->id) + " can never start");
      }
    }
    actuator_invariant();
    finish(started);
  }

  std::string explain_waits(const Skeleton& sk, const std::vector<Tokens>& mk) const {
    std::vector<const PlanStep*> waiting;
    for (const auto& [step, place] : sk.waits)
      if (mk[place] > 0) waiting.push_back(step);
    std::vector<const CompiledStep*> compiled;
    for (const PlanStep* w : waiting)
      if (const CompiledStep* c = m_.step_by_id(w->id)) compiled.push_back(c);
    return describe_waits(compiled);
  }

  void actuator_invariant() {
    Verification& v = report_.verification;
    const auto inv = engine::compute_p_invariants(m_.net);
    std::vector<std::pair<PlaceId, std::uint64_t>> expected{{m_.places.actuators, 1}};
    for (const CompiledStep& s : m_.steps)
      if (s.running && s.plan->kind != nullptr && s.plan->kind->motion) expected.emplace_back(*s.running, 1);
    std::sort(expected.begin(), expected.end());
    v.single_actuator_owner = std::any_of(inv.invariants.begin(), inv.invariants.end(), [&](const engine::PInvariant& i) {
      return i.weights == expected && i.value == 1;
    });
    if (!v.single_actuator_owner)
      error("verify.actuator_invariant", "", "the compiled net does not keep 'one motion step owns the actuators' as a P-invariant");
  }

  void finish(std::chrono::steady_clock::time_point started) {
    report_.verification.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  }
  void error(std::string code, std::string pointer, std::string message) {
    report_.errors.push_back({std::move(code), std::move(pointer), std::move(message), report_.plan->source});
  }

  std::string trace_text(const engine::Net& net, const std::vector<TransitionId>& trace) const {
    if (trace.empty()) return "";
    std::string out = " (reached by:";
    std::size_t shown = 0;
    for (TransitionId t : trace) {
      const std::string& id = net.transition(t).id;
      if (++shown > 40) {
        out += " ...";
        break;
      }
      out += " " + id;
    }
    return out + ")";
  }

  std::string pointer_of_trace(const std::vector<TransitionId>& trace) const {
    return pointer_of_marking(replay(m_.net, trace));
  }
  std::string pointer_of_marking(const std::vector<Tokens>& mk) const {
    for (const CompiledStep& s : m_.steps)
      if (s.ready && mk[*s.ready] > 0 && s.plan->type == PlanStep::Type::Primitive) return s.pointer;
    return "";
  }

  // Which steps are stuck, in plan terms: waits for signals and who would raise them.
  std::string explain_marking(const engine::Net& net, const std::vector<Tokens>& mk) const {
    (void)net;
    std::vector<const CompiledStep*> waiting;
    for (const CompiledStep& s : m_.steps)
      if (s.ready && mk[*s.ready] > 0 && s.plan->kind != nullptr && s.plan->kind->name == "wait_signal")
        waiting.push_back(&s);
    if (waiting.empty()) {
      std::string marked;
      for (PlaceId p = 0; p < mk.size(); ++p)
        if (mk[p] > 0) marked += (marked.empty() ? "" : ", ") + m_.net.place(p).id;
      return "the net stops with tokens in " + marked;
    }
    return describe_waits(waiting);
  }

  // "step `a1` waits for signal `s1`, which only step `b2` raises, after `b1`, while ..."
  std::string describe_waits(const std::vector<const CompiledStep*>& waiting) const {
    std::string out;
    for (const CompiledStep* w : waiting) {
      const std::string sig = w->plan->text("name");
      std::vector<const CompiledStep*> raisers;
      for (const CompiledStep& s : m_.steps)
        if (s.plan->kind != nullptr && s.plan->kind->name == "signal" && s.plan->text("name") == sig) raisers.push_back(&s);
      if (!out.empty()) out += ", while ";
      out += "step " + quote(w->id) + " waits for signal " + quote(sig) + ", which ";
      if (raisers.empty()) {
        out += "no step raises";
        continue;
      }
      out += raisers.size() == 1 ? "only step " : "only steps ";
      for (std::size_t i = 0; i < raisers.size(); ++i) out += (i ? " and " : "") + quote(raisers[i]->id);
      out += raisers.size() == 1 ? " raises" : " raise";
      // Is a raiser stuck behind another waiting step of its own branch?
      for (const CompiledStep* r : raisers)
        for (const CompiledStep* other : waiting)
          if (other != w && precedes(other->plan, r->plan)) out += ", after " + quote(other->id);
    }
    return out;
  }

  // True if step a comes before step b in one sequence (b can only start after a is done).
  bool precedes(const PlanStep* a, const PlanStep* b) const {
    bool found = false;
    std::function<bool(const std::vector<PlanStep>&)> walk = [&](const std::vector<PlanStep>& seq) -> bool {
      // Returns true if b is in seq (or nested), setting found if a is earlier in the chain.
      bool seen_a = false;
      for (const PlanStep& s : seq) {
        if (&s == a) seen_a = true;
        if (&s == b) {
          found = found || seen_a;
          return true;
        }
        for (const auto& br : s.branches)
          if (walk(br)) {
            found = found || seen_a;
            return true;
          }
        if (walk(s.body)) {
          found = found || seen_a;
          return true;
        }
        if (contains(s, a)) seen_a = true;
      }
      return false;
    };
    walk(m_.plan->steps);
    walk(m_.plan->on_abort);
    return found;
  }
  static bool contains(const PlanStep& s, const PlanStep* x) {
    for (const auto& br : s.branches)
      for (const auto& c : br)
        if (&c == x || contains(c, x)) return true;
    for (const auto& c : s.body)
      if (&c == x || contains(c, x)) return true;
    return false;
  }

  const CompiledMission& m_;
  CheckReport& report_;
  const CheckOptions& options_;
};

}  // namespace

CheckReport check_plan(std::string_view text, std::string_view source, const VehicleLookup& vehicles,
                       const CheckOptions& options) {
  CheckReport report;
  ParseResult parsed = parse_plan(text, source, vehicles);
  report.plan = std::make_shared<Plan>(std::move(parsed.plan));
  report.errors = std::move(parsed.errors);
  report.warnings = std::move(parsed.warnings);

  // Estimates (also for invalid plans, as far as they go).
  std::optional<VehicleLimits> vehicle = vehicles ? vehicles(report.plan->vehicle) : std::nullopt;
  Estimator est{*report.plan, vehicle.value_or(VehicleLimits{1.0, 5.0}), {}, report.plan->start, &report.warnings, nullptr, {}};
  std::vector<std::pair<const PlanStep*, double>> durations;
  auto [len, dur] = est.sequence(report.plan->steps, &durations);
  report.stats = est.stats;
  report.stats.length_m = len;
  report.stats.duration_s = dur;
  if (report.plan->limits.max_duration_s && dur > *report.plan->limits.max_duration_s)
    report.errors.push_back({"plan.too_long", "/limits/max_duration_s",
                             "the plan needs about " + std::to_string(static_cast<long>(std::lround(dur))) +
                                 " s at the planned speeds, more than max_duration_s = " +
                                 std::to_string(static_cast<long>(std::lround(*report.plan->limits.max_duration_s))) + " s",
                             report.plan->source});
  for (const auto& [step, d] : durations)
    if (step->timeout_s && d > *step->timeout_s)
      report.warnings.push_back({"step.timeout_too_short", step->pointer + "/timeout_s",
                                 "step \"" + step->id + "\" needs about " + std::to_string(static_cast<long>(std::lround(d))) +
                                     " s but times out after " + std::to_string(static_cast<long>(std::lround(*step->timeout_s))) + " s",
                                 report.plan->source});

  report.invalid_ = !report.errors.empty();
  if (report.invalid_) return report;
  report.mission = compile_plan(report.plan);
  Verifier(*report.mission, report, options).run();
  return report;
}

}  // namespace gannet::missions
