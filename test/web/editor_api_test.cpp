// The plan editor's routes over real HTTP on loopback (docs/api.md): the primitives' parameter
// schemas and the live plan check, which stores nothing and needs no token.
#include "gannet/web/vehicle_api.hpp"

#include <gtest/gtest.h>

#include <set>

#include "gannet/primitives/primitive.hpp"
#include "web_fixture.hpp"

namespace gannet::web::test {
namespace {

class EditorApiTest : public ::testing::Test {
 protected:
  ServedVehicle served;
};

TEST_F(EditorApiTest, PrimitivesAreTheRegistrysSchemasOpenToRead) {
  auto c = served.client("");
  const auto r = c.get("/api/primitives");
  ASSERT_EQ(r.status, 200u) << r.body;
  const auto j = body(r);
  const auto& registry = primitives::PrimitiveRegistry::builtin();
  ASSERT_EQ(j["primitives"].size(), registry.kinds().size());
  for (std::size_t i = 0; i < registry.kinds().size(); ++i) {
    const auto& kind = registry.kinds()[i];
    const auto& k = j["primitives"][i];
    EXPECT_EQ(k["name"], kind.name);
    EXPECT_EQ(k["motion"], kind.motion);
    ASSERT_EQ(k["params"].size(), kind.params.size()) << kind.name;
    for (std::size_t p = 0; p < kind.params.size(); ++p) {
      const auto& want = kind.params[p];
      const auto& got = k["params"][p];
      EXPECT_EQ(got["name"], want.name);
      EXPECT_EQ(got["unit"], want.unit);
      EXPECT_EQ(got["required"], want.required);
      EXPECT_EQ(got["exclusive_min"], want.exclusive_min);
      EXPECT_EQ(got["choices"].get<std::vector<std::string>>(), want.choices);
      if (want.min) EXPECT_EQ(got["min"].get<double>(), *want.min) << kind.name << "." << want.name;
      else EXPECT_TRUE(got["min"].is_null());
      if (want.max) EXPECT_EQ(got["max"].get<double>(), *want.max);
      else EXPECT_TRUE(got["max"].is_null());
      if (want.default_number && want.kind == primitives::ParamKind::Boolean) EXPECT_EQ(got["default"], *want.default_number != 0.0);
      else if (want.default_number) EXPECT_EQ(got["default"].get<double>(), *want.default_number);
      else if (want.default_text) EXPECT_EQ(got["default"], *want.default_text);
      else EXPECT_TRUE(got["default"].is_null());
      EXPECT_EQ(got["min_items"], want.min_items);
    }
    // The composition: each task the kind starts, with its parameter schema.
    ASSERT_EQ(k["tasks"].size(), kind.tasks.size()) << kind.name;
    for (std::size_t t = 0; t < kind.tasks.size(); ++t) {
      EXPECT_EQ(k["tasks"][t]["task"], kind.tasks[t].task);
      EXPECT_EQ(k["tasks"][t]["params"].size(), kind.tasks[t].schema->specs().size());
    }
  }
}

TEST_F(EditorApiTest, PrimitiveKindsAreSpelledForTheForms) {
  const auto j = body(served.client("").get("/api/primitives"));
  auto find = [&](const std::string& kind, const std::string& param) {
    for (const auto& k : j["primitives"])
      if (k["name"] == kind)
        for (const auto& p : k["params"])
          if (p["name"] == param) return p;
    ADD_FAILURE() << kind << "." << param << " missing";
    return json();
  };
  EXPECT_EQ(find("survey_grid", "spacing_m")["kind"], "number");
  EXPECT_EQ(find("survey_grid", "spacing_m")["exclusive_min"], true);
  EXPECT_EQ(find("survey_grid", "area")["kind"], "point_list");
  EXPECT_EQ(find("survey_grid", "area")["min_items"], 3);
  EXPECT_EQ(find("goto", "to")["kind"], "point");
  EXPECT_EQ(find("goto", "speed_mps")["unit"], "m/s");
  EXPECT_EQ(find("goto", "radius_m")["default"], 5.0);
  EXPECT_EQ(find("dock", "side")["kind"], "choice");
  EXPECT_EQ(find("dock", "target")["kind"], "target");
  EXPECT_EQ(find("intercept", "guidance")["default"], "pn");
  EXPECT_EQ(find("signal", "name")["kind"], "signal");
}

TEST_F(EditorApiTest, CheckOfAValidPlanNeedsNoTokenAndStoresNothing) {
  auto c = served.client("");
  const auto r = c.post("/api/plans/check", read_file(kExamples / "harbour_survey.json"));
  ASSERT_EQ(r.status, 200u) << r.body;
  const auto j = body(r);
  EXPECT_EQ(j["report"]["valid"], true);
  EXPECT_EQ(j["report"]["verified"], true);
  EXPECT_EQ(j["report"]["errors"].size(), 0u);
  EXPECT_GT(j["report"]["stats"]["length_m"].get<double>(), 2400.0);  // three 800 m lines and more
  EXPECT_GT(j["report"]["stats"]["duration_s"].get<double>(), 0.0);
  EXPECT_EQ(j["report"]["verification"]["passed"], true);
  // The survey's generated lines, from the server's own geometry.
  bool survey_lines = false;
  for (const auto& p : j["geometry"]["paths"])
    if (p["kind"] == "survey_grid") survey_lines = p["points"].size() >= 6;
  EXPECT_TRUE(survey_lines) << j["geometry"].dump();
  EXPECT_EQ(body(c.get("/api/plans"))["plans"].size(), 0u);
}

TEST_F(EditorApiTest, CheckReportsEveryErrorAtItsPointer) {
  const json plan = json::parse(R"({"gannet_plan": 1, "name": "bad", "vehicle": "delfim", "steps": [
      {"id": "a", "do": "goto", "to": {"n": 10, "e": 0}, "speed_mps": -1},
      {"id": "b", "do": "survey_grid", "area": [{"n": 0, "e": 0}, {"n": 10, "e": 0}], "spacing_m": 5, "speed_mps": 1}]})");
  const auto r = served.client("").post("/api/plans/check", plan.dump());
  ASSERT_EQ(r.status, 200u) << r.body;
  const auto j = body(r);
  EXPECT_EQ(j["report"]["valid"], false);
  EXPECT_EQ(j["report"]["verified"], false);
  std::set<std::pair<std::string, std::string>> errors;
  for (const auto& e : j["report"]["errors"]) errors.insert({e["code"].get<std::string>(), e["pointer"].get<std::string>()});
  EXPECT_TRUE(errors.count({"param.range", "/steps/0/speed_mps"})) << j["report"]["errors"].dump();
  EXPECT_TRUE(errors.count({"param.too_few_points", "/steps/1/area"})) << j["report"]["errors"].dump();
  EXPECT_EQ(body(served.client().get("/api/plans"))["plans"].size(), 0u);
}

