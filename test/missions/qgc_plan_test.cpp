// QGroundControl .plan import and export (docs/exchange.md) against
// .plan files written by hand in QGC's documented format (test/missions/qgc/).
#include "gannet/missions/qgc_plan.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>

#include "gannet/missions/checker.hpp"

namespace gannet::missions {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kData = fs::path(GANNET_SOURCE_DIR) / "test" / "missions" / "qgc";

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Delfim: 2.57 m/s model top speed, 3.5 m long.
const VehicleLookup kVehicles = [](const std::string&) -> std::optional<VehicleLimits> {
  return VehicleLimits{2.57, 7.0};
};

QgcConversion import_file(const std::string& name, QgcImportOptions o = {}) {
  o.max_speed_mps = o.max_speed_mps.value_or(2.57);
  return import_qgc_plan(read(kData / name), name, o);
}

std::set<std::pair<std::string, std::string>> codes(const Diagnostics& ds) {
  std::set<std::pair<std::string, std::string>> out;
  for (const auto& d : ds) out.insert({d.code, d.pointer});
  return out;
}

std::string dump(const Diagnostics& ds) {
  std::string s;
  for (const auto& d : ds) s += d.to_string() + "\n";
  return s;
}

CheckReport check(const json& plan) { return check_plan(plan.dump(2), "imported", kVehicles); }

TEST(QgcImport, RoverWaypointsBecomeGotosWithTheirSpeedsHoldAndReturnHome) {
  const auto r = import_file("rover_waypoints.plan");
  ASSERT_TRUE(r.ok()) << dump(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << dump(r.warnings);
  const json& p = r.plan;
  EXPECT_EQ(p["origin"], (json{{"lat", 38.7}, {"lon", -9.4}}));
  EXPECT_EQ(p["start"], p["origin"]);
  const json& s = p["steps"];
  ASSERT_EQ(s.size(), 6u) << s.dump(1);
  EXPECT_EQ(s[0], (json{{"id", "wp1"}, {"do", "goto"}, {"to", {{"lat", 38.701}, {"lon", -9.4}}}, {"speed_mps", 1.2}}));
  EXPECT_EQ(s[1]["id"], "wp3");
  EXPECT_EQ(s[1]["speed_mps"], 1.8);  // after DO_CHANGE_SPEED 1.8
  EXPECT_EQ(s[1]["radius_m"], 3.0);   // acceptance radius, param 2
  EXPECT_EQ(s[2], (json{{"id", "wp3_hold"}, {"do", "station_keep"}, {"at", s[1]["to"]}, {"duration_s", 10.0}}));
  EXPECT_EQ(s[3]["speed_mps"], 1.8);
  EXPECT_EQ(s[4]["speed_mps"], 0.8);  // after DO_CHANGE_SPEED 0.8
  EXPECT_EQ(s[5], (json{{"id", "rtl7"}, {"do", "goto"}, {"to", p["origin"]}, {"speed_mps", 0.8}}));
  const auto report = check(p);
  EXPECT_TRUE(report.valid()) << dump(report.errors);
  EXPECT_TRUE(report.verified()) << dump(report.errors);
}

TEST(QgcImport, SurveyWithFenceObstaclesAndRallyPoints) {
  const auto r = import_file("survey_fence.plan");
  ASSERT_TRUE(r.ok()) << dump(r.errors);
  const json& p = r.plan;
  const json& s = p["steps"];
  ASSERT_EQ(s.size(), 3u) << s.dump(1);
  EXPECT_EQ(s[0]["do"], "goto");
  EXPECT_EQ(s[1]["do"], "survey_grid");
  EXPECT_EQ(s[1]["spacing_m"], 25.0);
  EXPECT_EQ(s[1]["heading_deg"], 30.0);
  EXPECT_EQ(s[1]["speed_mps"], 1.5);
  EXPECT_EQ(s[1]["area"].size(), 4u);
  EXPECT_EQ(s[1]["area"][2], (json{{"lat", 38.7025}, {"lon", -9.397}}));
  EXPECT_EQ(s[2]["id"], "rtl6");
  EXPECT_EQ(p["limits"]["geofence"].size(), 4u);
  ASSERT_EQ(p["obstacles"].size(), 2u);
  EXPECT_EQ(p["obstacles"][1]["radius_m"], 15.0);                      // the exclusion circle
  EXPECT_GT(p["obstacles"][0]["radius_m"].get<double>(), 20.0);        // the polygon's enclosing circle
  EXPECT_LT(p["obstacles"][0]["radius_m"].get<double>(), 50.0);
  ASSERT_EQ(p["on_abort"].size(), 1u);
  EXPECT_EQ(p["on_abort"][0]["to"], (json{{"lat", 38.7001}, {"lon", -9.4001}}));
  // Nothing dropped silently: each at the item's pointer.
  const auto w = codes(r.warnings);
  EXPECT_EQ(w, (std::set<std::pair<std::string, std::string>>{
                   {"qgc.altitude_ignored", "/mission/items/0/params/6"},
                   {"qgc.unsupported_command", "/mission/items/2/command"},
                   {"qgc.turnaround_ignored", "/mission/items/3/TransectStyleComplexItem/TurnAroundDistance"},
                   {"qgc.polygon_as_circle", "/geoFence/polygons/1"},
                   {"qgc.extra_rally_point", "/rallyPoints/points/1"}}))
      << dump(r.warnings);
  const auto report = check(p);
  EXPECT_TRUE(report.valid()) << dump(report.errors);
  EXPECT_TRUE(report.verified()) << dump(report.errors);
  EXPECT_GE(report.stats.survey_lines, 8u);  // ~220 m across at 25 m spacing
}

// QGC 3.2's survey items (version 3: angle and spacing in a "grid" object), which QGC still
// opens, give the same survey as the current format; refly90Degrees adds the crossing survey.
TEST(QgcImport, AVersion3SurveyReadsItsGridObject) {
  const auto old = import_file("survey_v3.plan");
  ASSERT_TRUE(old.ok()) << dump(old.errors);
  const auto now = import_file("survey_fence.plan");
  ASSERT_TRUE(now.ok());
  const json& s = old.plan["steps"];
  ASSERT_EQ(s.size(), 4u) << s.dump(1);
  EXPECT_EQ(s[1], now.plan["steps"][1]);
  EXPECT_EQ(s[2]["id"], "survey4_cross");
  EXPECT_EQ(s[2]["heading_deg"], 120.0);
  const auto w = codes(old.warnings);
  EXPECT_TRUE(w.count({"qgc.turnaround_ignored", "/mission/items/3/grid/turnAroundDistance"})) << dump(old.warnings);
  EXPECT_TRUE(check(old.plan).verified());
  json bad = json::parse(read(kData / "survey_v3.plan"));
  bad["mission"]["items"][3]["grid"].erase("spacing");
  auto r = import_qgc_plan(bad.dump(), "bad.plan", {});
  EXPECT_EQ(codes(r.errors), (std::set<std::pair<std::string, std::string>>{{"qgc.missing_field", "/mission/items/3/grid"}}))
      << dump(r.errors);
  bad["mission"]["items"][3]["version"] = 7;
  r = import_qgc_plan(bad.dump(), "bad.plan", {});
  EXPECT_EQ(codes(r.errors), (std::set<std::pair<std::string, std::string>>{{"qgc.range", "/mission/items/3/version"}}))
      << dump(r.errors);
}

TEST(QgcImport, DoJumpBecomesARepeatOfTheItemsItJumpsBackOver) {
  const auto r = import_file("jump_loop.plan");
  ASSERT_TRUE(r.ok()) << dump(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << dump(r.warnings);
  const json& s = r.plan["steps"];
  ASSERT_EQ(s.size(), 3u) << s.dump(1);
  EXPECT_EQ(s[0]["id"], "wp1");
  EXPECT_EQ(s[1]["id"], "repeat4");
  EXPECT_EQ(s[1]["repeat"], 3);  // jump twice: three passes
  ASSERT_EQ(s[1]["steps"].size(), 2u);
  EXPECT_EQ(s[1]["steps"][0]["id"], "wp2");
  EXPECT_EQ(s[1]["steps"][1]["id"], "wp3");
  EXPECT_EQ(s[2]["id"], "rtl5");
  const auto report = check(r.plan);
  EXPECT_TRUE(report.verified()) << dump(report.errors);
}

TEST(QgcImport, LoitersBecomeStationKeepingAndUnlimitedOnesAreBoundedWithAWarning) {
  QgcImportOptions o;
  o.loiter_unlimited_s = 600;
  const auto r = import_file("loiter.plan", o);
  ASSERT_TRUE(r.ok()) << dump(r.errors);
  const json& s = r.plan["steps"];
  // Each loiter is a goto to its point, then the station keeping: QGC's loiter time counts from
  // arrival, a station_keep's from its start.
  ASSERT_EQ(s.size(), 5u);
  EXPECT_EQ(s[1]["do"], "goto");
  EXPECT_EQ(s[1]["id"], "to_loiter2");
  EXPECT_EQ(s[1]["to"], s[2]["at"]);
  EXPECT_EQ(s[2], (json{{"id", "loiter2"}, {"do", "station_keep"}, {"at", {{"lat", 38.7008}, {"lon", -9.399}}},
                        {"duration_s", 60.0}, {"radius_m", 10.0}}));
  EXPECT_EQ(s[3]["do"], "goto");
  EXPECT_EQ(s[3]["to"], s[4]["at"]);
  EXPECT_EQ(s[4]["duration_s"], 600.0);
  EXPECT_EQ(s[4]["radius_m"], 8.0);  // counter-clockwise (negative) radius
  EXPECT_EQ(codes(r.warnings), (std::set<std::pair<std::string, std::string>>{{"qgc.loiter_unlimited", "/mission/items/2/command"}}));
  EXPECT_TRUE(check(r.plan).verified());
}

TEST(QgcImport, SpeedsAboveTheVehiclesAreClampedWithAWarning) {
  QgcImportOptions o;
  o.max_speed_mps = 1.0;
  const auto r = import_file("rover_waypoints.plan", o);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.plan["steps"][0]["speed_mps"], 1.0);
  const auto w = codes(r.warnings);
  EXPECT_TRUE(w.count({"qgc.speed_clamped", "/mission/cruiseSpeed"}));
  EXPECT_TRUE(w.count({"qgc.speed_clamped", "/mission/items/1/params/1"}));
  EXPECT_EQ(r.plan["steps"][4]["speed_mps"], 0.8);  // below the limit: kept
}

json rover() { return json::parse(read(kData / "rover_waypoints.plan")); }

QgcConversion import_json(const json& j) { return import_qgc_plan(j.dump(), "bad.plan", {}); }

TEST(QgcImport, MalformedJsonIsAnErrorAndNothingIsProduced) {
  const auto r = import_qgc_plan("{\"fileType\": \"Plan\", ", "bad.plan", {});
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].code, "qgc.json");
  EXPECT_EQ(r.errors[0].source, "bad.plan");
  EXPECT_TRUE(r.plan.is_null());
}

