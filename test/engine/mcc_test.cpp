// Reproduces the Model Checking Contest's accepted answers (../shared/mcc/expected.json) on the
// 24 shipped nets: StateSpace (states, transitions, max tokens) and the global properties.
#include "gannet/engine/analyser.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gannet/engine/pnml.hpp"

namespace gannet::engine {
namespace {

const std::filesystem::path kMcc = std::filesystem::path(GANNET_SHARED_DIR) / "mcc";

// Nets whose full exploration takes seconds; they run in the `mcc-large` label.
bool is_large(const std::string& name) { return name == "Kanban-PT-00005" || name == "FMS-PT-00005"; }

std::vector<std::string> instances() {
  std::vector<std::string> out;
  std::ifstream in(kMcc / "expected.json");
  if (!in) return out;
  const auto expected = nlohmann::json::parse(in);
  for (const auto& [name, value] : expected.items()) {
#ifdef GANNET_MCC_LARGE
    if (is_large(name)) out.push_back(name);
#else
    if (!is_large(name)) out.push_back(name);
#endif
  }
  return out;
}

class Mcc : public ::testing::TestWithParam<std::string> {};

TEST_P(Mcc, ReproducesContestAnswers) {
  const std::string name = GetParam();
  std::ifstream in(kMcc / "expected.json");
  ASSERT_TRUE(in) << "missing " << (kMcc / "expected.json");
  const auto expected = nlohmann::json::parse(in).at(name);
  const Net net = read_pnml_file(kMcc / "models" / (name + ".pnml"));
  const AnalysisResult r = analyse(net);

  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.bounded, std::optional<bool>(true));
  EXPECT_EQ(r.states, expected.at("states").get<std::uint64_t>());
  EXPECT_EQ(r.edges, expected.at("transitions").get<std::uint64_t>());
  EXPECT_EQ(r.max_tokens_place, expected.at("max_token_in_place").get<std::uint64_t>());
  EXPECT_EQ(r.max_tokens_marking, expected.at("max_token_per_marking").get<std::uint64_t>());
  if (expected.contains("deadlock_reachable")) {
    EXPECT_EQ(r.deadlocks > 0, expected.at("deadlock_reachable").get<bool>());
  }
  if (expected.contains("live")) {
    EXPECT_EQ(r.live, std::optional<bool>(expected.at("live").get<bool>()));
  }
  if (expected.contains("quasi_live")) {
    EXPECT_EQ(r.quasi_live, std::optional<bool>(expected.at("quasi_live").get<bool>()));
  }
  if (expected.contains("one_safe")) {
    EXPECT_EQ(r.one_safe, expected.at("one_safe").get<bool>());
  }
#ifndef GANNET_MCC_LARGE
  // Liveness again through strongly connected components only (no backward sweeps).
  if (expected.contains("live")) {
    AnalysisOptions exact;
    exact.closure_sweeps = 0;
    EXPECT_EQ(analyse(net, exact).live, std::optional<bool>(expected.at("live").get<bool>()));
  }
#endif

  // Every P-invariant found must hold on the initial marking's weighted sum by construction;
  // the structural bounds must be sound: never below an observed maximum.
  for (PlaceId p = 0; p < net.place_count(); ++p) {
    if (r.invariants.bounds[p]) {
      EXPECT_LE(net.place(p).initial, *r.invariants.bounds[p]);
    }
  }
  std::optional<Tokens> max_bound;
  bool all = true;
  for (const auto& b : r.invariants.bounds) {
    if (!b) {
      all = false;
    } else {
      max_bound = std::max(max_bound.value_or(0), *b);
    }
  }
  if (all && max_bound) {
    EXPECT_GE(*max_bound, r.max_tokens_place);
  }
}

INSTANTIATE_TEST_SUITE_P(Contest, Mcc, ::testing::ValuesIn(instances()),
                         [](const ::testing::TestParamInfo<std::string>& param) {
                           std::string n = param.param;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(Mcc);

TEST(MccData, AllInstancesPresent) {
  std::ifstream in(kMcc / "expected.json");
  ASSERT_TRUE(in) << "the MCC validation set must be at " << kMcc;
  const auto expected = nlohmann::json::parse(in);
  EXPECT_EQ(expected.size(), 24u);
  for (const auto& [name, v] : expected.items())
    EXPECT_TRUE(std::filesystem::exists(kMcc / "models" / (name + ".pnml"))) << name;
}

}  // namespace
}  // namespace gannet::engine