TEST_F(EditorApiTest, CheckOfABodyThatIsNotJsonIs400) {
  const auto r = served.client("").post("/api/plans/check", "{\"gannet_plan\": 1,");
  EXPECT_EQ(r.status, 400u);
  EXPECT_EQ(body(r)["error"]["code"], "bad_json");
}

const fs::path kQgc = fs::path(GANNET_SOURCE_DIR) / "test" / "missions" / "qgc";

TEST_F(EditorApiTest, ImportConvertsAQgcPlanForThisVehicleWithoutStoringIt) {
  auto c = served.client("");
  const auto r = c.post("/api/plans/import?name=rover", read_file(kQgc / "rover_waypoints.plan"));
  ASSERT_EQ(r.status, 200u) << r.body;
  const auto j = body(r);
  EXPECT_EQ(j["plan"]["vehicle"], served.vehicle->name());
  EXPECT_EQ(j["plan"]["name"], "rover");
  EXPECT_EQ(j["plan"]["steps"].size(), 6u);
  EXPECT_EQ(j["warnings"].size(), 0u);
  const auto checked = body(c.post("/api/plans/check", j["plan"].dump()));
  EXPECT_EQ(checked["report"]["verified"], true) << checked["report"]["errors"].dump();
  EXPECT_EQ(body(served.client().get("/api/plans"))["plans"].size(), 0u);
}