TEST(QgcImport, AFileThatIsNotAPlanSaysSo) {
  auto j = rover();
  j["fileType"] = "GeoFence";
  const auto r = import_json(j);
  EXPECT_EQ(codes(r.errors), (std::set<std::pair<std::string, std::string>>{{"qgc.file_type", "/fileType"}}));
}

TEST(QgcImport, MissingHomePositionIsAnErrorAtTheMission) {
  auto j = rover();
  j["mission"].erase("plannedHomePosition");
  const auto r = import_json(j);
  EXPECT_EQ(codes(r.errors), (std::set<std::pair<std::string, std::string>>{{"qgc.missing_field", "/mission"}}));
  EXPECT_NE(r.errors[0].message.find("plannedHomePosition"), std::string::npos);
}

TEST(QgcImport, BadItemsAreErrorsAtTheirPointers) {
  auto j = rover();
  j["mission"]["items"][0]["params"][4] = 95.0;
  j["mission"]["items"][2]["params"] = "none";
  j["mission"]["items"][3]["command"] = "16";
  const auto r = import_json(j);
  EXPECT_EQ(codes(r.errors), (std::set<std::pair<std::string, std::string>>{{"qgc.range", "/mission/items/0/params/4"},
                                                                           {"qgc.type", "/mission/items/2/params"},
                                                                           {"qgc.type", "/mission/items/3/command"}}))
      << dump(r.errors);
}

