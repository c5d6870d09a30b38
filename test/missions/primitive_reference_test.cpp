// The primitives' registry is the single source of the plan schema's step definitions and of
// the kind table in docs/plans.md: the committed files must be what it generates.
#include "gannet/missions/primitive_reference.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace gannet::missions {
namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::filesystem::path kRoot = GANNET_SOURCE_DIR;

TEST(PrimitiveReference, PlanSchemaStepsAreGeneratedFromTheRegistry) {
  const std::string committed = read(kRoot / "missions" / "plan.schema.json");
  ASSERT_FALSE(committed.empty());
  EXPECT_EQ(regenerate_plan_schema(committed), committed)
      << "missions/plan.schema.json differs from the registry: run `build/bin/gannet plan reference --write`";
}

TEST(PrimitiveReference, PlansDocTableIsGeneratedFromTheRegistry) {
  const std::string committed = read(kRoot / "docs" / "plans.md");
  ASSERT_FALSE(committed.empty());
  EXPECT_EQ(regenerate_plans_doc(committed), committed)
      << "docs/plans.md differs from the registry: run `build/bin/gannet plan reference --write`";
}

TEST(PrimitiveReference, AChangedRegistryEntryIsDetected) {
  // The check can fail: a schema edited by hand (a range changed) is not what the registry says.
  std::string committed = read(kRoot / "missions" / "plan.schema.json");
  const auto at = committed.find("\"maximum\": 1000");
  ASSERT_NE(at, std::string::npos);
  committed.replace(at, 15, "\"maximum\": 999");
  EXPECT_NE(regenerate_plan_schema(committed), committed);
  EXPECT_THROW((void)regenerate_plans_doc("no markers here"), std::invalid_argument);
}

}  // namespace
}  // namespace gannet::missions
