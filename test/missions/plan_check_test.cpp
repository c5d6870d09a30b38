#include "gannet/missions/checker.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "gannet/engine/analyser.hpp"
#include "gannet/engine/executor.hpp"
#include "gannet/engine/pnml.hpp"
#include "gannet/missions/json_reader.hpp"
#include "gannet/missions/report_json.hpp"

namespace gannet::missions {
namespace {

using nlohmann::json;

// Test vehicles: a 2 m/s boat; anything else is unknown.
const VehicleLookup kVehicles = [](const std::string& name) -> std::optional<VehicleLimits> {
  if (name == "testboat") return VehicleLimits{2.0, 5.0};
  return std::nullopt;
};

json base_plan() {
  return json::parse(R"({
    "gannet_plan": 1, "name": "t", "vehicle": "testboat",
    "steps": [{"id": "go", "do": "goto", "to": {"n": 100, "e": 0}, "speed_mps": 1.0}]
  })");
}

CheckReport check(const json& plan) { return check_plan(plan.dump(), "plan.json", kVehicles); }

/// Expects exactly one error with `code` at `pointer` (other errors allowed only if listed).
void expect_error(const json& plan, const std::string& code, const std::string& pointer) {
  const CheckReport r = check(plan);
  bool found = false;
  std::string all;
  for (const auto& d : r.errors) {
    all += d.to_string() + "\n";
    found |= d.code == code && d.pointer == pointer;
  }
  EXPECT_TRUE(found) << "expected " << code << " at " << pointer << ", got:\n" << all;
  EXPECT_FALSE(r.valid() && code.rfind("verify.", 0) != 0);
}

TEST(PlanCheck, MinimalPlanIsValidAndVerified) {
  const CheckReport r = check(base_plan());
  EXPECT_TRUE(r.valid());
  EXPECT_TRUE(r.verified());
  EXPECT_EQ(r.exit_code(), 0);
  EXPECT_TRUE(r.errors.empty());
  EXPECT_EQ(r.stats.steps, 1u);
  EXPECT_NEAR(r.stats.length_m, 100.0, 1e-9);
  EXPECT_NEAR(r.stats.duration_s, 100.0, 1e-9);
}

json with_contacts(const json& contacts) {
  json p = base_plan();
  p["contacts"] = contacts;
  return p;
}

json ferry() {
  return json::parse(R"({"name": "ferry", "start": {"n": 0, "e": 900}, "heading_deg": 270, "speed_mps": 2.5, "length_m": 20})");
}

TEST(PlanCheck, ScriptedContactsAreParsedInSiUnits) {
  json c = ferry();
  c["turn_rate_dps"] = -0.5;
  const CheckReport r = check(with_contacts(json::array({c})));
  ASSERT_TRUE(r.valid()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  ASSERT_EQ(r.plan->contacts.size(), 1u);
  const PlanContact& k = r.plan->contacts[0];
  EXPECT_EQ(k.name, "ferry");
  EXPECT_EQ(k.pointer, "/contacts/0");
  EXPECT_NEAR(k.heading_rad, 3 * std::acos(0.0), 1e-12);  // 270°
  EXPECT_NEAR(k.turn_rate_rps, -0.5 * std::acos(-1.0) / 180, 1e-15);
  EXPECT_EQ(k.length_m, 20.0);
  EXPECT_EQ(k.start.ned.east_m, 900.0);
}

/// A plan that intercepts target "t", defined by `target`, among `contacts`.
json intercepting(const json& target, const json& contacts = json::array()) {
  json p = base_plan();
  p["contacts"] = contacts;
  p["targets"] = {{"t", target}};
  p["steps"] = json::array({{{"id", "catch"}, {"do", "intercept"}, {"target", "t"}}});
  return p;
}

TEST(PlanCheck, TargetsBindToContactsByNameOrMmsi) {
  json ship = ferry();
  ship["mmsi"] = 235000001;
  CheckReport r = check(intercepting({{"contact", "FERRY"}}, json::array({ship})));  // names compare as AIS: ignoring case
  ASSERT_TRUE(r.valid()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  const PlanTarget& t = r.plan->targets.at("t");
  EXPECT_EQ(t.source, PlanTarget::Source::ContactName);
  EXPECT_EQ(t.contact, "FERRY");
  ASSERT_TRUE(scripted_contact(*r.plan, t));
  EXPECT_EQ(*scripted_contact(*r.plan, t), 0u);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings[0].to_string();
  // The duration is estimated from the scripted vessel's motion, as for a scripted target.
  json scripted = ferry();
  scripted.erase("name"), scripted.erase("length_m"), scripted.erase("mmsi");
  const CheckReport same = check(intercepting(scripted));
  ASSERT_TRUE(same.valid()) << (same.errors.empty() ? "" : same.errors[0].to_string());
  EXPECT_GT(r.stats.duration_s, 0.0);
  EXPECT_DOUBLE_EQ(r.stats.duration_s, same.stats.duration_s);

  r = check(intercepting({{"mmsi", 235000001}}, json::array({ship})));
  ASSERT_TRUE(r.valid()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  EXPECT_EQ(r.plan->targets.at("t").source, PlanTarget::Source::Mmsi);
  EXPECT_EQ(r.plan->targets.at("t").mmsi, 235000001u);
  EXPECT_TRUE(scripted_contact(*r.plan, r.plan->targets.at("t")));
  EXPECT_EQ(contact_mmsi(*r.plan, 0), 235000001u);
  // Without its own MMSI a scripted vessel transmits a made-up one, which binds too.
  r = check(intercepting({{"mmsi", 990000001}}, json::array({ferry()})));
  ASSERT_TRUE(r.valid());
  EXPECT_TRUE(scripted_contact(*r.plan, r.plan->targets.at("t")));
}

TEST(PlanCheck, ATargetOnlyAisOrTheApiCanReportIsWarnedOf) {
  const CheckReport r = check(intercepting({{"contact", "NOT SCRIPTED"}}));
  ASSERT_TRUE(r.valid()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  EXPECT_TRUE(r.verified());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].code, "target.not_scripted");
  EXPECT_EQ(r.warnings[0].pointer, "/targets/t/contact");
  EXPECT_NE(r.warnings[0].message.find("target.lost"), std::string::npos) << r.warnings[0].message;
}

TEST(PlanCheckErrors, AContactBoundTargetHasOneFormAndAnMmsiNineDigits) {
  expect_error(intercepting({{"contact", "A"}, {"mmsi", 235000001}}), "target.form", "/targets/t");
  expect_error(intercepting({{"contact", "A"}, {"speed_mps", 1.0}}), "target.form", "/targets/t/speed_mps");
  expect_error(intercepting({{"contact", ""}}), "contact.bad_name", "/targets/t/contact");
  expect_error(intercepting({{"contact", 7}}), "plan.type", "/targets/t/contact");
  expect_error(intercepting({{"mmsi", 1234567890}}), "param.range", "/targets/t/mmsi");
  expect_error(intercepting({{"mmsi", 0}}), "param.range", "/targets/t/mmsi");
  expect_error(intercepting({{"mmsi", "235000001"}}), "plan.type", "/targets/t/mmsi");
  expect_error(intercepting({{"mmsi", 2.5e8}}), "plan.type", "/targets/t/mmsi");
  json a = ferry(), b = ferry();
  a["mmsi"] = b["mmsi"] = 235000001;
  b["name"] = "other";
  expect_error(intercepting({{"mmsi", 235000001}}, json::array({a, b})), "contact.duplicate_mmsi", "/contacts/1/mmsi");
}

TEST(PlanCheckErrors, ContactsMustBeAnArrayOfVessels) {
  expect_error(with_contacts(ferry()), "plan.type", "/contacts");
  expect_error(with_contacts(json::array({42})), "plan.type", "/contacts/0");
}

TEST(PlanCheckErrors, ContactFieldsAreRequiredAndRanged) {
  json c = ferry();
  c.erase("length_m");
  expect_error(with_contacts(json::array({c})), "plan.missing_field", "/contacts/0/length_m");
  c = ferry();
  c["speed_mps"] = 31;
  expect_error(with_contacts(json::array({c})), "param.range", "/contacts/0/speed_mps");
  c = ferry();
  c["turn_rate_dps"] = "fast";
  expect_error(with_contacts(json::array({c})), "plan.type", "/contacts/0/turn_rate_dps");
  c = ferry();
  c["colour"] = "red";
  expect_error(with_contacts(json::array({c})), "plan.unknown_field", "/contacts/0/colour");
  c = ferry();
  c.erase("start");
  expect_error(with_contacts(json::array({c})), "plan.missing_field", "/contacts/0/start");
}

TEST(PlanCheckErrors, ContactNamesAreShortAndUnique) {
  json c = ferry();
  c["name"] = "a name much longer than AIS allows";
  expect_error(with_contacts(json::array({c})), "contact.bad_name", "/contacts/0/name");
  expect_error(with_contacts(json::array({ferry(), ferry()})), "contact.duplicate_name", "/contacts/1/name");
}

TEST(PlanCheckErrors, MalformedJsonNamesLineAndColumn) {
  const CheckReport r = check_plan("{\n  \"gannet_plan\": 1,\n  \"name\": \"x\",,\n}", "bad.json", kVehicles);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].code, "plan.json");
  EXPECT_NE(r.errors[0].message.find("line 3, column 15"), std::string::npos) << r.errors[0].message;
  EXPECT_EQ(r.exit_code(), 2);
}

TEST(PlanCheckErrors, NumberTooLargeIsAJsonErrorNotACrash) {
  // Found by fuzz/plan_fuzz.cpp: nlohmann::json reports this as out_of_range, not parse_error.
  const CheckReport r = check_plan("3E3333333333333333333333333", "big.json", kVehicles);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].code, "plan.json");
  EXPECT_NE(r.errors[0].message.find("number overflow"), std::string::npos) << r.errors[0].message;
}

