// `gannet net analyze|dot|invariants` and the `gannet demo` default job.

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "gannet/engine/analyser.hpp"
#include "gannet/engine/pnml.hpp"

namespace gannet::apps {

namespace {

using engine::AnalysisResult;
using engine::Net;
using nlohmann::json;

constexpr int kExitBadInput = 2;

json to_json(const Net& net, const AnalysisResult& r) {
  auto opt = [](const std::optional<bool>& b) { return b ? json(*b) : json(nullptr); };
  json dead = json::array();
  for (auto t : r.dead_transitions) dead.push_back(net.transition(t).id);
  json inv = json::array();
  for (const auto& i : r.invariants.invariants) {
    json w = json::object();
    for (const auto& [p, c] : i.weights) w[net.place(p).id] = c;
    inv.push_back({{"weights", w}, {"value", i.value}});
  }
  json bounds = json::object();
  for (engine::PlaceId p = 0; p < net.place_count(); ++p)
    bounds[net.place(p).id] = r.invariants.bounds[p] ? json(*r.invariants.bounds[p]) : json(nullptr);
  json trace = json::array();
  for (auto t : r.deadlock_trace) trace.push_back(net.transition(t).id);
  json out = {
      {"net", std::string(net.name())},
      {"places", r.places},
      {"transitions", r.transitions},
      {"complete", r.complete},
      {"reduced", r.reduced},
      {"states", r.states},
      {"edges", r.edges},
      {"deadlocks", r.deadlocks},
      {"deadlock_trace", r.deadlocks > 0 ? trace : json(nullptr)},
      {"deadlock_free", opt(r.deadlock_free_verdict())},
      {"bounded", opt(r.bounded)},
      {"max_tokens_place", r.max_tokens_place},
      {"max_tokens_marking", r.max_tokens_marking},
      {"one_safe", opt(r.one_safe)},
      {"live", opt(r.live)},
      {"quasi_live", opt(r.quasi_live)},
      {"dead_transitions", r.complete ? dead : json(nullptr)},
      {"p_invariants", inv},
      {"p_invariants_complete", r.invariants.complete},
      {"structural_bounds", bounds},
      {"marking_bits", r.marking_bits},
      {"state_bytes", r.state_bytes},
      {"graph_bytes", r.graph_bytes},
      {"seconds", r.seconds},
  };
  if (r.bounded == false) {
    json ut = json::array();
    for (auto t : r.unbounded_trace) ut.push_back(net.transition(t).id);
    out["unbounded_trace"] = ut;
  }
  return out;
}

std::string yes_no(const std::optional<bool>& b) { return b ? (*b ? "yes" : "no") : "unknown"; }

void print_text(const Net& net, const AnalysisResult& r, std::FILE* out) {
  std::fprintf(out, "net %s: %zu places, %zu transitions\n", std::string(net.name()).c_str(), r.places,
               r.transitions);
  std::fprintf(out, "state space: %llu states, %llu edges%s (%.3f s)\n",
               static_cast<unsigned long long>(r.states), static_cast<unsigned long long>(r.edges),
               r.complete ? "" : " -- INCOMPLETE", r.seconds);
  if (r.reduced) std::fprintf(out, "stubborn-set reduced graph: deadlocks exact, other verdicts unknown\n");
  std::fprintf(out, "bounded: %s   one-safe: %s   max tokens: %llu in a place, %llu in a marking\n",
               yes_no(r.bounded).c_str(), yes_no(r.one_safe).c_str(),
               static_cast<unsigned long long>(r.max_tokens_place),
               static_cast<unsigned long long>(r.max_tokens_marking));
  std::fprintf(out, "deadlock-free: %s   deadlocks: %llu", yes_no(r.deadlock_free_verdict()).c_str(),
               static_cast<unsigned long long>(r.deadlocks));
  if (r.deadlocks > 0) std::fprintf(out, "  (shortest: %s)", engine::format_trace(net, r.deadlock_trace).c_str());
  std::fprintf(out, "\nlive: %s   quasi-live: %s", yes_no(r.live).c_str(), yes_no(r.quasi_live).c_str());
  if (r.complete && !r.dead_transitions.empty()) {
    std::fprintf(out, "   dead transitions (%zu):", r.dead_transitions.size());
    for (std::size_t i = 0; i < r.dead_transitions.size() && i < 10; ++i)
      std::fprintf(out, " %s", net.transition(r.dead_transitions[i]).id.c_str());
    if (r.dead_transitions.size() > 10) std::fprintf(out, " ...");
  }
  std::fprintf(out, "\np-invariants: %zu%s, structurally bounded: %s\n", r.invariants.invariants.size(),
               r.invariants.complete ? "" : " (incomplete)", r.invariants.covers_all() ? "yes" : "no");
  if (r.bounded == false)
    std::fprintf(out, "unbounded: %s\n", engine::format_trace(net, r.unbounded_trace).c_str());
  if (!r.complete && r.bounded != false)
    std::fprintf(out, "note: exploration stopped at --max-states; counts are lower bounds\n");
}

/// A small coordination net: two vehicles share one recovery slip (a mutex) and each loops
/// survey -> return -> recover. Used as `gannet demo`'s embedded default.
constexpr const char* kDemoNet = R"(<?xml version="1.0"?>
<pnml xmlns="http://www.pnml.org/version-2009/grammar/pnml">
 <net id="harbour-slip" type="http://www.pnml.org/version-2009/grammar/ptnet">
  <page id="g">
   <place id="slip_free"><initialMarking><text>1</text></initialMarking></place>
   <place id="a_survey"><initialMarking><text>1</text></initialMarking></place>
   <place id="a_wait"/><place id="a_recover"/>
   <place id="b_survey"><initialMarking><text>1</text></initialMarking></place>
   <place id="b_wait"/><place id="b_recover"/>
   <transition id="a_return"/><transition id="a_enter"/><transition id="a_leave"/>
   <transition id="b_return"/><transition id="b_enter"/><transition id="b_leave"/>
   <arc id="1" source="a_survey" target="a_return"/><arc id="2" source="a_return" target="a_wait"/>
   <arc id="3" source="a_wait" target="a_enter"/><arc id="4" source="slip_free" target="a_enter"/>
   <arc id="5" source="a_enter" target="a_recover"/><arc id="6" source="a_recover" target="a_leave"/>
   <arc id="7" source="a_leave" target="a_survey"/><arc id="8" source="a_leave" target="slip_free"/>
   <arc id="9" source="b_survey" target="b_return"/><arc id="10" source="b_return" target="b_wait"/>
   <arc id="11" source="b_wait" target="b_enter"/><arc id="12" source="slip_free" target="b_enter"/>
   <arc id="13" source="b_enter" target="b_recover"/><arc id="14" source="b_recover" target="b_leave"/>
   <arc id="15" source="b_leave" target="b_survey"/><arc id="16" source="b_leave" target="slip_free"/>
  </page>
 </net>
</pnml>)";

int analyze(const std::string& file, bool as_json, std::uint64_t max_states, bool liveness, bool reduce) {
  Net net;
  try {
    if (!std::filesystem::exists(file)) {
      std::fprintf(stderr, "gannet: %s: no such file\n", file.c_str());
      return kExitBadInput;
    }
    net = engine::read_pnml_file(file);
  } catch (const engine::PnmlError& e) {
    std::fprintf(stderr, "gannet: %s\n", e.what());
    return kExitBadInput;
  } catch (const engine::NetError& e) {
    std::fprintf(stderr, "gannet: %s: %s\n", file.c_str(), e.what());
    return kExitBadInput;
  }
  engine::AnalysisOptions options;
  options.max_states = max_states;
  options.liveness = liveness;
  options.reduce_deadlocks = reduce;
  const AnalysisResult r = engine::analyse(net, options);
  if (as_json)
    std::cout << to_json(net, r).dump(2) << '\n';
  else
    print_text(net, r, stdout);
  return kExitOk;
}

}  // namespace

