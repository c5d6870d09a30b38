#include "gannet/missions/checker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <set>

#include "gannet/engine/analyser.hpp"
#include "gannet/engine/invariants.hpp"
#include "gannet/missions/skeleton.hpp"

namespace gannet::missions {

namespace {

using engine::PlaceId;
using engine::Tokens;
using engine::TransitionId;

constexpr double kDeg = 3.14159265358979323846 / 180.0;
/// The current station keeping and waiting are costed against (REFERENCE.md's station-keeping
/// figure: 0.3 m/s).
constexpr double kHoldCurrent_mps = 0.3;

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

  // Energy (math/energy.hpp), when the vehicle has a battery: the hotel load over the elapsed
  // time plus each motion step's propulsion at its speed through the water (parallel
  // branches' propulsion summed: an upper bound). Checked at each primitive's end, as the
  // onboard supervisor checks it continuously: what has been drawn plus the cheapest way home
  // from there must leave the reserve. The first step where it does not is reported.
  double elapsed_s = 0;
  double propulsion_j = 0;
  const PlanStep* runs_out = nullptr;
  double runs_out_drawn_j = 0, runs_out_return_j = 0;
  double propulsion_w(double speed) const {
    return vehicle.battery ? math::cruise_power_w(*vehicle.battery, vehicle.hull, speed) - vehicle.battery->hotel_w : 0.0;
  }
  double used_j() const { return vehicle.battery ? vehicle.battery->hotel_w * elapsed_s + propulsion_j : 0.0; }
  void check_energy(const PlanStep& s) {
    if (!vehicle.battery || runs_out != nullptr) return;
    const double back = math::way_home(*vehicle.battery, vehicle.hull, vehicle.max_speed_mps,
                                       plan.limits.return_speed_mps.value_or(0.0), dist(pos, plan.home))
                            .energy_j;
    if (used_j() + back > vehicle.battery->capacity_j - vehicle.battery->reserve_j())
      runs_out = &s, runs_out_drawn_j = used_j(), runs_out_return_j = back;
  }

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
        const double began = elapsed_s;
        double longest = 0;
        for (const auto& branch : s.branches) {
          pos = from;
          elapsed_s = began;
          auto [l, d] = sequence(branch, durations);
          len += l;
          longest = std::max(longest, d);
        }
        dur = longest;
        elapsed_s = began + longest;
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
          // The target's motion: scripted, or that of the scripted vessel it is bound to. A
          // vessel only AIS or the API reports has no known motion before the mission: the
          // step's length and energy are not estimated (the parser warns target.not_scripted).
          const auto it = plan.targets.find(s.text("target"));
          if (const auto m = it != plan.targets.end() ? scripted_motion(plan, it->second) : std::nullopt) {
            // Closing on a target that moves at its own speed: time to close the initial gap.
            const double gap = dist(pos, m->start->ned);
            const double closing = std::max(0.1, transit_speed() - 0.5 * m->speed_mps);
            dur = gap / closing;
            len = dur * transit_speed();
            pos = m->start->ned;
            pos.north_m += dur * m->speed_mps * std::cos(m->heading_rad);
            pos.east_m += dur * m->speed_mps * std::sin(m->heading_rad);
          }
        } else if (k == "wait") {
          dur = s.number("duration_s");
        }
        motion_dur = s.kind->motion ? dur : 0;
        // Propulsion: path steps at their speed; station keeping and waiting at the power
        // that stems kHoldCurrent_mps (the current station keeping is specified for), after
        // the transit to the station; dock and intercept at the transit speed.
        if (s.kind->motion) {
          double moving_s = len > 0 ? std::min(dur, len / std::max(0.1, speed)) : 0.0;
          double moving_speed = speed;
          if (k == "station_keep" || k == "dock" || k == "intercept") moving_speed = transit_speed(), moving_s = len / transit_speed();
          propulsion_j += propulsion_w(moving_speed) * moving_s + propulsion_w(kHoldCurrent_mps) * std::max(0.0, dur - moving_s);
        } else if (k == "wait" && s.number("drift", 0.0) == 0.0) {
          propulsion_j += propulsion_w(kHoldCurrent_mps) * dur;
        }
        elapsed_s += dur;
        check_energy(s);
        break;
      }
    }
    (void)motion_dur;
    if (durations != nullptr) durations->emplace_back(&s, dur);
    return {len, dur};
  }
};