TEST(JsonReader, AcceptsTheDepthLimitAndRefusesOneLevelMoreWithLineAndColumn) {
  const std::string ok = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  const JsonDocument a = read_json(ok, "ok.json");
  EXPECT_TRUE(a.ok());
  const std::string deep = "\n  " + std::string(kMaxJsonDepth + 1, '[') + std::string(kMaxJsonDepth + 1, ']');
  const JsonDocument b = read_json(deep, "deep.json");
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error->code, "plan.json");
  EXPECT_EQ(b.error->source, "deep.json");
  // The 65th bracket: line 2, after two spaces and 64 brackets.
  EXPECT_NE(b.error->message.find("line 2, column 67"), std::string::npos) << b.error->message;
  EXPECT_NE(b.error->message.find("nested deeper than the limit of 64"), std::string::npos) << b.error->message;
}

TEST(JsonReader, BracketsInsideStringsDoNotCount) {
  const std::string text = R"({"name": ")" + std::string(200, '[') + R"(\"]", "x": [[1]]})";
  const JsonDocument d = read_json(text, "s.json");
  ASSERT_TRUE(d.ok()) << d.error->message;
  EXPECT_EQ(d.value["x"][0][0], 1);
}

TEST(PlanCheckErrors, DeeplyNestedJsonIsAnErrorNotACrash) {
  // 200 kB of nested brackets: once a stack overflow on the command-line path.
  for (const char* open : {"[", "{\"a\":"}) {
    std::string text;
    while (text.size() < 200'000) text += open;
    const CheckReport r = check_plan(text, "nested.json", kVehicles);
    EXPECT_FALSE(r.valid());
    EXPECT_EQ(r.exit_code(), 2);
    ASSERT_EQ(r.errors.size(), 1u);
    EXPECT_EQ(r.errors[0].code, "plan.json");
    EXPECT_EQ(r.errors[0].source, "nested.json");
    EXPECT_NE(r.errors[0].message.find("nested deeper than the limit of 64"), std::string::npos) << r.errors[0].message;
  }
}

TEST(PlanCheckErrors, MissingTopLevelFields) {
  expect_error(json::object(), "plan.missing_field", "/gannet_plan");
  expect_error(json::object(), "plan.missing_field", "/steps");
  json p = base_plan();
  p.erase("vehicle");
  expect_error(p, "plan.missing_field", "/vehicle");
}

TEST(PlanCheckErrors, UnsupportedVersion) {
  json p = base_plan();
  p["gannet_plan"] = 2;
  expect_error(p, "plan.version", "/gannet_plan");
}

TEST(PlanCheckErrors, UnknownFields) {
  json p = base_plan();
  p["colour"] = "red";
  p["steps"][0]["sped_mps"] = 1.0;
  const CheckReport r = check(p);
  ASSERT_EQ(r.errors.size(), 2u);
  EXPECT_EQ(r.errors[0].code, "plan.unknown_field");
  EXPECT_EQ(r.errors[0].pointer, "/colour");
  EXPECT_EQ(r.errors[1].pointer, "/steps/0/sped_mps");
  EXPECT_NE(r.errors[1].message.find("speed_mps"), std::string::npos);  // lists what is expected
}

TEST(PlanCheckErrors, UnknownVehicle) {
  json p = base_plan();
  p["vehicle"] = "titanic";
  expect_error(p, "plan.unknown_vehicle", "/vehicle");
}

TEST(PlanCheckErrors, NoSteps) {
  json p = base_plan();
  p["steps"] = json::array();
  expect_error(p, "plan.no_steps", "/steps");
}

TEST(PlanCheckErrors, WrongTypes) {
  json p = base_plan();
  p["steps"][0]["speed_mps"] = "fast";
  expect_error(p, "plan.type", "/steps/0/speed_mps");
  p = base_plan();
  p["steps"][0]["to"] = 5;
  expect_error(p, "plan.type", "/steps/0/to");
}

TEST(PlanCheckErrors, MissingParameter) {
  json p = base_plan();
  p["steps"][0].erase("to");
  expect_error(p, "plan.missing_field", "/steps/0/to");
}

TEST(PlanCheckErrors, ParameterOutOfRange) {
  json p = base_plan();
  p["steps"][0]["radius_m"] = -3;
  expect_error(p, "param.range", "/steps/0/radius_m");
  p = base_plan();
  p["steps"][0]["speed_mps"] = 0;  // speeds are > 0
  expect_error(p, "param.range", "/steps/0/speed_mps");
}

TEST(PlanCheckErrors, BadChoice) {
  json p = base_plan();
  p["targets"] = {{"ship", {{"start", {{"n", 0}, {"e", 0}}}}}};
  p["steps"][0] = {{"id", "d"}, {"do", "dock"}, {"target", "ship"}, {"side", "bow"}};
  expect_error(p, "param.choice", "/steps/0/side");
}

TEST(PlanCheckErrors, UnknownPrimitive) {
  json p = base_plan();
  p["steps"][0]["do"] = "fly";
  expect_error(p, "step.unknown_kind", "/steps/0/do");
}

TEST(PlanCheckErrors, StepNeedsExactlyOneForm) {
  json p = base_plan();
  p["steps"][0]["repeat"] = 2;
  expect_error(p, "step.form", "/steps/0");
}

TEST(PlanCheckErrors, DuplicateAndBadIds) {
  json p = base_plan();
  p["steps"].push_back(p["steps"][0]);
  const CheckReport r = check(p);
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].code, "step.duplicate_id");
  EXPECT_EQ(r.errors[0].pointer, "/steps/1/id");
  EXPECT_NE(r.errors[0].message.find("/steps/0"), std::string::npos);
  p = base_plan();
  p["steps"][0]["id"] = "two words";
  expect_error(p, "step.bad_id", "/steps/0/id");
}

TEST(PlanCheckErrors, BadOnFail) {
  json p = base_plan();
  p["steps"][0]["on_fail"] = "retry:0";
  expect_error(p, "step.bad_on_fail", "/steps/0/on_fail");
}