TEST(QgcImport, UnknownCommandsAndItemsAreWarningsNeverSilentlyDropped) {
  auto j = rover();
  j["mission"]["items"].push_back({{"type", "SimpleItem"}, {"command", 22}, {"params", {0, 0, 0, 0, 0, 0, 10}}});
  j["mission"]["items"].push_back({{"type", "ComplexItem"}, {"complexItemType", "CorridorScan"}});
  j["mission"]["items"].push_back({{"type", "SimpleItem"}, {"command", 177}, {"params", {9, 1, 0, 0, 0, 0, 0}}});
  const auto r = import_json(j);
  ASSERT_TRUE(r.ok()) << dump(r.errors);
  EXPECT_EQ(codes(r.warnings), (std::set<std::pair<std::string, std::string>>{
                                   {"qgc.unsupported_command", "/mission/items/7/command"},
                                   {"qgc.unsupported_item", "/mission/items/8/complexItemType"},
                                   {"qgc.unsupported_jump", "/mission/items/9/params/0"}}))
      << dump(r.warnings);
  EXPECT_NE(r.warnings[0].message.find("NAV_TAKEOFF"), std::string::npos);
}

TEST(QgcImport, AMissionWithNothingToFlyIsAnError) {
  auto j = rover();
  j["mission"]["items"] = json::array({{{"type", "SimpleItem"}, {"command", 206}, {"params", {25, 0, 1, 0, 0, 0, 0}}}});
  const auto r = import_json(j);
  EXPECT_TRUE(codes(r.errors).count({"qgc.no_items", "/mission/items"}));
}