void register_net_commands(CLI::App& app, int& exit_code) {
  auto* net = app.add_subcommand("net", "Petri net tools: analyse, draw (PNML files)");
  net->require_subcommand(1);

  struct AnalyzeArgs {
    std::string file;
    bool json = false;
    std::uint64_t max_states = 50'000'000;
    bool no_liveness = false;
    bool reduce = false;
  };
  auto args = std::make_shared<AnalyzeArgs>();
  auto* analyze_cmd = net->add_subcommand("analyze", "Explore the reachability graph of a PNML net and report its properties");
  analyze_cmd->alias("analyse");
  analyze_cmd->add_option("FILE", args->file, "PNML file (ISO/IEC 15909-2 P/T net)")->required();
  analyze_cmd->add_flag("--json", args->json, "Print one JSON object instead of text");
  analyze_cmd->add_option("--max-states", args->max_states, "Stop after this many states (reports complete: false)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  analyze_cmd->add_flag("--no-liveness", args->no_liveness,
                        "Do not keep the graph: faster, less memory; live and queries become unknown");
  analyze_cmd->add_flag("--reduce", args->reduce,
                        "Stubborn-set reduction for the deadlock question (nets without priorities): every "
                        "deadlock is found, other verdicts become unknown");
  analyze_cmd->callback([args, &exit_code] {
    exit_code = analyze(args->file, args->json, args->max_states, !args->no_liveness, args->reduce);
  });

  auto dot_file = std::make_shared<std::string>();
  auto* dot_cmd = net->add_subcommand("dot", "Print a PNML net in Graphviz DOT");
  dot_cmd->add_option("FILE", *dot_file, "PNML file")->required();
  dot_cmd->callback([dot_file, &exit_code] {
    try {
      if (!std::filesystem::exists(*dot_file)) {
        std::fprintf(stderr, "gannet: %s: no such file\n", dot_file->c_str());
        exit_code = kExitBadInput;
        return;
      }
      engine::write_dot(engine::read_pnml_file(*dot_file), std::cout);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gannet: %s\n", e.what());
      exit_code = kExitBadInput;
    }
  });
}

void register_demo_command(CLI::App& app, int& exit_code) {
  auto* demo = app.add_subcommand("demo", "Run the embedded default job (analyse a sample coordination net)");
  demo->callback([&exit_code] {
    const Net net = engine::read_pnml_string(kDemoNet, "<embedded harbour-slip net>");
    const AnalysisResult r = engine::analyse(net);
    std::printf("Gannet demo: two vehicles sharing one recovery slip (embedded net)\n\n");
    print_text(net, r, stdout);
    exit_code = r.complete ? kExitOk : kExitFailure;
  });
}

}  // namespace gannet::apps