TEST(PlanCheckErrors, UnknownTarget) {
  json p = base_plan();
  p["steps"][0] = {{"id", "i"}, {"do", "intercept"}, {"target", "ghost"}};
  expect_error(p, "step.unknown_target", "/steps/0/target");
}

TEST(PlanCheckErrors, SignalWaitedForButNeverRaised) {
  json p = base_plan();
  p["steps"].push_back({{"id", "w"}, {"do", "wait_signal"}, {"name", "ready"}});
  expect_error(p, "signal.never_raised", "/steps/1/name");
}

TEST(PlanCheckWarnings, SignalRaisedButNeverWaitedFor) {
  json p = base_plan();
  p["steps"].push_back({{"id", "s"}, {"do", "signal"}, {"name", "ready"}});
  const CheckReport r = check(p);
  EXPECT_TRUE(r.valid());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].code, "signal.unused");
}

TEST(PlanCheckErrors, PointOutsideGeofence) {
  json p = base_plan();
  p["limits"] = {{"geofence", json::array({{{"n", -10}, {"e", -10}}, {{"n", -10}, {"e", 10}}, {{"n", 50}, {"e", 10}}, {{"n", 50}, {"e", -10}}})}};
  expect_error(p, "point.outside_geofence", "/steps/0/to");
}

TEST(PlanCheckErrors, LatLonNeedsOrigin) {
  json p = base_plan();
  p["steps"][0]["to"] = {{"lat", 38.5}, {"lon", -28.6}};
  expect_error(p, "point.needs_origin", "/steps/0/to");
}

TEST(PlanCheck, LatLonPointsArePlacedAboutTheOrigin) {
  json p = base_plan();
  p["origin"] = {{"lat", 38.53}, {"lon", -28.63}};
  // 0.001 deg of latitude north of the origin is about 111 m (WGS-84 at 38.5 deg: 111.0 km/deg).
  p["steps"][0]["to"] = {{"lat", 38.531}, {"lon", -28.63}};
  const CheckReport r = check(p);
  ASSERT_TRUE(r.valid());
  EXPECT_NEAR(r.stats.length_m, 111.0, 0.5);
}

TEST(PlanCheckErrors, SpeedAboveVehicleAndPlanLimits) {
  json p = base_plan();
  p["steps"][0]["speed_mps"] = 3.0;
  expect_error(p, "speed.above_vehicle_max", "/steps/0/speed_mps");
  p = base_plan();
  p["limits"] = {{"max_speed_mps", 0.5}};
  expect_error(p, "speed.above_limit", "/steps/0/speed_mps");
}

TEST(PlanCheckErrors, DegenerateSurveyArea) {
  json p = base_plan();
  p["steps"][0] = {{"id", "s"}, {"do", "survey_grid"}, {"spacing_m", 10}, {"speed_mps", 1},
                   {"area", json::array({{{"n", 0}, {"e", 0}}, {{"n", 100}, {"e", 0}}, {{"n", 200}, {"e", 0}}})}};
  expect_error(p, "survey.degenerate_area", "/steps/0/area");
}

TEST(PlanCheckErrors, SurveyTurnsOutsideGeofence) {
  // The area fills the geofence exactly: the turns at the transect ends must leave it.
  json p = base_plan();
  const json square = json::array({{{"n", 0}, {"e", 0}}, {{"n", 0}, {"e", 200}}, {{"n", 200}, {"e", 200}}, {{"n", 200}, {"e", 0}}});
  p["limits"] = {{"geofence", square}};
  p["steps"][0] = {{"id", "s"}, {"do", "survey_grid"}, {"spacing_m", 20}, {"speed_mps", 1}, {"area", square}};
  expect_error(p, "survey.outside_geofence", "/steps/0/area");
}

TEST(PlanCheckErrors, TooFewPoints) {
  json p = base_plan();
  p["steps"][0] = {{"id", "f"}, {"do", "follow_path"}, {"speed_mps", 1}, {"path", json::array({{{"n", 0}, {"e", 0}}})}};
  expect_error(p, "param.too_few_points", "/steps/0/path");
}

TEST(PlanCheckErrors, PlanTooLongForMaxDuration) {
  json p = base_plan();
  p["limits"] = {{"max_duration_s", 50}};  // 100 m at 1 m/s needs 100 s
  expect_error(p, "plan.too_long", "/limits/max_duration_s");
}

TEST(PlanCheckErrors, ParallelAndRepeatStructure) {
  json p = base_plan();
  p["steps"][0] = {{"id", "p"}, {"parallel", json::array({json::array({{{"id", "a"}, {"do", "wait"}, {"duration_s", 1}}})})}};
  expect_error(p, "step.parallel_branches", "/steps/0/parallel");
  p["steps"][0] = {{"id", "r"}, {"repeat", 0}, {"steps", json::array({{{"id", "a"}, {"do", "wait"}, {"duration_s", 1}}})}};
  expect_error(p, "step.bad_repeat", "/steps/0/repeat");
}

TEST(PlanCheck, ReportsEveryProblemAtOnce) {
  json p = base_plan();
  p["colour"] = "red";
  p["steps"][0]["speed_mps"] = -1;
  p["steps"].push_back({{"id", "go"}, {"do", "wait"}, {"duration_s", 1}});
  const CheckReport r = check(p);
  EXPECT_EQ(r.errors.size(), 3u);
}

// The steps whose `done` ends the mission (a path step that comes to rest at its end, issue 12
// item 5) are read from the net: the last motion step of the mission and of on_abort, with
// only a signal after it; not the last of a repeat's body (it may iterate), not a signal.
TEST(PlanCompile, StepsWhoseDoneEndsTheMissionAreFoundInTheNet) {
  const json p = json::parse(R"({"gannet_plan": 1, "name": "x", "vehicle": "testboat",
    "steps": [{"id": "a", "do": "goto", "to": {"n": 100, "e": 0}, "speed_mps": 1},
              {"id": "r", "repeat": 2, "steps": [{"id": "b", "do": "goto", "to": {"n": 0, "e": 0}, "speed_mps": 1}]},
              {"id": "c", "do": "goto", "to": {"n": 50, "e": 0}, "speed_mps": 1, "on_fail": "retry:1"},
              {"id": "s", "do": "signal", "name": "over"}],
    "on_abort": [{"id": "home", "do": "goto", "to": {"n": 0, "e": 0}, "speed_mps": 1}]})");
  const CheckReport r = check(p);
  ASSERT_TRUE(r.valid()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  ASSERT_TRUE(r.mission);
  const std::map<std::string, bool> expected{{"a", false}, {"r", false}, {"b", false}, {"c", true}, {"s", false}, {"home", true}};
  ASSERT_EQ(r.mission->steps.size(), expected.size());
  for (std::size_t i = 0; i < r.mission->steps.size(); ++i)
    EXPECT_EQ(step_ends_mission(*r.mission, i), expected.at(r.mission->steps[i].id)) << r.mission->steps[i].id;
  EXPECT_FALSE(step_ends_mission(*r.mission, r.mission->steps.size()));
}

// --- verification ------------------------------------------------------------------------------

TEST(PlanVerification, CrossedSignalsDeadlockIsExplainedInPlanTerms) {
  const json p = json::parse(R"({"gannet_plan": 1, "name": "x", "vehicle": "testboat",
    "steps": [{"id": "p", "parallel": [
      [{"id": "a1", "do": "wait_signal", "name": "s1"}, {"id": "a2", "do": "signal", "name": "s2"}],
      [{"id": "b1", "do": "wait_signal", "name": "s2"}, {"id": "b2", "do": "signal", "name": "s1"}]]}]})");
  const CheckReport r = check(p);
  EXPECT_TRUE(r.valid());
  EXPECT_FALSE(r.verified());
  EXPECT_EQ(r.exit_code(), 3);
  EXPECT_EQ(r.verification.deadlock_free, false);
  EXPECT_EQ(r.verification.can_complete, false);
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].code, "verify.deadlock");
  const std::string& m = r.errors[0].message;
  EXPECT_NE(m.find("step `a1` waits for signal `s1`, which only step `b2` raises, after `b1`"), std::string::npos) << m;
  EXPECT_NE(m.find("step `b1` waits for signal `s2`, which only step `a2` raises, after `a1`"), std::string::npos) << m;
  EXPECT_EQ(r.verification.deadlock_trace, (std::vector<std::string>{"mission.start", "p.fork"}));
  // a1 and b1 are reached (and block); what comes after them never starts.
  ASSERT_TRUE(r.verification.dead_steps.has_value());
  EXPECT_EQ(*r.verification.dead_steps, (std::vector<std::string>{"a2", "b2"}));
}