// Any mutation of a valid file (a member deleted, a value of another type or out of range, the
// text cut short) is converted or refused with at least one error: never a throw, never a plan
// without steps. Deterministic (fixed seed), 4 × 500 mutations.
TEST(QgcImport, MutatedFilesAreConvertedOrRefusedNeverThrown) {
  std::mt19937 rng(20261218);
  const std::vector<json> replacements = {nullptr, "x", -1e9, 1e308, json::array(), json::object(), true, 0, -1};
  std::size_t refused = 0, converted = 0;
  for (const char* name : {"rover_waypoints.plan", "survey_fence.plan", "survey_v3.plan", "jump_loop.plan", "loiter.plan"}) {
    const std::string text = read(kData / name);
    const json doc = json::parse(text);
    std::vector<json::json_pointer> nodes;
    std::function<void(const json&, const json::json_pointer&)> collect = [&](const json& j, const json::json_pointer& at) {
      if (!at.empty()) nodes.push_back(at);
      if (j.is_object())
        for (const auto& [k, v] : j.items()) collect(v, at / k);
      else if (j.is_array())
        for (std::size_t i = 0; i < j.size(); ++i) collect(j[i], at / i);
    };
    collect(doc, json::json_pointer());
    for (int round = 0; round < 500; ++round) {
      std::string input;
      if (round % 10 == 9) {
        input = text.substr(0, std::uniform_int_distribution<std::size_t>(0, text.size() - 1)(rng));
      } else {
        json m = doc;
        for (int k = 0; k < 1 + round % 3; ++k) {
          const auto& at = nodes[std::uniform_int_distribution<std::size_t>(0, nodes.size() - 1)(rng)];
          if (!m.contains(at)) continue;
          if (rng() % 4 == 0) {
            json& parent = m[at.parent_pointer()];
            if (parent.is_object()) parent.erase(at.back());
            else if (parent.is_array()) parent.erase(static_cast<std::size_t>(std::stoul(at.back())));
          } else {
            m[at] = replacements[rng() % replacements.size()];
          }
        }
        input = m.dump();
      }
      QgcConversion r;
      ASSERT_NO_THROW(r = import_qgc_plan(input, name, {})) << input;
      if (r.ok()) {
        ++converted;
        ASSERT_TRUE(r.plan.is_object());
        ASSERT_FALSE(r.plan["steps"].empty()) << input;
        // What it produced is a plan the checker reads without throwing (valid or not).
        ASSERT_NO_THROW((void)check(r.plan));
      } else {
        ++refused;
        for (const auto& e : r.errors) EXPECT_FALSE(e.code.empty());
      }
    }
  }
  RecordProperty("refused", static_cast<int>(refused));
  RecordProperty("converted", static_cast<int>(converted));
  // Both outcomes occur: the mutations reach the checks, and not every file is refused.
  EXPECT_GT(refused, 200u);
  EXPECT_GT(converted, 200u);
}

