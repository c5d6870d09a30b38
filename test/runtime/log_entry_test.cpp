#include "gannet/runtime/log_entry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;

std::string written(const std::function<void(DetailWriter&)>& fill) {
  LogText<kLogDetailSize> out;
  DetailWriter w(out);
  fill(w);
  w.finish();
  return out.str();
}

TEST(LogText, KeepsShortTextAndCutsLongTextVisibly) {
  LogText<16> t = "fired";
  EXPECT_EQ(t, "fired");
  EXPECT_FALSE(t.truncated());
  t.assign("a_step_id_longer_than_fifteen");
  EXPECT_EQ(t.size(), 15u);
  EXPECT_EQ(t, "a_step_id_lo...");
  EXPECT_TRUE(t.truncated());
  EXPECT_EQ(std::string(t.c_str()), "a_step_id_lo...");
  // The longest step id a plan may have (64 characters) and the names made from it fit.
  const std::string id(64, 's');
  LogEntry e;
  e.step = id;
  e.name = "drain." + id + ".fail_continue";
  EXPECT_FALSE(e.step.truncated());
  EXPECT_FALSE(e.name.truncated());
}

// The details the runner writes must be the text nlohmann::json wrote for them before (the
// stored log and a replay compare them byte for byte).
TEST(DetailWriter, WritesWhatNlohmannDumps) {
  EXPECT_EQ(written([](DetailWriter&) {}), "{}");
  EXPECT_EQ(written([](DetailWriter& w) { w.field("from", "script"); }), json({{"from", "script"}}).dump());
  const std::string awkward = "op \"quoted\" \\ tab\t nl\n \x01 \x7f caf\xc3\xa9 \xe2\x82\xac";
  EXPECT_EQ(written([&](DetailWriter& w) { w.field("from", awkward); }), json({{"from", awkward}}).dump());
  EXPECT_EQ(written([](DetailWriter& w) {
              w.field("a", true), w.field("b", std::int64_t{-42}), w.field("c", std::uint64_t{7}), w.null_field("d");
              w.field("e", std::numeric_limits<double>::quiet_NaN());
            }),
            json({{"a", true}, {"b", -42}, {"c", 7u}, {"d", nullptr}, {"e", std::numeric_limits<double>::quiet_NaN()}}).dump());
  EXPECT_EQ(written([](DetailWriter& w) {
              w.begin_array("contacts");
              for (int i = 0; i < 3; ++i) {
                w.begin_object();
                w.field("id", static_cast<std::uint32_t>(i));
                w.field("n", 0.5 * i);
                w.end_object();
              }
              w.end_array();
            }),
            json({{"contacts", json::array({{{"id", 0u}, {"n", 0.0}}, {{"id", 1u}, {"n", 0.5}}, {{"id", 2u}, {"n", 1.0}}})}}).dump());
}

TEST(DetailWriter, PrintsDoublesAsNlohmannDoes) {
  // What the runner logs (figures rounded to 0.1 or 0.01), edge cases of the notation, and
  // random doubles over the whole range.
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> any(-1e6, 1e6);
  std::uniform_int_distribution<std::uint64_t> bits;
  std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.1, 0.0001, 0.00001, 1e15, 1e16, 123456789012345678.0, 1e-300, 5e-324,
                                std::numeric_limits<double>::max(), 2.5, 100.0, 3.14159, -273.15};
  for (int i = 0; i < 20000; ++i) {
    const double x = any(rng);
    values.push_back(std::round(x * 10) / 10);
    values.push_back(std::round(x * 100) / 100);
    values.push_back(x);
    double y;
    const std::uint64_t b = bits(rng);
    std::memcpy(&y, &b, sizeof y);
    values.push_back(y);
  }
  for (const double v : values) ASSERT_EQ(written([&](DetailWriter& w) { w.field("x", v); }), json({{"x", v}}).dump());
}

TEST(DetailWriter, CutsAnObjectThatDoesNotFitAtItsLastWholeValueAndSaysSo) {
  LogText<kLogDetailSize> out;
  DetailWriter w(out);
  w.begin_array("contacts");
  for (int i = 0; i < 100; ++i) {
    w.begin_object();
    w.field("id", static_cast<std::uint32_t>(i));
    w.field("name", "a vessel with a long name");
    w.end_object();
  }
  w.end_array();
  w.finish();
  EXPECT_TRUE(w.cut());
  EXPECT_TRUE(out.truncated());
  EXPECT_LE(out.size(), kLogDetailSize - 1);
  const json j = json::parse(out.view());  // still one JSON object
  EXPECT_EQ(j.at("truncated"), true);
  EXPECT_GT(j.at("contacts").size(), 10u);
  EXPECT_LT(j.at("contacts").size(), 100u);
  for (std::size_t i = 0; i < j.at("contacts").size(); ++i) EXPECT_EQ(j["contacts"][i]["id"], i);
  // A long string value is dropped whole, not cut.
  const std::string big(3000, 'x');
  const std::string text = written([&](DetailWriter& d) { d.field("from", "me"), d.field("note", big); });
  EXPECT_EQ(text, R"({"from":"me","truncated":true})");
}

TEST(DetailWriter, AllocatesNothing) {
  LogEntry e;
  const test::AllocationCounter counter;
  DetailWriter w(e.detail);
  w.field("from", "an operator with a name longer than a short string");
  w.field("t", 12.5);
  w.finish();
  e.name = "supervisor.geofence.breach.with.a.long.name";
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(e.detail, R"({"from":"an operator with a name longer than a short string","t":12.5})");
}

}  // namespace
}  // namespace gannet::runtime