TEST(PlanVerification, SignalsInTheRightOrderVerify) {
  const json p = json::parse(R"({"gannet_plan": 1, "name": "x", "vehicle": "testboat",
    "steps": [{"id": "p", "parallel": [
      [{"id": "a1", "do": "signal", "name": "s1"}, {"id": "a2", "do": "wait_signal", "name": "s2"}],
      [{"id": "b1", "do": "wait_signal", "name": "s1"}, {"id": "b2", "do": "signal", "name": "s2"}]]}]})");
  const CheckReport r = check(p);
  EXPECT_TRUE(r.verified()) << (r.errors.empty() ? "" : r.errors[0].to_string());
}

TEST(PlanVerification, AbortSequenceThatCanHangIsCaught) {
  // on_abort waits for a signal only the main mission raises: once aborted it may never finish.
  json p = base_plan();
  p["steps"].push_back({{"id", "s"}, {"do", "signal"}, {"name", "cleared"}});
  p["on_abort"] = json::array({{{"id", "w"}, {"do", "wait_signal"}, {"name", "cleared"}}});
  const CheckReport r = check(p);
  EXPECT_TRUE(r.valid());
  EXPECT_EQ(r.verification.can_always_finish, false);
  EXPECT_FALSE(r.verified());
  bool found = false;
  for (const auto& d : r.errors) found |= d.code == "verify.cannot_finish";
  EXPECT_TRUE(found);
}

TEST(PlanVerification, SequentialStateSpaceGrowsLinearly) {
  auto states = [](int n) {
    json p = base_plan();
    p["steps"] = json::array();
    for (int i = 0; i < n; ++i) p["steps"].push_back({{"id", "w" + std::to_string(i)}, {"do", "wait"}, {"duration_s", 1}});
    return check(p).verification.states;
  };
  const auto s10 = states(10), s20 = states(20), s40 = states(40);
  EXPECT_EQ(s40 - s20, 2 * (s20 - s10));  // exactly linear in the number of steps
}

json sequential_gotos(int n) {
  json p = base_plan();
  p["steps"] = json::array();
  for (int i = 0; i < n; ++i)
    p["steps"].push_back({{"id", "g" + std::to_string(i)},
                          {"do", "goto"},
                          {"to", {{"n", 10 * (i % 50)}, {"e", 10 * (i / 50 % 50)}}},
                          {"speed_mps", 1.0}});
  return p;
}

