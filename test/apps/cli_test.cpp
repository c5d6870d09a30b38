// The `gannet` command line as a user runs it: exit codes, messages, JSON contracts.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "gannet/storage/database.hpp"

namespace {

using gannet::test::CliRun;

CliRun gannet(const std::string& args) { return gannet::test::run_command(GANNET_BINARY, args, "gannet_cli"); }

const std::string kModels = std::string(GANNET_SHARED_DIR) + "/mcc/models/";

TEST(Cli, HelpDescribesEveryCommand) {
  const CliRun r = gannet("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* cmd : {"net", "demo"}) EXPECT_NE(r.out.find(cmd), std::string::npos) << cmd;
  const CliRun n = gannet("net analyze --help");
  EXPECT_EQ(n.exit_code, 0);
  EXPECT_NE(n.out.find("--max-states"), std::string::npos);
  EXPECT_NE(n.out.find("--json"), std::string::npos);
}

TEST(Cli, UnknownOptionIsOneClearLineAndNonZeroExit) {
  const CliRun r = gannet("net analyze " + kModels + "ERK-PT-000001.pnml --frobnicate");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
  EXPECT_LE(std::count(r.err.begin(), r.err.end(), '\n'), 2);
}

TEST(Cli, MissingFileIsOneClearLine) {
  const CliRun r = gannet("net analyze /nonexistent/mission.pnml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "gannet: /nonexistent/mission.pnml: no such file\n");
}

TEST(Cli, MalformedPnmlNamesFileAndLine) {
  const auto bad = std::filesystem::temp_directory_path() / "gannet_cli_bad.pnml";
  std::ofstream(bad) << "<pnml>\n<net id='n'>\n<place id='p'>\n</net>\n";
  const CliRun r = gannet("net analyze " + bad.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad.string() + ":4:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("malformed XML"), std::string::npos) << r.err;
  std::filesystem::remove(bad);
}

TEST(Cli, AnalyzeJsonHasTheDocumentedFields) {
  const CliRun r = gannet("net analyze " + kModels + "Philosophers-PT-000005.pnml --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"places", "transitions", "states", "edges", "deadlocks", "bounded", "max_tokens_place",
                          "max_tokens_marking", "one_safe", "live", "quasi_live", "dead_transitions", "p_invariants",
                          "complete", "seconds"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["states"], 243);
  EXPECT_EQ(j["edges"], 945);
  EXPECT_EQ(j["deadlocks"], 2);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["live"], false);
  EXPECT_EQ(j["deadlock_trace"].size(), 5u);  // every philosopher takes the left fork
  EXPECT_FALSE(j["p_invariants"].empty());
}

TEST(Cli, MaxStatesReportsIncomplete) {
  const CliRun r = gannet("net analyze " + kModels + "Philosophers-PT-000010.pnml --json --max-states 1000");
  ASSERT_EQ(r.exit_code, 0);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["complete"], false);
  EXPECT_EQ(j["states"], 1000);
  EXPECT_TRUE(j["live"].is_null());
  EXPECT_TRUE(j["bounded"].is_null());
}

TEST(Cli, DotPrintsAGraph) {
  const CliRun r = gannet("net dot " + kModels + "ERK-PT-000001.pnml");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind("digraph", 0), 0u);
  EXPECT_NE(r.out.find("->"), std::string::npos);
}

const std::string kExamples = std::string(GANNET_SOURCE_DIR) + "/missions/examples/";

TEST(Cli, PlanCheckJsonHasTheDocumentedFields) {
  const CliRun r = gannet("plan check " + kExamples + "harbour_survey.json --json");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["valid"], true);
  EXPECT_TRUE(j["errors"].empty());
  EXPECT_TRUE(j["warnings"].is_array());
  for (const char* key : {"bounded", "one_safe", "deadlock_free", "can_always_finish", "dead_steps", "states"})
    EXPECT_TRUE(j["verification"].contains(key)) << key;
  for (const char* key : {"steps", "length_m", "duration_s", "survey_lines"}) EXPECT_TRUE(j["stats"].contains(key)) << key;
  EXPECT_EQ(j["stats"]["survey_lines"], 3);
  EXPECT_EQ(j["steps"][1]["survey"]["transects"], 3);  // the generated path is visible
}

