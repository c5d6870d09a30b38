#include "gannet/tasks/param_schema.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace gannet::tasks {
namespace {

const ParamSchema& schema() {
  static const ParamSchema s{
      {"speed_mps", ParamType::Real, "m/s", 1.0, 0.0, 3.0, "desired speed"},
      {"laps", ParamType::Integer, "1", std::int64_t{2}, 1.0, 10.0, "number of laps"},
      {"reverse", ParamType::Boolean, "1", false, std::nullopt, std::nullopt, "go astern"},
      {"label", ParamType::Text, "", std::string("a"), std::nullopt, std::nullopt, "a label"},
  };
  return s;
}

TEST(ParamSchema, AcceptsValidValuesAndIntegerForReal) {
  EXPECT_TRUE(schema().validate({{"speed_mps", std::int64_t{2}}, {"laps", std::int64_t{3}}}).empty());
}

TEST(ParamSchema, RejectsUnknownParameter) {
  const auto d = schema().validate({{"sped_mps", 1.0}});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "param.unknown");
  EXPECT_EQ(d[0].pointer, "/sped_mps");
}

TEST(ParamSchema, RejectsWrongType) {
  const auto d = schema().validate({{"laps", 2.5}});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "param.type");
  EXPECT_EQ(d[0].pointer, "/laps");
}

TEST(ParamSchema, RejectsOutOfRangeAndNonFinite) {
  const auto d = schema().validate({{"speed_mps", 3.5}, {"laps", std::int64_t{0}}});
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].code, "param.range");
  EXPECT_EQ(d[1].code, "param.range");
  EXPECT_EQ(schema().validate({{"speed_mps", std::nan("")}}).at(0).code, "param.range");
}

TEST(ParamSchema, FillsDefaults) {
  const ParamSet p = schema().with_defaults({{"laps", std::int64_t{5}}});
  EXPECT_EQ(param_integer(p, "laps", 0), 5);
  EXPECT_DOUBLE_EQ(param_real(p, "speed_mps", 0.0), 1.0);
  EXPECT_FALSE(param_bool(p, "reverse", true));
  EXPECT_EQ(param_text(p, "label", ""), "a");
}

TEST(ParamSchema, BuiltinDefaultsSatisfyTheirOwnRanges) {
  // Every default must validate against its own spec.
  ParamSet defaults;
  for (const auto& s : schema().specs()) defaults.emplace(s.name, s.default_value);
  EXPECT_TRUE(schema().validate(defaults).empty());
}

}  // namespace
}  // namespace gannet::tasks

#include "gannet/tasks/complementary_navigation_task.hpp"
#include "gannet/tasks/ekf_navigation_task.hpp"
#include "gannet/tasks/fading_filter_task.hpp"

namespace gannet::tasks {
namespace {

TEST(ParamSchema, EveryFilterDefaultSatisfiesItsOwnRange) {
  for (const ParamSchema* s : {&EkfNavigationTask::static_schema(), &ComplementaryNavigationTask::static_schema(),
                               &FadingFilterTask::static_schema()}) {
    ParamSet defaults;
    for (const auto& spec : s->specs()) {
      defaults.emplace(spec.name, spec.default_value);
      EXPECT_FALSE(spec.description.empty()) << spec.name;
    }
    EXPECT_TRUE(s->validate(defaults).empty());
  }
}

}  // namespace
}  // namespace gannet::tasks
