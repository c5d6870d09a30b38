// `gannet intercept-study`, `dock-study` and `survey-study` as a user runs them: exit codes,
// error messages, JSON contracts (issue 4).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

using gannet::test::CliRun;

CliRun gannet(const std::string& args) { return gannet::test::run_command(GANNET_BINARY, args, "gannet_study"); }

TEST(StudyCli, InterceptStudyPrintsJsonWithOneMissPerRun) {
  const CliRun r = gannet("intercept-study --guidance pn --target straight --info range-angle --runs 3 --seed 2 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["guidance"], "pn");
  EXPECT_EQ(j["runs"], 3);
  EXPECT_EQ(j["miss_m"].size(), 3u);
  EXPECT_LT(j["miss_mean_m"].get<double>(), 2.0);
}

TEST(StudyCli, InterceptStudyIsDeterministicForASeed) {
  const std::string args = "intercept-study --guidance lqr --target zigzag --info range-angle --runs 2 --seed 5 --json";
  EXPECT_EQ(gannet(args).out, gannet(args).out);
}

TEST(StudyCli, BadValuesExitWithUsageAndSayWhy) {
  CliRun r = gannet("intercept-study --guidance magic");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--guidance"), std::string::npos);
  r = gannet("intercept-study --guidance lqr --info angle");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("needs the target's range"), std::string::npos);
  r = gannet("dock-study --runs 0");
  EXPECT_EQ(r.exit_code, 64);
  r = gannet("survey-study --current fast");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("SPEED@DIR_DEG"), std::string::npos);
  r = gannet("survey-study --law pid");
  EXPECT_EQ(r.exit_code, 64);
}

TEST(StudyCli, DockStudyReportsSuccessRateAndPerRunFigures) {
  const CliRun r = gannet("dock-study --runs 4 --seed 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["run"].size(), 4u);
  EXPECT_EQ(j["run"][0]["side"], "starboard");
  EXPECT_EQ(j["run"][1]["side"], "port");
  EXPECT_DOUBLE_EQ(j["success_rate"].get<double>(), 1.0);
}

TEST(StudyCli, SurveyStudyReportsEachLaw) {
  const CliRun r = gannet("survey-study --law ilos --obstacles false --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["laws"].size(), 1u);
  EXPECT_EQ(j["laws"][0]["law"], "ilos");
  EXPECT_TRUE(j["laws"][0]["completed"].get<bool>());
  EXPECT_TRUE(j["laws"][0]["min_obstacle_clearance_m"].is_null());  // no obstacles
}

}  // namespace