// Ids are renumbered by a round trip and defaults are written out; the rest must survive.
json normalised(json j) {
  std::function<void(json&)> walk = [&](json& v) {
    if (v.is_object()) {
      v.erase("id");
      if ((v.value("do", "") == "goto" || v.value("do", "") == "station_keep") && !v.contains("radius_m")) v["radius_m"] = 5.0;
      for (auto& [k, x] : v.items()) walk(x);
    } else if (v.is_array()) {
      for (auto& x : v) walk(x);
    }
  };
  walk(j);
  j.erase("description");
  return j;
}

class QgcRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(QgcRoundTrip, ImportExportImportKeepsThePlan) {
  const auto first = import_file(GetParam());
  ASSERT_TRUE(first.ok()) << dump(first.errors);
  const auto report = check(first.plan);
  ASSERT_TRUE(report.verified()) << dump(report.errors);
  const auto exported = export_qgc_plan(first.plan, *report.plan);
  ASSERT_TRUE(exported.ok()) << dump(exported.errors);
  EXPECT_TRUE(exported.warnings.empty()) << dump(exported.warnings);
  EXPECT_EQ(exported.plan["fileType"], "Plan");
  QgcImportOptions again;
  again.max_speed_mps = 2.57;
  const auto second = import_qgc_plan(exported.plan.dump(), "exported.plan", again);
  ASSERT_TRUE(second.ok()) << dump(second.errors);
  EXPECT_EQ(normalised(second.plan), normalised(first.plan)) << exported.plan.dump(1);
}

INSTANTIATE_TEST_SUITE_P(HandWrittenPlans, QgcRoundTrip,
                         ::testing::Values("rover_waypoints.plan", "survey_fence.plan", "survey_v3.plan", "jump_loop.plan",
                                           "loiter.plan"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param.substr(0, p.param.find('.')); });

TEST(QgcExport, SurveyCarriesTheLinesGannetFlies) {
  const auto first = import_file("survey_fence.plan");
  const auto report = check(first.plan);
  ASSERT_TRUE(report.verified());
  const auto exported = export_qgc_plan(first.plan, *report.plan);
  ASSERT_TRUE(exported.ok());
  const json* survey = nullptr;
  for (const auto& it : exported.plan["mission"]["items"])
    if (it["type"] == "ComplexItem") survey = &it;
  ASSERT_NE(survey, nullptr);
  const auto& path = *report.plan->steps[1].survey;
  EXPECT_EQ((*survey)["TransectStyleComplexItem"]["Items"].size(), path.waypoints.size());
  EXPECT_EQ((*survey)["TransectStyleComplexItem"]["VisualTransectPoints"].size(), 2 * path.transects.size());
  EXPECT_EQ((*survey)["TransectStyleComplexItem"]["CameraCalc"]["AdjustedFootprintSide"], 25.0);
  EXPECT_EQ((*survey)["angle"], 30.0);
}