TEST_F(EditorApiTest, ImportOfABadQgcPlanIs422WithEveryErrorAtItsPointer) {
  json doc = json::parse(read_file(kQgc / "survey_fence.plan"));
  doc["mission"]["items"][0]["params"][4] = 123.0;
  doc["geoFence"]["circles"][0]["circle"]["radius"] = -1;
  const auto r = served.client("").post("/api/plans/import", doc.dump());
  ASSERT_EQ(r.status, 422u) << r.body;
  const auto j = body(r);
  EXPECT_EQ(j["error"]["code"], "invalid_plan");
  std::set<std::string> pointers;
  for (const auto& d : j["error"]["details"]) pointers.insert(d["pointer"]);
  EXPECT_EQ(pointers, (std::set<std::string>{"/mission/items/0/params/4", "/geoFence/circles/0/circle/radius"}));
  EXPECT_GE(j["error"]["warnings"].size(), 1u);
}

TEST_F(EditorApiTest, ARunExportsAsGeoJsonGpxAndCsv) {
  json plan = json::parse(short_plan(5));
  plan["origin"] = {{"lat", 38.7}, {"lon", -9.4}};
  const auto id = served.upload(plan.dump());
  auto c = served.client();
  ASSERT_EQ(c.post("/api/mission/start", json{{"plan_id", id}}.dump()).status, 202u);
  ASSERT_TRUE(served.vehicle->wait(60).has_value());
  const auto g = c.get("/api/runs/1/export?format=geojson");
  ASSERT_EQ(g.status, 200u) << g.body;
  EXPECT_EQ(g.content_type, "application/geo+json");
  EXPECT_EQ(g.headers.at("content-disposition"), "attachment; filename=\"run-1.geojson\"");
  const auto doc = body(g);
  EXPECT_EQ(doc["type"], "FeatureCollection");
  EXPECT_EQ(doc["gannet"]["frame"], "wgs84");
  std::size_t events = 0, lines = 0;
  for (const auto& f : doc["features"]) {
    if (f["properties"]["feature"] == "event") ++events;
    if (f["geometry"].is_object() && f["geometry"]["type"] == "LineString") {
      ++lines;
      EXPECT_NEAR(f["geometry"]["coordinates"][0][1].get<double>(), 38.7, 0.001);
    }
  }
  EXPECT_EQ(lines, 2u);
  EXPECT_EQ(events, vehicle_events(*served.vehicle, 1).size());
  const auto x = c.get("/api/runs/1/export?format=gpx");
  ASSERT_EQ(x.status, 200u);
  EXPECT_EQ(x.content_type, "application/gpx+xml");
  EXPECT_EQ(x.body.rfind("<?xml", 0), 0u);
  const auto v = c.get("/api/runs/1/export?format=csv");
  ASSERT_EQ(v.status, 200u);
  EXPECT_EQ(v.content_type, "text/csv");
  EXPECT_EQ(v.body.rfind("record,t_s,", 0), 0u);
  EXPECT_EQ(c.get("/api/runs/1/export?format=kml").status, 400u);
  EXPECT_EQ(c.get("/api/runs/9/export?format=csv").status, 404u);
}

TEST_F(EditorApiTest, GpxOfALocalPlanIsRefusedWithTheReason) {
  const auto id = served.upload(short_plan(5));
  auto c = served.client();
  ASSERT_EQ(c.post("/api/mission/start", json{{"plan_id", id}}.dump()).status, 202u);
  ASSERT_TRUE(served.vehicle->wait(60).has_value());
  const auto r = c.get("/api/runs/1/export?format=gpx");
  ASSERT_EQ(r.status, 422u) << r.body;
  EXPECT_NE(body(r)["error"]["message"].get<std::string>().find("no \"origin\""), std::string::npos);
  EXPECT_EQ(body(c.get("/api/runs/1/export?format=geojson"))["gannet"]["frame"], "local_ned_m");
}

TEST(EditorApiProtected, CheckNeedsTheTokenWhenReadsAreProtected) {
  ServerOptions o;
  o.protect_reads = true;
  ServedVehicle served(0, o);
  EXPECT_EQ(served.client("").post("/api/plans/check", short_plan()).status, 401u);
  const auto r = served.client().post("/api/plans/check", short_plan());
  ASSERT_EQ(r.status, 200u) << r.body;
  EXPECT_EQ(body(r)["report"]["verified"], true);
}

}  // namespace
}  // namespace gannet::web::test
