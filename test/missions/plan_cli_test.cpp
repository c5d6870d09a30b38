// `gannet plan check` as an operator runs it, on inputs that once crashed it.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_run.hpp"

namespace {

using gannet::test::CliRun;

CliRun gannet(const std::string& args) { return gannet::test::run_command(GANNET_BINARY, args, "gannet_plan_cli"); }

std::filesystem::path write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".json");
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

TEST(PlanCli, DeeplyNestedFileIsAnErrorWithFileAndPositionNotACrash) {
  const auto file = write_temp("gannet_nested", std::string(200'000, '['));
  const CliRun r = gannet("plan check " + file.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;  // invalid, not killed by a signal (-1)
  EXPECT_NE(r.err.find(file.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("line 1, column 65"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nested deeper than the limit of 64"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("[plan.json]"), std::string::npos) << r.err;

  const CliRun j = gannet("plan check --json " + file.string());
  EXPECT_EQ(j.exit_code, 2);
  const auto out = nlohmann::json::parse(j.out);
  ASSERT_EQ(out["errors"].size(), 1u);
  EXPECT_EQ(out["errors"][0]["code"], "plan.json");
  std::filesystem::remove(file);
}

TEST(PlanCli, IncompleteVerificationPrintsUnknownAndJsonNull) {
  std::string branches;
  for (int b = 0; b < 4; ++b) {
    std::string br;
    for (int k = 0; k < 4; ++k)
      br += std::string(k ? "," : "") + R"({"id": "w)" + std::to_string(b) + "_" + std::to_string(k) +
            R"(", "do": "wait", "duration_s": 1})";
    branches += std::string(b ? "," : "") + "[" + br + "]";
  }
  const auto file = write_temp("gannet_wide", R"({"gannet_plan": 1, "name": "wide", "vehicle": "otter",
    "steps": [{"id": "p", "parallel": [)" + branches + "]}]}");
  const CliRun r = gannet("plan check --method exhaustive --max-states 100 " + file.string());
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.out.find("one-safe unknown"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("deadlock-free unknown"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("verify.state_space_too_large"), std::string::npos) << r.err;
  const CliRun j = gannet("plan check --json --method exhaustive --max-states 100 " + file.string());
  const auto v = nlohmann::json::parse(j.out)["verification"];
  EXPECT_TRUE(v["one_safe"].is_null());
  EXPECT_TRUE(v["deadlock_free"].is_null());
  EXPECT_EQ(v["complete"], false);
  std::filesystem::remove(file);
}

}  // namespace