TEST(PlanVerification, TwentyThousandSequentialStepsAreVerifiedNotRefused) {
  // An imported 20,000-waypoint plan: the actuator invariant is a known vector checked
  // against the incidence matrix, so size alone never fails it.
  const CheckReport r = check(sequential_gotos(20'000));
  ASSERT_TRUE(r.valid());
  EXPECT_TRUE(r.verified()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  EXPECT_TRUE(r.verification.single_actuator_owner);
  EXPECT_TRUE(r.verification.complete);
  EXPECT_EQ(r.verification.method, "compositional");
  ASSERT_TRUE(r.verification.dead_steps.has_value());
  EXPECT_TRUE(r.verification.dead_steps->empty());
}

// B branches of 20 steps, each raising a signal the next one waits for mid-branch (the
// shape of bench/plan_bench.cpp's 8 x 20 plan).
nlohmann::json chained_branches(int branches) {
  nlohmann::json par = nlohmann::json::array();
  for (int b = 0; b < branches; ++b) {
    nlohmann::json br = nlohmann::json::array();
    for (int k = 0; k < 20; ++k) {
      const std::string id = "b" + std::to_string(b) + "s" + std::to_string(k);
      if (k == 10 && b > 0) br.push_back({{"id", id}, {"do", "wait_signal"}, {"name", "go" + std::to_string(b - 1)}});
      else if (k == 9 && b < branches - 1) br.push_back({{"id", id}, {"do", "signal"}, {"name", "go" + std::to_string(b)}});
      else if (k % 3 == 0) br.push_back({{"id", id}, {"do", "goto"}, {"to", {{"n", 10.0 * b}, {"e", 10.0 * k}}}, {"speed_mps", 1.0}});
      else br.push_back({{"id", id}, {"do", "wait"}, {"duration_s", 10}});
    }
    par.push_back(br);
  }
  return {{"gannet_plan", 1}, {"name", "parallel"}, {"vehicle", "testboat"},
          {"steps", nlohmann::json::array({{{"id", "p"}, {"parallel", par}}})}};
}

TEST(PlanVerification, ReducedVerifiesWideParallelPlansOnTheFullNetLinearly) {
  CheckOptions re;
  re.method = CheckOptions::Method::Reduced;
  std::uint64_t previous = 0;
  for (int branches : {2, 4, 8, 16}) {
    const CheckReport r = check_plan(chained_branches(branches).dump(), "wide.json", kVehicles, re);
    ASSERT_TRUE(r.valid());
    EXPECT_TRUE(r.verified()) << branches << ": " << (r.errors.empty() ? "" : r.errors[0].to_string());
    EXPECT_EQ(r.verification.method, "reduced");
    // Linear in the branches (measured: 38 markings per branch and the abort phase's few).
    EXPECT_LT(r.verification.states, 45u * static_cast<std::uint64_t>(branches)) << branches;
    EXPECT_GT(r.verification.states, previous);
    previous = r.verification.states;
    std::vector<std::string> names;
    for (const ArgumentCheck& c : r.verification.checks) {
      names.push_back(c.name);
      EXPECT_TRUE(c.holds) << c.name << ": " << c.detail;
    }
    EXPECT_NE(std::find(names.begin(), names.end(), "failure_exits"), names.end());
    EXPECT_NE(std::find(names.begin(), names.end(), "steps_as_instantiated"), names.end());
  }
  // Auto takes the same route once the exhaustive budget is spent; the skeleton of 16 chained
  // branches is beyond a budget the reduced method does not come near.
  const CheckReport a = check_plan(chained_branches(16).dump(), "wide.json", kVehicles);
  EXPECT_TRUE(a.verified());
  EXPECT_EQ(a.verification.method, "reduced");
  CheckOptions co;
  co.method = CheckOptions::Method::Compositional;
  co.max_states = 100'000;
  const CheckReport c = check_plan(chained_branches(16).dump(), "wide.json", kVehicles, co);
  EXPECT_FALSE(c.verification.complete);
}

TEST(PlanVerification, ReducedFindsADeadlockAcrossBranchesInPlanTerms) {
  // Each branch waits for the signal the other raises after its wait, with motion steps in
  // between competing for the actuators.
  const nlohmann::json plan = {
      {"gannet_plan", 1}, {"name", "crossed"}, {"vehicle", "testboat"},
      {"steps", nlohmann::json::array({{{"id", "p"}, {"parallel", nlohmann::json::array({
          nlohmann::json::array({{{"id", "a0"}, {"do", "goto"}, {"to", {{"n", 5}, {"e", 0}}}, {"speed_mps", 1}},
                                 {{"id", "a1"}, {"do", "wait_signal"}, {"name", "s1"}},
                                 {{"id", "a2"}, {"do", "signal"}, {"name", "s2"}}}),
          nlohmann::json::array({{{"id", "b0"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 5}}}, {"speed_mps", 1}},
                                 {{"id", "b1"}, {"do", "wait_signal"}, {"name", "s2"}},
                                 {{"id", "b2"}, {"do", "signal"}, {"name", "s1"}}})})}}})}};
  CheckOptions re;
  re.method = CheckOptions::Method::Reduced;
  const CheckReport r = check_plan(plan.dump(), "crossed.json", kVehicles, re);
  ASSERT_TRUE(r.valid());
  EXPECT_FALSE(r.verified());
  EXPECT_EQ(r.verification.deadlock_free, std::optional<bool>(false));
  EXPECT_EQ(r.verification.can_complete, std::optional<bool>(false));
  // The abort phase still ends: aborting is always possible.
  EXPECT_EQ(r.verification.abort_always_reachable, std::optional<bool>(true));
  EXPECT_EQ(r.verification.can_always_finish, std::optional<bool>(true));
  EXPECT_EQ(r.verification.dead_steps, std::nullopt);  // unseen main steps when it cannot complete
  bool explained = false;
  for (const auto& e : r.errors)
    if (e.code == "verify.deadlock")
      explained = e.message.find("step `a1` waits for signal `s1`, which only step `b2` raises, after `b1`") != std::string::npos;
  EXPECT_TRUE(explained) << (r.errors.empty() ? "" : r.errors[0].to_string());
  EXPECT_FALSE(r.verification.deadlock_trace.empty());
}

TEST(PlanVerification, AutoMethodStaysExhaustiveForShortSequentialPlans) {
  const CheckReport r = check(sequential_gotos(50));
  EXPECT_TRUE(r.verified());
  EXPECT_EQ(r.verification.method, "exhaustive");
}

TEST(PlanVerification, IncompleteExplorationReportsUnknownVerdictsNotFalseOrTrue) {
  // Four branches of waits, exhaustive with a budget far below the state space.
  json p = base_plan();
  json par = json::array();
  for (int b = 0; b < 4; ++b) {
    json br = json::array();
    for (int k = 0; k < 4; ++k)
      br.push_back({{"id", "w" + std::to_string(b) + "_" + std::to_string(k)}, {"do", "wait"}, {"duration_s", 1}});
    par.push_back(br);
  }
  p["steps"] = json::array({{{"id", "p"}, {"parallel", par}}});
  CheckOptions o;
  o.method = CheckOptions::Method::Exhaustive;
  o.max_states = 100;
  const CheckReport r = check_plan(p.dump(), "plan.json", kVehicles, o);
  ASSERT_TRUE(r.valid());
  const Verification& v = r.verification;
  EXPECT_FALSE(v.complete);
  EXPECT_FALSE(r.verified());
  EXPECT_EQ(r.exit_code(), 3);
  EXPECT_EQ(v.bounded, std::nullopt);
  EXPECT_EQ(v.one_safe, std::nullopt);
  EXPECT_EQ(v.deadlock_free, std::nullopt);
  EXPECT_EQ(v.can_always_finish, std::nullopt);
  EXPECT_EQ(v.abort_always_reachable, std::nullopt);
  EXPECT_EQ(v.dead_steps, std::nullopt);
  EXPECT_TRUE(v.single_actuator_owner);  // structural: known without the state space
  bool too_large = false;
  for (const auto& d : r.errors) too_large |= d.code == "verify.state_space_too_large";
  EXPECT_TRUE(too_large);
  const json j = check_report_json(r)["verification"];
  for (const char* k : {"bounded", "one_safe", "deadlock_free", "can_always_finish", "abort_always_reachable", "dead_steps"})
    EXPECT_TRUE(j.at(k).is_null()) << k;
  EXPECT_EQ(j.at("complete"), false);
  EXPECT_EQ(j.at("passed"), false);
}

TEST(PlanVerification, CompositionalFindsDeadStepsInOnAbort) {
  // on_abort waits for a signal nobody raises before its second step: that step is dead,
  // by both methods.
  json p = base_plan();
  p["steps"].push_back({{"id", "s"}, {"do", "signal"}, {"name", "x"}});
  p["steps"].push_back({{"id", "w"}, {"do", "wait_signal"}, {"name", "x"}});
  p["on_abort"] = json::array({{{"id", "hold"}, {"do", "wait_signal"}, {"name", "never"}},
                               {{"id", "after"}, {"do", "wait"}, {"duration_s", 1}}});
  p["steps"].push_back({{"id", "n"}, {"do", "signal"}, {"name", "never"}});
  for (auto method : {CheckOptions::Method::Exhaustive, CheckOptions::Method::Compositional}) {
    CheckOptions o;
    o.method = method;
    const CheckReport r = check_plan(p.dump(), "plan.json", kVehicles, o);
    ASSERT_TRUE(r.valid());
    ASSERT_TRUE(r.verification.dead_steps.has_value());
    EXPECT_EQ(*r.verification.dead_steps, (std::vector<std::string>{"after"})) << r.verification.method;
  }
}

TEST(PlanVerification, OneMotionStepOwnsTheActuatorsInParallelBranches) {
  const json p = json::parse(R"({"gannet_plan": 1, "name": "x", "vehicle": "testboat",
    "steps": [{"id": "p", "parallel": [
      [{"id": "a", "do": "goto", "to": {"n": 10, "e": 0}, "speed_mps": 1}],
      [{"id": "b", "do": "goto", "to": {"n": 0, "e": 10}, "speed_mps": 1}]]}]})");
  const CheckReport r = check(p);
  ASSERT_TRUE(r.verified());
  EXPECT_TRUE(r.verification.single_actuator_owner);
  // And really: no reachable marking has both running.
  const auto& m = *r.mission;
  const auto ra = *m.step_by_id("a")->running, rb = *m.step_by_id("b")->running;
  engine::AnalysisOptions o;
  o.queries.push_back({"never_both", [&](std::span<const engine::Tokens> mk) { return mk[ra] > 0 && mk[rb] > 0; },
                       [](std::span<const engine::Tokens>) { return false; }});
  EXPECT_EQ(engine::analyse(m.net, o).queries[0].violations, 0u);
}

TEST(PlanVerification, CompiledNetRunsOnTheExecutor) {
  // Drive the compiled mission with the events the runtime would raise.
  json p = base_plan();
  p["steps"].push_back({{"id", "pause_here"}, {"do", "wait"}, {"duration_s", 5}, {"on_fail", "retry:1"}});
  const CheckReport r = check(p);
  ASSERT_TRUE(r.verified());
  const engine::Net& net = r.mission->net;
  engine::Executor ex(net);
  auto post = [&](const char* e) {
    ASSERT_TRUE(ex.post(*net.find_label(e))) << e;
    ex.step();
  };
  post("start");
  EXPECT_EQ(ex.tokens(*r.mission->step_by_id("go")->running), 1u);
  post("go.done");
  post("pause_here.failed");  // retried once
  EXPECT_EQ(ex.tokens(*r.mission->step_by_id("pause_here")->running), 1u);
  post("pause");
  post("pause_here.done");
  post("resume");
  EXPECT_EQ(ex.tokens(r.mission->places.completed), 1u);
  EXPECT_EQ(ex.tokens(r.mission->places.actuators), 1u);
}

TEST(PlanVerification, AbortPreemptsAndRunsOnAbort) {
  json p = base_plan();
  p["on_abort"] = json::array({{{"id", "hold"}, {"do", "station_keep"}, {"at", {{"n", 0}, {"e", 0}}}, {"duration_s", 10}}});
  const CheckReport r = check(p);
  ASSERT_TRUE(r.verified());
  const engine::Net& net = r.mission->net;
  engine::Executor ex(net);
  ex.post(*net.find_label("start"));
  ex.step();
  ex.post(*net.find_label("geofence.breach"));
  ex.step();
  EXPECT_EQ(ex.tokens(*r.mission->step_by_id("go")->running), 0u);
  EXPECT_EQ(ex.tokens(*r.mission->step_by_id("hold")->running), 1u);
  ex.post(*net.find_label("abort"));  // idempotent: already aborting
  ex.step();
  ex.post(*net.find_label("hold.done"));
  ex.step();
  EXPECT_EQ(ex.tokens(r.mission->places.aborted), 1u);
}