/// How copy_net() changes the net it copies.
struct NetCopy {
  std::vector<bool> drop{};                    ///< per transition: leave it out (empty: keep all)
  const std::vector<Tokens>* initial = nullptr;  ///< another initial marking
  std::optional<PlaceId> without_place{};      ///< leave out every arc on this place
  bool flat_priority = false;                  ///< every transition at priority 0
};

/// A builder holding a copy of `net` (same places in the same order, so place ids and
/// markings carry over; transitions renumbered when some are dropped), changed as `how` says;
/// the caller may add to it before building.
engine::NetBuilder copy_net(const engine::Net& net, const NetCopy& how, const std::string& suffix = "") {
  engine::NetBuilder b(std::string(net.name()) + suffix);
  for (PlaceId p = 0; p < net.place_count(); ++p)
    b.add_place(net.place(p).id, how.initial ? (*how.initial)[p] : net.place(p).initial, net.place(p).name);
  for (TransitionId t = 0; t < net.transition_count(); ++t) {
    if (!how.drop.empty() && how.drop[t]) continue;
    const engine::Transition& tr = net.transition(t);
    const TransitionId n = b.add_transition(tr.id, how.flat_priority ? 0 : tr.priority, tr.name);
    auto kept = [&](const engine::Arc& a) { return a.place != how.without_place; };
    for (const auto& a : tr.inputs)
      if (kept(a)) b.add_input(n, a.place, a.weight);
    for (const auto& a : tr.outputs)
      if (kept(a)) b.add_output(n, a.place, a.weight);
    for (const auto& a : tr.reads)
      if (kept(a)) b.add_read(n, a.place, a.weight);
    for (const auto& a : tr.inhibitors)
      if (kept(a)) b.add_inhibitor(n, a.place, a.weight);
    if (tr.event != engine::kNoLabel) b.set_event(n, net.label(tr.event));
    if (tr.guard != engine::kNoLabel) b.set_guard(n, net.label(tr.guard));
    for (auto a : tr.actions) b.add_action(n, net.label(a));
  }
  return b;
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

/// Analyser options for compiled nets and skeletons: the nets are built to be one-safe, so
/// packed fields start at one bit (and widen if a place ever holds more); the P-invariants the
/// checker needs are known vectors, checked directly, so the Farkas computation is skipped.
engine::AnalysisOptions compiled_net_options(std::uint64_t max_states) {
  engine::AnalysisOptions o;
  o.max_states = max_states;
  o.compute_invariants = false;
  o.initial_width_bits = 1;
  // Bounded by construction (each place one-safe or a counter the compiler sizes); the
  // exploration itself reports a place that grows past its field. Looking for covered
  // ancestors would cost a walk up the BFS tree per state.
  o.detect_unbounded = false;
  return o;
}

class Verifier {
 public:
  Verifier(const CompiledMission& m, CheckReport& report, const CheckOptions& options)
      : m_(m), report_(report), options_(options) {}

  void run() {
    const auto started = std::chrono::steady_clock::now();
    Verification& v = report_.verification;
    v.ran = true;
    errors_before_ = report_.errors.size();
    auto restart = [&] {
      report_.errors.resize(errors_before_);
      v = Verification{};
      v.ran = true;
    };
    switch (options_.method) {
      case CheckOptions::Method::Compositional: compositional(); break;
      case CheckOptions::Method::Reduced: reduced(options_.max_states); break;
      case CheckOptions::Method::Exhaustive: exhaustive(); break;
      case CheckOptions::Method::Auto:
        // The full net while it is small, then the full net reduced, then the skeleton.
        if (exhaustive()) break;
        restart();
        if (reduced_fits(auto_budget()) && reduced(auto_budget())) break;
        restart();
        compositional();
        break;
    }
    if (!v.complete)
      error("verify.state_space_too_large", "",
            std::string(v.method == "compositional" ? "even the plan's synchronisation skeleton"
                        : v.method == "reduced"     ? "the compiled net, even reduced,"
                                                    : "the compiled net") +
                " has more than " + std::to_string(options_.max_states) +
                " reachable markings; verification is incomplete, unknown verdicts are reported as null "
                "(reduce parallel branches or raise --max-states)");
    // One motion primitive owns the actuators at a time: a place invariant of the net.
    actuator_invariant();
    v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  }

 private:
  /// The exploration budget of the exhaustive method. Auto tries it only while it stays cheap:
  /// at most `exhaustive_states` markings and at most `exhaustive_place_states` place visits
  /// (each marking costs work proportional to the net), so a long sequential plan, whose
  /// state count grows with its length, goes to the skeleton instead of paying states x places.
  std::uint64_t exhaustive_budget() const {
    if (options_.method == CheckOptions::Method::Exhaustive) return options_.max_states;
    return std::min(options_.exhaustive_states, auto_budget());
  }
  /// The reduced running phase fires each step of the main mission at least twice on the way
  /// to its end (start, finish): a budget below that cannot be enough, so Auto does not try.
  bool reduced_fits(std::uint64_t budget) const {
    std::uint64_t steps = 0;
    for (const CompiledStep& s : m_.steps) steps += !s.in_abort && s.plan->type == PlanStep::Type::Primitive ? 1 : 0;
    return budget > 2 * steps;
  }
  /// What Auto spends on one exploration of the full net: at most `exhaustive_place_states`
  /// place visits (markings are dense, so each costs work proportional to the net).
  std::uint64_t auto_budget() const {
    const std::uint64_t places = std::max<std::uint64_t>(1, m_.net.place_count());
    return std::max<std::uint64_t>(1, std::min(options_.max_states, options_.exhaustive_place_states / places));
  }

  /// Every reachable marking of the compiled net. Returns false when the full net's
  /// exploration stopped at its budget (Auto then falls back to the skeleton).
  bool exhaustive() {
    Verification& v = report_.verification;
    const auto& g = m_.places;
    const PlaceId completed = g.completed, aborted = g.aborted, active = g.active, idle = g.idle;
    auto final = [=](std::span<const Tokens> mk) { return mk[completed] > 0 || mk[aborted] > 0; };

    // 1. The net as it runs, operator and supervisors free to act at any time.
    engine::AnalysisOptions full = compiled_net_options(exhaustive_budget());
    full.is_final = final;
    full.queries.push_back({"can_always_finish", {}, final});
    full.queries.push_back({"abort_always_reachable", [=](std::span<const Tokens> mk) { return mk[active] > 0; },
                            [=](std::span<const Tokens> mk) { return mk[aborted] > 0; }});
    const engine::AnalysisResult r = engine::analyse(m_.net, full);
    v.method = "exhaustive";
    v.states = r.states;
    if (!r.complete && options_.method == CheckOptions::Method::Auto) return false;
    v.bounded = r.bounded;
    v.one_safe = r.one_safe;
    if (v.one_safe == false) error("verify.not_one_safe", "", "a place of the compiled net can hold more than one token");
    v.can_always_finish = r.queries[0].holds;
    v.abort_always_reachable = r.queries[1].holds;
    if (v.can_always_finish == false)
      error("verify.cannot_finish", pointer_of_trace(r.queries[0].trace),
            "from some reachable state the mission can neither complete nor abort: " +
                explain_marking(m_.net, replay(m_.net, r.queries[0].trace)) + trace_text(m_.net, r.queries[0].trace));
    if (v.abort_always_reachable == false)
      error("verify.abort_unreachable", pointer_of_trace(r.queries[1].trace),
            "abort cannot be reached from some running state" + trace_text(m_.net, r.queries[1].trace));

    // A step is dead when it can never be reached (its entry place is never marked).
    Diagnostics dead_errors;
    if (r.complete) {
      v.dead_steps.emplace();
      for (const CompiledStep& s : m_.steps) {
        if (!s.ready || s.plan->type != PlanStep::Type::Primitive) continue;
        if (r.place_max[*s.ready] == 0) {
          v.dead_steps->push_back(s.id);
          dead_errors.push_back({"verify.dead_step", s.pointer, "step " + quote(s.id) + " can never start", report_.plan->source});
        }
      }
    }

    // 2. The plan's own logic: without operator and supervisor events, every run must end in
    // "completed" or "aborted" (a step failure may still abort), and completing must be possible.
    std::vector<bool> drop(m_.net.transition_count(), false);
    for (TransitionId t : m_.control_transitions) drop[t] = true;
    const engine::Net progress = copy_net(m_.net, {.drop = drop}).build();
    engine::AnalysisOptions popt = compiled_net_options(exhaustive_budget());
    popt.is_final = final;
    popt.queries.push_back({"can_complete", [=](std::span<const Tokens> mk) { return mk[idle] > 0; },
                            [=](std::span<const Tokens> mk) { return mk[completed] > 0; }});
    const engine::AnalysisResult p = engine::analyse(progress, popt);
    v.states += p.states;
    v.complete = r.complete && p.complete;
    v.deadlock_free = both(p.deadlock_free_verdict(), r.deadlock_free_verdict());
    v.can_complete = p.queries[0].holds;
    if (p.deadlock_free_verdict() == false) {
      for (TransitionId t : p.deadlock_trace) v.deadlock_trace.push_back(progress.transition(t).id);
      const auto mk = replay(progress, p.deadlock_trace);
      error("verify.deadlock", pointer_of_marking(mk), "deadlock: " + explain_marking(progress, mk) + trace_text(progress, p.deadlock_trace));
    } else if (v.can_complete == false) {
      error("verify.cannot_complete", "", "the mission can never complete (every run aborts)");
    }
    report_.errors.insert(report_.errors.end(), dead_errors.begin(), dead_errors.end());
    return true;
  }

  /// true when both are, false when either is, else unknown.
  static std::optional<bool> both(std::optional<bool> a, std::optional<bool> b) {
    if (a == false || b == false) return false;
    if (a == true && b == true) return true;
    return std::nullopt;
  }

  // Exhaustive exploration of the plan's synchronisation skeletons (main mission and
  // on_abort) instead of the full net; see skeleton.hpp for why the verdicts carry over.
  void compositional() {
    Verification& v = report_.verification;
    v.method = "compositional";
    const Plan& plan = *m_.plan;
    const Skeleton main = build_skeleton(plan);
    Plan abort_plan;
    abort_plan.name = plan.name + ".on_abort";
    abort_plan.steps = plan.on_abort;  // copies: positions point into abort_plan, mapped back by id below
    const Skeleton abort = build_abort_skeleton(abort_plan);

    auto explore = [&](const Skeleton& sk, bool always_ends) {
      engine::AnalysisOptions o = compiled_net_options(options_.max_states);
      const PlaceId done = sk.completed;
      const std::optional<PlaceId> failed = sk.ended_by_failure;
      const auto ended = [done, failed](std::span<const Tokens> mk) { return mk[done] > 0 || (failed && mk[*failed] > 0); };
      o.is_final = ended;
      if (always_ends) o.queries.push_back({"always_ends", {}, ended});
      return engine::analyse(sk.net, o);
    };
    const engine::AnalysisResult rm = explore(main, false);
    const engine::AnalysisResult ra = explore(abort, true);
    v.complete = rm.complete && ra.complete;
    v.states = rm.states + ra.states;

    // What carries the skeleton's verdicts over to the full net, checked on this plan's net.
    v.checks = check_skeleton_argument(m_);
    const std::optional<bool> abort_ends = ra.queries[0].holds;
    v.checks.push_back({"on_abort_always_ends", abort_ends == true,
                        abort_ends == std::nullopt ? "unknown: the on_abort skeleton was not explored to the end"
                        : *abort_ends             ? ""
                                                  : "from some marking of the on_abort skeleton its end cannot be reached"});
    bool structure_ok = true;
    for (const ArgumentCheck& c : v.checks) {
      if (c.name == "on_abort_always_ends") continue;
      structure_ok = structure_ok && c.holds;
      if (!c.holds) error("verify.argument", "", "the skeleton argument does not hold for this plan (" + c.name + "): " + c.detail);
    }
    const auto steps_ok = std::find_if(v.checks.begin(), v.checks.end(),
                                       [](const ArgumentCheck& c) { return c.name == "steps_as_instantiated"; })->holds;
    const std::optional<bool> argument = both(structure_ok, abort_ends);
    // Some run of on_abort from its start reaches its end (completing, or by a failure).
    std::optional<bool> abort_reaches_end;
    if (ra.place_max[abort.completed] > 0 || ra.place_max[*abort.ended_by_failure] > 0) abort_reaches_end = true;
    else if (ra.complete) abort_reaches_end = false;

    v.bounded = both(rm.bounded, ra.bounded);
    // Skeleton places one-safe, and every step one-safe whenever its skeleton place is.
    v.one_safe = both(both(rm.one_safe, ra.one_safe), steps_ok);
    const std::optional<bool> main_ok = rm.deadlock_free_verdict();
    const std::optional<bool> abort_ok = ra.deadlock_free_verdict();
    // Steps block only at waits and joins (steps_as_instantiated), failures and aborts end in
    // on_abort (drain_completes): then the full net deadlocks iff a skeleton does.
    v.deadlock_free = both(both(main_ok, abort_ok), structure_ok);
    // The skeleton's final marking is reachable iff the mission can complete.
    if (rm.final_deadlocks > 0) v.can_complete = true;
    else if (rm.complete) v.can_complete = false;
    // From a running marking: abort is enabled (abort_enabled_while_active), the drain ends
    // and starts on_abort from its one start marking (one_phase_token, drain_completes); so
    // aborting is always possible iff on_abort can end from its start. Finishing is always
    // possible iff on_abort can end from every marking it reaches (on_abort_always_ends): its
    // start is reachable from every running marking, and before the start the mission can
    // start, after the end it is final.
    v.abort_always_reachable = both(structure_ok, abort_reaches_end);
    v.can_always_finish = argument;
    if (main_ok == false) {
      for (TransitionId t : rm.deadlock_trace) v.deadlock_trace.push_back(main.net.transition(t).id);
      error("verify.deadlock", "", "deadlock: " + explain_waits(main, replay(main.net, rm.deadlock_trace)));
    } else if (v.can_complete == false) {
      error("verify.cannot_complete", "", "the mission can never complete");
    }
    if (v.abort_always_reachable == false)
      error("verify.abort_unreachable", "", "abort cannot be reached: on_abort can never end from its start");
    if (abort_ok == false || abort_ends == false)
      error("verify.cannot_finish", "", "on_abort can get stuck, so an aborted mission may never finish: " +
                                            explain_waits(abort, replay(abort.net, abort_ok == false ? ra.deadlock_trace
                                                                                                     : ra.queries[0].trace)));
    if (v.complete) {
      v.dead_steps.emplace();
      auto dead = [&](const Skeleton& sk, const engine::AnalysisResult& r) {
        for (const auto& [step, place] : sk.positions) {
          if (r.place_max[place] != 0) continue;
          v.dead_steps->push_back(step->id);
          error("verify.dead_step", step->pointer, "step " + quote(step->id) + " can never start");
        }
      };
      dead(main, rm);
      dead(abort, ra);
    }
  }

  // Partial-order reduction on the compiled net itself (docs/plans.md, "The reduced method").
  // The net has priorities (the drain preempts everything once an abort is requested), and a
  // stubborn set cannot leave out a transition that may preempt it — the operator's abort
  // conflicts with every step — so the net is split at its one phase change, each side
  // explored with what suits it, and the split is checked for this plan:
  // - the running phase (before any abort): the compiled net without the operator's and the
  //   supervisors' transitions, the drain, on_abort and the steps' failure exits, explored
  //   with stubborn sets (no priorities are left there). A failure exit (a step's failure
  //   that aborts the mission) leaves its trigger enabled until it fires, so no run through
  //   one reaches a dead end of the running phase: leaving them out keeps every dead end, and
  //   a dead marking where one would be enabled is an end. Every place gets an overflow
  //   transition taking two tokens into `overflow`, so a place that can hold two tokens is a
  //   dead end like any other — found by the reduction — once every run is known to be
  //   finite (decided on the reduced graph, where it is exact).
  // - the abort phase: whatever marking an abort came from, the drain empties the main
  //   mission (drain_completes) and on_abort starts from one marking, `abort.entry` and the
  //   actuators; the compiled net is explored exhaustively from there.
  /// Returns false when Auto should go on to the skeleton: the running phase was not
  /// explored to the end within `budget` markings, or has a cycle.
  bool reduced(std::uint64_t budget) {
    Verification& v = report_.verification;
    v.method = "reduced";
    const auto& g = m_.places;
    const engine::Net& net = m_.net;
    const std::size_t np = net.place_count(), nt = net.transition_count();

    v.checks = check_skeleton_argument(m_);
    v.checks.push_back(check_failure_exits(m_));
    bool structure_ok = true;
    for (const ArgumentCheck& c : v.checks) {
      structure_ok = structure_ok && c.holds;
      if (!c.holds) error("verify.argument", "", "the reduced method's split does not hold for this plan (" + c.name + "): " + c.detail);
    }

    // Which transitions the running phase keeps.
    const auto abort_entry = net.find_place("abort.entry");
    std::vector<bool> in_abort(np, false);
    for (PlaceId p = 0; p < np; ++p) {
      const int step = m_.place_source[p].step;
      in_abort[p] = (abort_entry && p == *abort_entry) || (step >= 0 && m_.steps[static_cast<std::size_t>(step)].in_abort);
    }
    std::vector<bool> control(nt, false), drop(nt, false);
    for (TransitionId t : m_.control_transitions) control[t] = true;
    std::vector<bool> give_up(np, false);
    for (TransitionId t = 0; t < nt; ++t) {
      const engine::Transition& tr = net.transition(t);
      const auto touches = [&](const std::vector<engine::Arc>& arcs, PlaceId p) {
        return std::any_of(arcs.begin(), arcs.end(), [p](const engine::Arc& a) { return a.place == p; });
      };
      const bool abort_side = touches(tr.inputs, g.abort_requested) || touches(tr.reads, g.abort_requested) ||
                              std::any_of(tr.inputs.begin(), tr.inputs.end(), [&](const engine::Arc& a) { return in_abort[a.place]; });
      const bool trigger = !control[t] && touches(tr.outputs, g.abort_requested);
      if (trigger)
        for (const engine::Arc& a : tr.inputs)
          if (a.place != g.active) give_up[a.place] = true;
      drop[t] = control[t] || abort_side || trigger;
    }
    // The failure exits: what puts a token where a trigger takes it.
    std::vector<TransitionId> exits;
    for (TransitionId t = 0; t < nt; ++t)
      for (const engine::Arc& a : net.transition(t).outputs)
        if (give_up[a.place] && !drop[t]) {
          drop[t] = true;
          exits.push_back(t);
        }

    // The actuators are a lock that motion steps take with their entry token and give back
    // on leaving `running`, waiting for nothing while they hold it (steps_as_instantiated):
    // any run without the lock can be reordered into one with it — each motion step's start
    // moved to just before its end — reaching the same marking, but for the steps still
    // running at the end, which are then still ready. So without the lock the running phase
    // has the same dead markings, the same places that can hold two tokens and the same
    // reachable steps, while the order in which parallel branches take the lock, a real
    // conflict no reduction could drop, no longer multiplies the states. (Task events and
    // actions are copied too; the analyser treats every event as free.)
    engine::NetBuilder b = copy_net(net, {drop, nullptr, g.actuators, true}, ".running");
    const PlaceId overflow = b.add_place("overflow", 0);
    for (PlaceId p = 0; p < np; ++p) {
      const TransitionId o = b.add_transition("overflow." + net.place(p).id);
      b.add_input(o, p, 2);
      b.add_output(o, overflow);
    }
    const engine::Net running = b.build();

    const PlaceId completed = g.completed;
    auto enabled_in_net = [&net](TransitionId t, std::span<const Tokens> mk) {
      const engine::Transition& tr = net.transition(t);
      for (const auto& a : tr.inputs)
        if (mk[a.place] < a.weight) return false;
      for (const auto& a : tr.reads)
        if (mk[a.place] < a.weight) return false;
      for (const auto& a : tr.inhibitors)
        if (mk[a.place] >= a.weight) return false;
      return true;
    };
    engine::AnalysisOptions ro = compiled_net_options(budget);
    ro.reduce_deadlocks = true;
    ro.decide_acyclic = true;
    ro.liveness = false;
    ro.is_final = [&](std::span<const Tokens> mk) {
      if (mk[completed] > 0 || mk[overflow] > 0) return true;
      return std::any_of(exits.begin(), exits.end(), [&](TransitionId t) { return enabled_in_net(t, mk); });
    };
    const engine::AnalysisResult rr = engine::analyse(running, ro);
    if (options_.method == CheckOptions::Method::Auto && (!rr.complete || rr.acyclic != true)) return false;

    // The abort phase, from its one start marking.
    std::vector<Tokens> start(np, 0);
    if (abort_entry) start[*abort_entry] = 1;
    start[g.actuators] = 1;
    engine::NetBuilder ab = copy_net(net, {.initial = &start}, ".abort");
    const engine::Net abort_net = ab.build();
    engine::AnalysisOptions ao = compiled_net_options(options_.max_states);
    const PlaceId aborted = g.aborted;
    ao.is_final = [aborted](std::span<const Tokens> mk) { return mk[aborted] > 0; };
    ao.queries.push_back({"always_ends", {}, ao.is_final});
    const engine::AnalysisResult ra = engine::analyse(abort_net, ao);

    v.states = rr.states + ra.states;
    v.complete = rr.complete && ra.complete && rr.acyclic.has_value();
    const bool finite = rr.acyclic == true;
    if (rr.acyclic == false)
      error("verify.argument", "", "the running phase has a cycle, so the reduced method cannot decide one-safety and completion; use --method exhaustive or compositional");

    // Running phase: a place with two tokens, a dead end, completion.
    std::optional<bool> running_safe;
    if (rr.max_tokens_place > 1 || rr.place_max[overflow] > 0) running_safe = false;
    else if (rr.complete && finite) running_safe = true;
    std::optional<bool> running_dead_free;
    if (rr.deadlocks != rr.final_deadlocks) running_dead_free = false;
    else if (rr.complete && finite) running_dead_free = true;
    std::optional<bool> can_complete;
    if (rr.place_max[completed] > 0) can_complete = true;
    else if (rr.complete && finite) can_complete = false;

    v.one_safe = both(both(running_safe, ra.one_safe), structure_ok);
    v.bounded = v.one_safe == true ? both(true, ra.bounded) : std::nullopt;
    if (v.one_safe == false && (running_safe == false || ra.one_safe == false))
      error("verify.not_one_safe", "", "a place of the compiled net can hold more than one token");
    v.deadlock_free = both(both(running_dead_free, ra.deadlock_free_verdict()), structure_ok);
    v.can_complete = can_complete;
    std::optional<bool> abort_reaches_end;
    if (ra.place_max[aborted] > 0) abort_reaches_end = true;
    else if (ra.complete) abort_reaches_end = false;
    v.abort_always_reachable = both(structure_ok, abort_reaches_end);
    v.can_always_finish = both(structure_ok, ra.queries[0].holds);

    if (running_dead_free == false) {
      for (TransitionId t : rr.deadlock_trace) v.deadlock_trace.push_back(running.transition(t).id);
      const auto mk = replay(running, rr.deadlock_trace);
      error("verify.deadlock", pointer_of_marking(mk), "deadlock: " + explain_marking(running, mk) + trace_text(running, rr.deadlock_trace));
    } else if (ra.deadlock_free_verdict() == false) {
      const auto mk = replay(abort_net, ra.deadlock_trace);
      error("verify.cannot_finish", pointer_of_marking(mk),
            "on_abort can get stuck, so an aborted mission may never finish: " + explain_marking(abort_net, mk) +
                trace_text(abort_net, ra.deadlock_trace));
    } else if (v.can_complete == false) {
      error("verify.cannot_complete", "", "the mission can never complete (every run aborts)");
    }
    if (ra.queries[0].holds == false && ra.deadlock_free_verdict() != false)
      error("verify.cannot_finish", pointer_of_trace_in(abort_net, ra.queries[0].trace),
            "from some state of on_abort the mission can neither complete nor abort" + trace_text(abort_net, ra.queries[0].trace));
    if (v.abort_always_reachable == false && abort_reaches_end == false)
      error("verify.abort_unreachable", "", "abort cannot be reached: on_abort can never end from its start");

    // Dead steps: on_abort's are exact (explored in full). A step of the main mission seen in
    // the reduced graph is reachable; when the mission can complete every one is seen (a run
    // that completes passes every step of the main mission), else those not seen are unknown.
    if (v.complete) {
      std::vector<const CompiledStep*> unseen_main;
      std::vector<std::string> dead;
      for (const CompiledStep& s : m_.steps) {
        if (!s.ready || s.plan->type != PlanStep::Type::Primitive) continue;
        if (s.in_abort) {
          if (ra.place_max[*s.ready] == 0) dead.push_back(s.id);
        } else if (rr.place_max[*s.ready] == 0) {
          unseen_main.push_back(&s);
        }
      }
      if (unseen_main.empty()) {
        v.dead_steps = dead;
        for (const std::string& id : dead) {
          const CompiledStep* s = m_.step_by_id(id);
          error("verify.dead_step", s->pointer, "step " + quote(id) + " can never start");
        }
      }
    }
    return true;
  }

  std::string pointer_of_trace_in(const engine::Net& net, const std::vector<TransitionId>& trace) const {
    return pointer_of_marking(replay(net, trace));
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

  // One motion step owns the actuators: y = actuators + every motion step's running place is
  // a place invariant with value 1. The compiler builds the net so that it is; checking the one
  // known vector against the incidence matrix is linear in the net, where computing every
  // P-invariant is not.
  void actuator_invariant() {
    Verification& v = report_.verification;
    std::vector<std::pair<PlaceId, std::uint64_t>> y{{m_.places.actuators, 1}};
    for (const CompiledStep& s : m_.steps)
      if (s.running && s.plan->kind != nullptr && s.plan->kind->motion) y.emplace_back(*s.running, 1);
    const engine::InvariantCheck c = engine::check_p_invariant(m_.net, y);
    v.single_actuator_owner = c.invariant && c.value == 1;
    if (v.single_actuator_owner) return;
    std::string why;
    if (!c.invariant) {
      const TransitionId t = *c.violated_by;
      why = "transition " + quote(m_.net.transition(t).id) + " changes the number of actuator owners";
      error("verify.actuator_invariant", m_.transition_source[t].pointer,
            "the compiled net does not keep 'one motion step owns the actuators': " + why);
    } else {
      error("verify.actuator_invariant", "",
            "the compiled net starts with " + std::to_string(c.value) + " actuator owners instead of 1");
    }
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
  std::size_t errors_before_ = 0;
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
  if (vehicle && vehicle->battery) {
    const math::BatterySpec& b = *vehicle->battery;
    report.stats.energy_wh = est.used_j() / math::kJoulesPerWattHour;
    report.stats.battery_wh = b.capacity_j / math::kJoulesPerWattHour;
    if (est.runs_out != nullptr) {
      char msg[400];
      std::snprintf(msg, sizeof msg,
                    "the battery cannot fly this plan: by the end of step \"%s\" it has drawn about %.0f Wh and the "
                    "way home from there needs %.0f Wh more, beyond the %.0f Wh usable (capacity %.0f Wh less its "
                    "%.0f %% reserve)",
                    est.runs_out->id.c_str(), est.runs_out_drawn_j / math::kJoulesPerWattHour,
                    est.runs_out_return_j / math::kJoulesPerWattHour,
                    (b.capacity_j - b.reserve_j()) / math::kJoulesPerWattHour, b.capacity_j / math::kJoulesPerWattHour,
                    100.0 * b.reserve_fraction);
      report.errors.push_back({"energy.insufficient", est.runs_out->pointer, msg, report.plan->source});
    }
  }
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