TEST(QgcExport, WhatDoesNotMapBackIsAWarningAtItsStep) {
  json plan = json::parse(read(fs::path(GANNET_SOURCE_DIR) / "missions" / "examples" / "dock_mothership.json"));
  plan["origin"] = {{"lat", 38.7}, {"lon", -9.4}};
  const auto report = check(plan);
  ASSERT_TRUE(report.valid()) << dump(report.errors);
  const auto exported = export_qgc_plan(plan, *report.plan);
  ASSERT_TRUE(exported.ok()) << dump(exported.errors);
  bool dock_warned = false;
  for (const auto& w : exported.warnings) dock_warned = dock_warned || (w.code == "qgc.not_exported" && w.message.find("dock") != std::string::npos);
  EXPECT_TRUE(dock_warned) << dump(exported.warnings);
}

// A goto ending at the station it is followed by is exported as one item (a loiter, or a
// waypoint's hold when the goto has its own radius); anything else between them, including a
// repeat's boundary, keeps them apart.
TEST(QgcExport, AGotoToAStationIsOneLoiterOrHoldItem) {
  const json at = {{"lat", 38.7}, {"lon", -9.399}};
  const json other = {{"lat", 38.701}, {"lon", -9.399}};
  auto go = [](const char* id, const json& to) { return json{{"id", id}, {"do", "goto"}, {"to", to}, {"speed_mps", 1}}; };
  auto keep = [](const char* id, const json& p) { return json{{"id", id}, {"do", "station_keep"}, {"at", p}, {"duration_s", 30}}; };
  json radius_goto = go("g2", at);
  radius_goto["radius_m"] = 2.0;
  json second_radius_goto = radius_goto;
  second_radius_goto["id"] = "g5";
  json radius_keep = keep("k5", at);
  radius_keep["radius_m"] = 9.0;
  const json plan = {{"gannet_plan", 1}, {"name", "stations"}, {"vehicle", "delfim"}, {"origin", {{"lat", 38.7}, {"lon", -9.4}}},
                     {"steps", {go("g1", at), keep("k1", at),           // loiter
                                radius_goto, keep("k2", at),            // waypoint with a hold
                                go("g3", other), keep("k3x", at),       // elsewhere: two items
                                second_radius_goto, radius_keep,        // both radii: two items
                                go("g4", at), {{"id", "r"}, {"repeat", 2}, {"steps", {keep("k4", at)}}}}}};
  const auto report = check(plan);
  ASSERT_TRUE(report.valid()) << dump(report.errors);
  const auto exported = export_qgc_plan(plan, *report.plan);
  ASSERT_TRUE(exported.ok()) << dump(exported.errors);
  std::vector<int> commands;
  for (const auto& it : exported.plan["mission"]["items"]) commands.push_back(it["command"].get<int>());
  EXPECT_EQ(commands, (std::vector<int>{19, 16, 16, 19, 16, 19, 16, 19, 177}));
  const json& items = exported.plan["mission"]["items"];
  EXPECT_EQ(items[0]["params"][0], 30);  // the loiter's time
  EXPECT_EQ(items[1]["params"][0], 30);  // the waypoint's hold
  EXPECT_EQ(items[1]["params"][1], 2.0);
  EXPECT_EQ(items[5]["params"][2], 9.0);
  EXPECT_EQ(items[8]["params"][0], items[7]["doJumpId"]);  // the jump repeats the loiter, not the goto
  std::set<int> ids;
  for (const auto& it : items) EXPECT_TRUE(ids.insert(it["doJumpId"].get<int>()).second) << it.dump();
}

TEST(QgcExport, APlanWithoutAnOriginCannotBeExported) {
  const json plan = {{"gannet_plan", 1}, {"name", "local"}, {"vehicle", "delfim"},
                     {"steps", {{{"id", "a"}, {"do", "goto"}, {"to", {{"n", 10}, {"e", 0}}}, {"speed_mps", 1}}}}};
  const auto report = check(plan);
  ASSERT_TRUE(report.valid());
  const auto exported = export_qgc_plan(plan, *report.plan);
  EXPECT_EQ(codes(exported.errors), (std::set<std::pair<std::string, std::string>>{{"qgc.needs_origin", "/origin"}}));
}

}  // namespace
}  // namespace gannet::missions