TEST(PlanExamples, EveryExampleRoundTripsThroughPnml) {
  // compile -> PNML -> read back: the same net, the same state space.
  const auto dir = std::filesystem::path(GANNET_SOURCE_DIR) / "missions" / "examples";
  const VehicleLookup any = [](const std::string&) { return std::optional<VehicleLimits>(VehicleLimits{2.6, 7.0}); };
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    std::stringstream ss;
    ss << in.rdbuf();
    const CheckReport r = check_plan(ss.str(), e.path().string(), any);
    ASSERT_TRUE(r.mission) << e.path();
    std::ostringstream pnml;
    engine::write_pnml(r.mission->net, pnml);
    const engine::Net back = engine::read_pnml_string(pnml.str(), e.path().string());
    ASSERT_EQ(back.place_count(), r.mission->net.place_count());
    ASSERT_EQ(back.transition_count(), r.mission->net.transition_count());
    for (engine::TransitionId t = 0; t < back.transition_count(); ++t) {
      const auto& a = r.mission->net.transition(t);
      const auto& b = back.transition(t);
      EXPECT_EQ(a.id, b.id);
      EXPECT_EQ(a.priority, b.priority);
      EXPECT_EQ(a.inputs, b.inputs);
      EXPECT_EQ(a.outputs, b.outputs);
      EXPECT_EQ(a.reads, b.reads);
      EXPECT_EQ(a.inhibitors, b.inhibitors);
    }
    EXPECT_EQ(engine::analyse(back).states, engine::analyse(r.mission->net).states) << e.path();
  }
}

// Energy (math/energy.hpp): with a battery the checker estimates what the plan draws, and at
// each step's end whether the way home still leaves the reserve; the first step where it does
// not is reported with its pointer.
TEST(PlanCheck, EnergyInsufficientNamesTheStepWhereTheBatteryRunsOut) {
  math::BatterySpec battery;
  battery.hotel_w = 80;
  battery.reserve_fraction = 0.1;
  math::HullCoefficients hull;  // Morvarid's surge damping (REFERENCE.md §2.1)
  hull.m11_kg = 735, hull.du = 73.5, hull.du2 = 14.7, hull.du3 = 7.35;
  const double top = 3.8;
  json plan = json::parse(R"({"gannet_plan": 1, "name": "far", "vehicle": "batteryboat", "steps": [
      {"id": "a", "do": "goto", "to": {"n": 1000, "e": 0}, "speed_mps": 1.2},
      {"id": "b", "do": "goto", "to": {"n": 2000, "e": 0}, "speed_mps": 1.2},
      {"id": "c", "do": "goto", "to": {"n": 3000, "e": 0}, "speed_mps": 1.2}]})");
  // What the plan has drawn by the end of b and c, plus the way home from there.
  auto drawn = [&](double metres) { return math::cruise_power_w(battery, hull, 1.2) * metres / 1.2; };
  auto home = [&](double metres) { return math::cheapest_transit(battery, hull, top, metres).energy_j; };
  const double need_b = drawn(2000) + home(2000), need_c = drawn(3000) + home(3000);
  battery.capacity_j = 0.5 * (need_b + need_c) / 0.9;  // enough for b, not for c
  auto lookup = [&](const std::string&) -> std::optional<VehicleLimits> {
    VehicleLimits v{top, 5.0};
    v.battery = battery;
    v.hull = hull;
    return v;
  };
  CheckReport r = check_plan(plan.dump(), "far.json", lookup);
  ASSERT_EQ(r.errors.size(), 1u) << r.errors[0].to_string();
  EXPECT_EQ(r.errors[0].code, "energy.insufficient");
  EXPECT_EQ(r.errors[0].pointer, "/steps/2");
  EXPECT_NE(r.errors[0].message.find("\"c\""), std::string::npos) << r.errors[0].message;
  EXPECT_EQ(r.exit_code(), 2);
  EXPECT_NEAR(r.stats.energy_wh, drawn(3000) / math::kJoulesPerWattHour, 1.0);
  EXPECT_NEAR(r.stats.battery_wh, battery.capacity_j / math::kJoulesPerWattHour, 1e-9);
  // A home at the far end: the way home is short and the same plan flies.
  plan["home"] = {{"n", 3000}, {"e", 0}};
  r = check_plan(plan.dump(), "far.json", lookup);
  EXPECT_TRUE(r.errors.empty()) << r.errors[0].to_string();
  // A way home flown faster than the most economical speed needs more: refused earlier.
  plan.erase("home");
  plan["limits"] = {{"return_speed_mps", 3.0}};
  r = check_plan(plan.dump(), "far.json", lookup);
  ASSERT_FALSE(r.errors.empty());
  const double usable = 0.9 * battery.capacity_j;
  const double fast_a = drawn(1000) + math::transit_at(battery, hull, 3.0, 1000).energy_j;
  const double fast_b = drawn(2000) + math::transit_at(battery, hull, 3.0, 2000).energy_j;
  ASSERT_GT(fast_b, usable);
  EXPECT_EQ(r.errors[0].pointer, fast_a > usable ? "/steps/0" : "/steps/1");
  // No battery in the vehicle file: no estimate, no error.
  EXPECT_LT(check(base_plan()).stats.energy_wh, 0);
}

TEST(PlanExamples, EveryShippedExampleIsValidAndVerified) {
  const auto dir = std::filesystem::path(GANNET_SOURCE_DIR) / "missions" / "examples";
  // The shipped examples name built-in vehicles; give them plausible limits here.
  const VehicleLookup any = [](const std::string&) { return std::optional<VehicleLimits>(VehicleLimits{2.6, 7.0}); };
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    std::stringstream ss;
    ss << in.rdbuf();
    const CheckReport r = check_plan(ss.str(), e.path().string(), any);
    EXPECT_TRUE(r.verified()) << e.path() << ": " << (r.errors.empty() ? "" : r.errors[0].to_string());
    ++n;
  }
  EXPECT_GE(n, 4u);
}

}  // namespace
}  // namespace gannet::missions