TEST(Cli, PlanCheckExitCodes) {
  const auto dir = std::filesystem::temp_directory_path();
  const auto invalid = dir / "gannet_cli_invalid.json";
  std::ofstream(invalid) << R"({"gannet_plan": 1, "name": "x", "vehicle": "morvarid", "steps": [{"id": "a", "do": "fly"}]})";
  CliRun r = gannet("plan check " + invalid.string() + " --json");
  EXPECT_EQ(r.exit_code, 2);
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["valid"], false);
  EXPECT_EQ(j["errors"][0]["code"], "step.unknown_kind");
  EXPECT_EQ(j["errors"][0]["pointer"], "/steps/0/do");

  const auto deadlock = dir / "gannet_cli_deadlock.json";
  std::ofstream(deadlock) << R"({"gannet_plan": 1, "name": "x", "vehicle": "morvarid", "steps": [{"id": "p", "parallel": [
      [{"id": "a1", "do": "wait_signal", "name": "s1"}, {"id": "a2", "do": "signal", "name": "s2"}],
      [{"id": "b1", "do": "wait_signal", "name": "s2"}, {"id": "b2", "do": "signal", "name": "s1"}]]}]})";
  r = gannet("plan check " + deadlock.string() + " --json");
  EXPECT_EQ(r.exit_code, 3);
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["valid"], true);
  EXPECT_EQ(j["verification"]["deadlock_free"], false);
  std::filesystem::remove(invalid);
  std::filesystem::remove(deadlock);
}

TEST(Cli, PlanCompileWritesPnmlThatAnalyses) {
  const auto out = std::filesystem::temp_directory_path() / ("gannet_cli_net_" + std::to_string(::getpid()) + ".pnml");
  const CliRun c = gannet("plan compile " + kExamples + "dock_mothership.json -o " + out.string());
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const CliRun a = gannet("net analyze " + out.string() + " --json");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto j = nlohmann::json::parse(a.out);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["one_safe"], true);
  const CliRun d = gannet("plan compile " + kExamples + "dock_mothership.json --dot");
  EXPECT_EQ(d.out.rfind("digraph", 0), 0u);
  std::filesystem::remove(out);
}

TEST(Cli, SimRunsTheHarbourSurveyAndLogsIt) {
  const auto dir = std::filesystem::temp_directory_path() / ("gannet_cli_sim_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto report = dir / "report.json", db = dir / "run.db", svg = dir / "track.svg";
  const CliRun r = gannet("sim " + kExamples + "harbour_survey.json --quiet --seed 3 --current 0.2@90 --report " + report.string() +
                          " --db " + db.string() + " --svg " + svg.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  for (const char* key : {"outcome", "sim_time_s", "wall_time_s", "steps", "track_length_m", "cross_track_rms_m",
                          "cross_track_max_m", "nav_error_rms_m", "min_obstacle_distance_m", "geofence_breaches", "docked",
                          "dock_rel_speed_mps", "miss_distance_m", "thrust_diff_std_n", "thrust_reversals", "thrust_rate_rms_nps"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["outcome"], "completed");
  EXPECT_EQ(j["steps"].size(), 4u);
  EXPECT_EQ(j["steps"][1]["id"], "survey");
  EXPECT_EQ(j["steps"][1]["state"], "done");
  EXPECT_GT(j["sim_time_s"].get<double>(), 3000.0);
  std::ifstream s(svg);
  std::string first;
  std::getline(s, first);
  EXPECT_EQ(first.rfind("<svg", 0), 0u);

  const auto database = gannet::storage::Database::open(db.string());
  const auto runs = database.runs();
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].outcome, "completed");
  EXPECT_EQ(runs[0].seed, 3u);
  const auto events = database.events_after(runs[0].id, 0, 10000);
  ASSERT_GT(events.size(), 10u);
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].seq, i + 1);  // contiguous, no duplicates
  EXPECT_EQ(events.back().name, "mission.complete");
  EXPECT_GT(database.telemetry(runs[0].id, 0, 1e9, 100000).size(), 3000u);  // 1 Hz
  std::filesystem::remove_all(dir);
}

TEST(Cli, SimRefusesAnInvalidPlanWithTheCheckersErrors) {
  const auto bad = std::filesystem::temp_directory_path() / "gannet_cli_sim_bad.json";
  std::ofstream(bad) << R"({"gannet_plan": 1, "name": "x", "vehicle": "morvarid", "steps": [{"id": "a", "do": "goto"}]})";
  const CliRun r = gannet("sim " + bad.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing required parameter \"to\""), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("refusing to run"), std::string::npos);
  const CliRun c = gannet("sim " + bad.string() + " --current fast");
  EXPECT_NE(c.exit_code, 0);
  std::filesystem::remove(bad);
}

TEST(Cli, DemoRunsTheEmbeddedDefault) {
  const CliRun r = gannet("demo");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("deadlocks: 0"), std::string::npos) << r.out;
}

}  // namespace
