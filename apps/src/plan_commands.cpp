// `gannet plan check|compile`: the operator's tools for mission plans.

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/engine/pnml.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/missions/primitive_reference.hpp"
#include "gannet/missions/report_json.hpp"

namespace gannet::apps {

namespace {

using nlohmann::json;

using runtime::vehicle_lookup;

bool read_file(const std::string& path, std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  text = ss.str();
  return true;
}

void print_text(const missions::CheckReport& r) {
  for (const auto& d : r.errors) std::fprintf(stderr, "error: %s\n", d.to_string().c_str());
  for (const auto& d : r.warnings) std::fprintf(stderr, "warning: %s\n", d.to_string().c_str());
  std::printf("plan %s: %s\n", r.plan->name.c_str(),
              !r.valid() ? "INVALID" : r.verified() ? "valid and verified" : "valid, VERIFICATION FAILED");
  std::printf("  %zu steps, %.0f m, about %.0f s", r.stats.steps, r.stats.length_m, r.stats.duration_s);
  if (r.stats.survey_lines > 0) std::printf(", %zu survey lines", r.stats.survey_lines);
  if (r.stats.energy_wh >= 0)
    std::printf(", about %.0f Wh of the battery's %.0f Wh", r.stats.energy_wh, r.stats.battery_wh);
  std::printf("\n");
  if (r.verification.ran) {
    const auto& v = r.verification;
    auto yn = [](std::optional<bool> b) { return !b ? "unknown" : *b ? "yes" : "NO"; };
    std::printf("  net: %zu places, %zu transitions; %s verification, %llu states (%.3f s)\n", r.mission->net.place_count(),
                r.mission->net.transition_count(), v.method.c_str(), static_cast<unsigned long long>(v.states), v.seconds);
    std::printf("  bounded %s, one-safe %s, deadlock-free %s, can always finish %s, abort always reachable %s,\n"
                "  can complete %s, one actuator owner %s, dead steps %s\n",
                yn(v.bounded), yn(v.one_safe), yn(v.deadlock_free), yn(v.can_always_finish), yn(v.abort_always_reachable),
                yn(v.can_complete), yn(v.single_actuator_owner),
                v.dead_steps ? std::to_string(v.dead_steps->size()).c_str() : "unknown");
  }
}

struct PlanArgs {
  std::string file;
  bool json = false;
  std::uint64_t max_states = 2'000'000;
  std::string method = "auto";
  std::string output;
  bool dot = false;
};

int load(const PlanArgs& a, std::unique_ptr<missions::CheckReport>& report) {
  std::string text;
  if (!std::filesystem::exists(a.file) || !read_file(a.file, text)) {
    std::fprintf(stderr, "gannet: %s: no such file\n", a.file.c_str());
    return 2;
  }
  missions::CheckOptions options;
  options.max_states = a.max_states;
  options.method = a.method == "exhaustive"      ? missions::CheckOptions::Method::Exhaustive
                   : a.method == "compositional" ? missions::CheckOptions::Method::Compositional
                   : a.method == "reduced"       ? missions::CheckOptions::Method::Reduced
                                                 : missions::CheckOptions::Method::Auto;
  report = std::make_unique<missions::CheckReport>(missions::check_plan(text, a.file, vehicle_lookup(), options));
  return 0;
}

}  // namespace

void register_plan_commands(CLI::App& app, int& exit_code) {
  auto* plan = app.add_subcommand("plan", "Mission plans: check, compile");
  plan->require_subcommand(1);

  auto check_args = std::make_shared<PlanArgs>();
  auto* check = plan->add_subcommand("check", "Validate a plan, compile it to a Petri net and verify the net");
  check->add_option("PLAN", check_args->file, "Plan file (JSON, format 1: docs/plans.md)")->required();
  check->add_flag("--json", check_args->json, "Print one JSON object");
  check->add_option("--max-states", check_args->max_states, "State budget of the verification")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  check->add_option("--method", check_args->method,
                    "Verification: exhaustive (every marking of the net), reduced (the net with "
                    "partial-order reduction, split at the abort), compositional (the plan's "
                    "synchronisation skeleton), or auto (exhaustive while small)")
      ->check(CLI::IsMember({"auto", "exhaustive", "compositional", "reduced"}))
      ->capture_default_str();
  check->callback([check_args, &exit_code] {
    std::unique_ptr<missions::CheckReport> r;
    if ((exit_code = load(*check_args, r)) != 0) return;
    if (check_args->json)
      std::cout << missions::check_report_json(*r).dump(2) << '\n';
    else
      print_text(*r);
    exit_code = r->exit_code();
  });

  auto compile_args = std::make_shared<PlanArgs>();
  auto* compile = plan->add_subcommand("compile", "Compile a plan and write its Petri net (PNML, or DOT with --dot)");
  compile->add_option("PLAN", compile_args->file, "Plan file")->required();
  compile->add_option("-o,--output", compile_args->output, "Output file (default: standard output)");
  compile->add_flag("--dot", compile_args->dot, "Write Graphviz DOT instead of PNML");
  compile->add_option("--max-states", compile_args->max_states, "State budget of the verification")
      ->check(CLI::PositiveNumber);
  compile->callback([compile_args, &exit_code] {
    std::unique_ptr<missions::CheckReport> r;
    if ((exit_code = load(*compile_args, r)) != 0) return;
    if (!r->valid()) {
      print_text(*r);
      exit_code = r->exit_code();
      return;
    }
    std::ofstream file;
    if (!compile_args->output.empty()) {
      file.open(compile_args->output);
      if (!file) {
        std::fprintf(stderr, "gannet: cannot write %s\n", compile_args->output.c_str());
        exit_code = 1;
        return;
      }
    }
    std::ostream& out = compile_args->output.empty() ? std::cout : file;
    if (compile_args->dot)
      engine::write_dot(r->mission->net, out);
    else
      engine::write_pnml(r->mission->net, out);
    if (!r->verified()) {
      for (const auto& d : r->errors) std::fprintf(stderr, "error: %s\n", d.to_string().c_str());
      std::fprintf(stderr, "gannet: the net was written, but verification failed\n");
    }
    exit_code = r->exit_code();
  });

  auto reference = std::make_shared<std::pair<std::string, bool>>(".", false);
  auto* ref = plan->add_subcommand(
      "reference", "Check (or --write) the primitives' reference generated from their registry: the step definitions of "
                   "missions/plan.schema.json and the kind table of docs/plans.md");
  ref->add_option("--source-dir", reference->first, "Source tree holding missions/ and docs/")->capture_default_str();
  ref->add_flag("--write", reference->second, "Regenerate the files instead of checking them");
  ref->callback([reference, &exit_code] {
    namespace fs = std::filesystem;
    const fs::path root = reference->first;
    exit_code = 0;
    for (const auto& [rel, regen] : std::initializer_list<std::pair<const char*, std::string (*)(std::string_view)>>{
             {"missions/plan.schema.json", &missions::regenerate_plan_schema},
             {"docs/plans.md", &missions::regenerate_plans_doc}}) {
      const fs::path path = root / rel;
      std::ifstream in(path);
      if (!in) {
        std::fprintf(stderr, "gannet plan reference: cannot read %s\n", path.c_str());
        exit_code = kExitFailure;
        return;
      }
      std::stringstream ss;
      ss << in.rdbuf();
      std::string fresh;
      try {
        fresh = regen(ss.str());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "gannet plan reference: %s: %s\n", path.c_str(), e.what());
        exit_code = kExitFailure;
        return;
      }
      if (fresh == ss.str()) {
        std::printf("%s: up to date\n", rel);
      } else if (reference->second) {
        std::ofstream(path) << fresh;
        std::printf("%s: regenerated\n", rel);
      } else {
        std::printf("%s: differs from the primitives' registry (run gannet plan reference --write)\n", rel);
        exit_code = kExitFailure;
      }
    }
  });
}

}  // namespace gannet::apps