namespace gannet::missions {
namespace {

// A random plan: parallel branches of waits, gotos, signals and waits for signals, some in
// repeats, with random failure routing.
nlohmann::json random_plan(std::uint32_t seed) {
  std::mt19937 rng(seed);
  auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
  const int branches = 2 + pick(2);
  const int signals = 1 + pick(3);
  nlohmann::json par = nlohmann::json::array();
  int id = 0;
  for (int b = 0; b < branches; ++b) {
    nlohmann::json br = nlohmann::json::array();
    const int n = 2 + pick(4);
    for (int k = 0; k < n; ++k) {
      const std::string sid = "s" + std::to_string(id++);
      const std::string sig = "sig" + std::to_string(pick(signals));
      switch (pick(5)) {
        case 0: br.push_back({{"id", sid}, {"do", "signal"}, {"name", sig}}); break;
        case 1: br.push_back({{"id", sid}, {"do", "wait_signal"}, {"name", sig}}); break;
        case 2: br.push_back({{"id", sid}, {"do", "goto"}, {"to", {{"n", 10}, {"e", 0}}}, {"speed_mps", 1}}); break;
        case 3:
          br.push_back({{"id", sid},
                        {"repeat", 2},
                        {"steps", nlohmann::json::array({{{"id", sid + "w"}, {"do", "wait"}, {"duration_s", 1}, {"on_fail", "continue"}}})}});
          break;
        default: br.push_back({{"id", sid}, {"do", "wait"}, {"duration_s", 1}, {"on_fail", pick(2) ? "retry:1" : "abort"}}); break;
      }
    }
    par.push_back(br);
  }
  nlohmann::json plan = {{"gannet_plan", 1}, {"name", "random"}, {"vehicle", "testboat"},
                         {"steps", nlohmann::json::array({{{"id", "p"}, {"parallel", par}}})}};
  if (pick(2)) plan["on_abort"] = nlohmann::json::array({{{"id", "hold"}, {"do", "wait"}, {"duration_s", 1}}});
  return plan;
}

TEST(PlanVerification, CompositionalAgreesWithExhaustiveOnRandomPlans) {
  int compared = 0, deadlocking = 0;
  for (std::uint32_t seed = 1; seed <= 120; ++seed) {
    const std::string text = random_plan(seed).dump();
    CheckOptions ex, co;
    ex.method = CheckOptions::Method::Exhaustive;
    co.method = CheckOptions::Method::Compositional;
    const CheckReport a = check_plan(text, "random.json", kVehicles, ex);
    const CheckReport b = check_plan(text, "random.json", kVehicles, co);
    if (!a.valid()) continue;  // e.g. a signal waited for but never raised
    ASSERT_TRUE(a.verification.complete) << seed;
    ASSERT_TRUE(b.verification.complete) << seed;
    ++compared;
    deadlocking += a.verification.deadlock_free == false ? 1 : 0;
    EXPECT_EQ(a.verification.deadlock_free, b.verification.deadlock_free) << "seed " << seed << "\n" << text;
    EXPECT_EQ(a.verification.can_complete, b.verification.can_complete) << "seed " << seed;
    EXPECT_EQ(a.verification.can_always_finish, b.verification.can_always_finish) << "seed " << seed;
    EXPECT_EQ(a.verification.abort_always_reachable, b.verification.abort_always_reachable) << "seed " << seed;
    EXPECT_EQ(a.verification.one_safe, b.verification.one_safe) << "seed " << seed;
    EXPECT_EQ(a.verification.dead_steps, b.verification.dead_steps) << "seed " << seed << "\n" << text;
    EXPECT_EQ(a.verified(), b.verified()) << "seed " << seed;
  }
  // The comparison must cover both verdicts.
  EXPECT_GT(compared, 60);
  EXPECT_GT(deadlocking, 5);
  EXPECT_LT(deadlocking, compared - 5);
}

/// A harder random plan: nested parallels, signals inside repeats and across branches, retries,
/// on_fail continue, and an on_abort sequence with its own waits (sometimes for a signal only
/// the main mission raises, which the abort drains: such plans cannot always finish).
class RandomPlan {
 public:
  explicit RandomPlan(std::uint32_t seed) : rng_(seed) {}

  nlohmann::json make() {
    signals_ = 1 + pick(3);
    nlohmann::json plan = {{"gannet_plan", 1}, {"name", "random"}, {"vehicle", "testboat"}};
    budget_ = 9;
    plan["steps"] = sequence(0, 2 + pick(3));
    // Every signal someone waits for is raised somewhere in the main mission: mostly first
    // (the wait passes), sometimes last (a wait before it in the same sequence deadlocks).
    for (const std::string& s : waited_) {
      if (raised_.count(s) != 0) continue;
      if (pick(4) == 0) plan["steps"].push_back(signal_step("signal", s));
      else plan["steps"].insert(plan["steps"].begin(), signal_step("signal", s));
    }
    if (pick(4) != 0) {
      budget_ = 4;
      nlohmann::json abort = nlohmann::json::array();
      const int n = 1 + pick(3);
      for (int k = 0; k < n; ++k) {
        switch (pick(6)) {
          case 0: {  // its own signal, raised then awaited (possibly in parallel)
            const std::string s = "abort_sig" + std::to_string(id_);
            nlohmann::json raise = signal_step("signal", s), wait = signal_step("wait_signal", s);
            if (pick(2)) abort.push_back({{"id", next_id()}, {"parallel", {{wait}, {raise}}}});
            else abort.push_back(raise), abort.push_back(wait);
            break;
          }
          case 1:  // a signal only the main mission raises: drained by the abort, never seen
            if (!raised_.empty()) {
              abort.push_back(signal_step("wait_signal", *raised_.begin()));
              break;
            }
            [[fallthrough]];
          case 2: abort.push_back(motion()); break;
          default: abort.push_back(plain()); break;
        }
      }
      plan["on_abort"] = abort;
    }
    return plan;
  }

 private:
  int pick(int n) { return static_cast<int>(rng_() % static_cast<unsigned>(n)); }
  std::string next_id() { return "s" + std::to_string(id_++); }
  std::string fail_mode() {
    switch (pick(4)) {
      case 0: return "continue";
      case 1: return "retry:" + std::to_string(1 + pick(2));
      default: return "abort";
    }
  }
  nlohmann::json plain() {
    return {{"id", next_id()}, {"do", "wait"}, {"duration_s", 1}, {"on_fail", fail_mode()}};
  }
  nlohmann::json motion() {
    return {{"id", next_id()}, {"do", "goto"}, {"to", {{"n", 10}, {"e", 0}}}, {"speed_mps", 1}, {"on_fail", fail_mode()}};
  }
  nlohmann::json signal_step(const char* kind, const std::string& name) {
    return {{"id", next_id()}, {"do", kind}, {"name", name}};
  }

  nlohmann::json sequence(int depth, int length) {
    nlohmann::json seq = nlohmann::json::array();
    for (int k = 0; k < length && budget_ > 0; ++k) {
      --budget_;
      const std::string sig = "sig" + std::to_string(pick(signals_));
      const int choice = pick(depth >= 2 ? 5 : 7);
      switch (choice) {
        case 0: raised_.insert(sig), seq.push_back(signal_step("signal", sig)); break;
        case 1: waited_.insert(sig), seq.push_back(signal_step("wait_signal", sig)); break;
        case 2: seq.push_back(motion()); break;
        case 3:
        case 4: seq.push_back(plain()); break;
        case 5: seq.push_back({{"id", next_id()}, {"repeat", 2 + pick(2)}, {"steps", sequence(depth + 1, 1 + pick(2))}}); break;
        default: {
          nlohmann::json branches = nlohmann::json::array();
          const int n = 2 + pick(2);
          for (int b = 0; b < n; ++b) {
            nlohmann::json br = sequence(depth + 1, 1 + pick(3));
            if (br.empty()) br.push_back(plain());
            branches.push_back(br);
          }
          seq.push_back({{"id", next_id()}, {"parallel", branches}});
          break;
        }
      }
    }
    if (seq.empty()) seq.push_back(plain());
    return seq;
  }

  std::mt19937 rng_;
  int signals_ = 1;
  int budget_ = 0;
  int id_ = 0;
  std::set<std::string> raised_, waited_;
};

TEST(PlanVerification, CompositionalAndReducedAgreeWithExhaustiveOnHardRandomPlans) {
  // Every verdict of the three methods on 600 seeded plans, counting how often each fails so
  // agreement is not agreement on "yes". `GANNET_RANDOM_PLANS=N` runs N plans instead.
  std::uint32_t plans = 600;
  if (const char* n = std::getenv("GANNET_RANDOM_PLANS")) plans = static_cast<std::uint32_t>(std::stoul(n));
  int compared = 0, too_large = 0, reduced_unknown_dead = 0;
  std::uint64_t reduced_states = 0, full_states = 0;
  std::map<std::string, int> failing;
  for (std::uint32_t seed = 1; seed <= plans; ++seed) {
    const std::string text = RandomPlan(seed).make().dump();
    CheckOptions ex, co;
    ex.method = CheckOptions::Method::Exhaustive;
    ex.max_states = 300'000;
    co.method = CheckOptions::Method::Compositional;
    const CheckReport a = check_plan(text, "random.json", kVehicles, ex);
    ASSERT_TRUE(a.valid()) << "seed " << seed << ": " << a.errors[0].to_string() << "\n" << text;
    if (!a.verification.complete) {
      ++too_large;
      continue;
    }
    const CheckReport b = check_plan(text, "random.json", kVehicles, co);
    ASSERT_TRUE(b.verification.complete) << seed;
    CheckOptions re;
    re.method = CheckOptions::Method::Reduced;
    const CheckReport c = check_plan(text, "random.json", kVehicles, re);
    ASSERT_TRUE(c.verification.complete) << seed;
    ++compared;
    const Verification &x = a.verification, &y = b.verification, &z = c.verification;
    reduced_states += z.states;
    full_states += x.states;
    auto same = [&](const char* name, std::optional<bool> u, std::optional<bool> w, std::optional<bool> r) {
      EXPECT_EQ(u, w) << name << " (compositional), seed " << seed << "\n" << text;
      EXPECT_EQ(u, r) << name << " (reduced), seed " << seed << "\n" << text;
      if (u == false) ++failing[name];
    };
    same("deadlock_free", x.deadlock_free, y.deadlock_free, z.deadlock_free);
    same("can_complete", x.can_complete, y.can_complete, z.can_complete);
    same("can_always_finish", x.can_always_finish, y.can_always_finish, z.can_always_finish);
    same("abort_always_reachable", x.abort_always_reachable, y.abort_always_reachable, z.abort_always_reachable);
    same("one_safe", x.one_safe, y.one_safe, z.one_safe);
    same("bounded", x.bounded, y.bounded, z.bounded);
    EXPECT_EQ(x.dead_steps, y.dead_steps) << "seed " << seed << "\n" << text;
    // The reduced method leaves the main mission's dead steps unknown when the mission cannot
    // complete (then it fails on can_complete anyway); otherwise they are the same.
    if (z.dead_steps || x.can_complete == true) {
      EXPECT_EQ(x.dead_steps, z.dead_steps) << "reduced, seed " << seed << "\n" << text;
    } else {
      ++reduced_unknown_dead;
    }
    if (x.dead_steps && !x.dead_steps->empty()) ++failing["dead_steps"];
    for (const ArgumentCheck& k : y.checks) {
      if (k.name == "on_abort_always_ends") continue;
      EXPECT_TRUE(k.holds) << k.name << ": " << k.detail << ", seed " << seed;
    }
    for (const ArgumentCheck& k : z.checks) EXPECT_TRUE(k.holds) << k.name << ": " << k.detail << ", seed " << seed;
    EXPECT_EQ(a.verified(), b.verified()) << "seed " << seed;
    EXPECT_EQ(a.verified(), c.verified()) << "reduced, seed " << seed;
    if (!a.verified()) ++failing["verified"];
  }
  std::string counts;
  for (const auto& [k, n] : failing) counts += k + "=" + std::to_string(n) + " ";
  RecordProperty("failing", counts);
  RecordProperty("compared", compared);
  RecordProperty("too_large", too_large);
  RecordProperty("reduced_states", std::to_string(reduced_states));
  RecordProperty("exhaustive_states", std::to_string(full_states));
  RecordProperty("reduced_unknown_dead_steps", reduced_unknown_dead);
  std::printf("%d plans compared (%d too large for the exhaustive method); states: exhaustive %llu, reduced %llu; "
              "reduced left dead steps unknown in %d; failing: %s\n",
              compared, too_large, static_cast<unsigned long long>(full_states),
              static_cast<unsigned long long>(reduced_states), reduced_unknown_dead, counts.c_str());
  EXPECT_GE(compared, static_cast<int>(plans * 5 / 6)) << too_large << " too large";
  // Each verdict the compiler can break fails in a fair share of the plans, and holds in
  // most. (The compiler cannot produce an unbounded or non-one-safe net: those two hold in
  // every plan here, and their failure paths are tested in SkeletonArgument.*.)
  for (const char* k : {"deadlock_free", "can_complete", "can_always_finish", "abort_always_reachable", "dead_steps"}) {
    EXPECT_GT(failing[k], compared / 50) << k << " fails too rarely: " << counts;
    EXPECT_LT(failing[k], compared / 2) << k << " fails too often: " << counts;
  }
}

}  // namespace
}  // namespace gannet::missions

namespace gannet::missions {
namespace {

TEST(PlanVerification, EveryPrimitiveTemplateVerifiesAloneAndInParallel) {
  // The compositional method relies on each template being one-safe and well-behaved.
  const std::map<std::string, nlohmann::json> steps = {
      {"goto", {{"to", {{"n", 10}, {"e", 0}}}, {"speed_mps", 1}}},
      {"hold_heading", {{"heading_deg", 90}, {"speed_mps", 1}, {"duration_s", 10}}},
      {"follow_path", {{"path", nlohmann::json::array({{{"n", 0}, {"e", 0}}, {{"n", 10}, {"e", 0}}})}, {"speed_mps", 1}}},
      {"survey_grid",
       {{"area", nlohmann::json::array({{{"n", 0}, {"e", 0}}, {{"n", 0}, {"e", 100}}, {{"n", 100}, {"e", 100}}, {{"n", 100}, {"e", 0}}})},
        {"spacing_m", 20},
        {"speed_mps", 1}}},
      {"station_keep", {{"at", {{"n", 0}, {"e", 0}}}, {"duration_s", 10}}},
      {"dock", {{"target", "ship"}, {"side", "port"}}},
      {"intercept", {{"target", "ship"}}},
      {"wait", {{"duration_s", 5}}},
  };
  for (const auto& kind : primitives::PrimitiveRegistry::builtin().kinds()) {
    if (kind.name == "signal" || kind.name == "wait_signal") continue;  // covered by the signal tests
    ASSERT_TRUE(steps.count(kind.name)) << "add a test step for " << kind.name;
    for (const char* fail : {"abort", "continue", "retry:2"}) {
      nlohmann::json step = steps.at(kind.name);
      step["id"] = "a";
      step["do"] = kind.name;
      step["on_fail"] = fail;
      nlohmann::json other = step;
      other["id"] = "b";
      nlohmann::json plan = {{"gannet_plan", 1},
                             {"name", "t"},
                             {"vehicle", "testboat"},
                             {"targets", {{"ship", {{"start", {{"n", 100}, {"e", 0}}}, {"speed_mps", 0.5}}}}},
                             {"steps", nlohmann::json::array({{{"id", "p"}, {"parallel", {{step}, {other}}}}})},
                             {"on_abort", nlohmann::json::array({{{"id", "h"}, {"do", "wait"}, {"duration_s", 1}}})}};
      CheckOptions ex;
      ex.method = CheckOptions::Method::Exhaustive;
      const CheckReport r = check_plan(plan.dump(), "t.json", kVehicles, ex);
      EXPECT_TRUE(r.verified()) << kind.name << " on_fail " << fail << ": "
                                << (r.errors.empty() ? "" : r.errors[0].to_string());
      EXPECT_EQ(r.verification.one_safe, true) << kind.name;
    }
  }
}

TEST(PlanParser, MutatedPlansNeverCrashAndAlwaysExplain) {
  // Byte-level mutations of a real plan: each result is either valid or has diagnostics.
  std::ifstream in(std::filesystem::path(GANNET_SOURCE_DIR) / "missions/examples/parallel_signals.json");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string base = ss.str();
  base.replace(base.find("\"otter\""), 7, "\"testboat\"");
  ASSERT_TRUE(check_plan(base, "base.json", kVehicles).verified());
  std::mt19937 rng(7);
  const std::string alphabet = "{}[]\",:0123456789.-eE truefalsnul\\/abc";
  int invalid = 0;
  for (int i = 0; i < 400; ++i) {
    std::string text = base;
    for (int k = 0; k < 1 + static_cast<int>(rng() % 4); ++k) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0: text[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: text.erase(at, 1 + rng() % 8); break;
        default: text.insert(at, 1, alphabet[rng() % alphabet.size()]); break;
      }
    }
    const CheckReport r = check_plan(text, "mutated.json", kVehicles);
    if (!r.valid()) {
      ++invalid;
      EXPECT_FALSE(r.errors.empty());
      for (const auto& d : r.errors) EXPECT_FALSE(d.code.empty() || d.message.empty());
    }
  }
  EXPECT_GT(invalid, 200);  // most mutations break something, and are reported
  EXPECT_LT(invalid, 400);  // some (inside strings, numbers) leave a valid plan
}

}  // namespace
}  // namespace gannet::missions
