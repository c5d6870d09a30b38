// `gannet plan import|export` and `gannet log export` as an operator runs them: real files,
// a real simulated run in a real SQLite log, and the exports read back by independent readers
// (python3-geojson, python3-gpxpy, Python's csv module: test/apps/read_track.py).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "gannet/storage/database.hpp"

namespace {

namespace fs = std::filesystem;
using gannet::test::CliRun;
using nlohmann::json;

CliRun gannet(const std::string& args) { return gannet::test::run_command(GANNET_BINARY, args, "gannet_exchange"); }

const fs::path kQgc = fs::path(GANNET_SOURCE_DIR) / "test" / "missions" / "qgc";
const fs::path kReader = fs::path(GANNET_SOURCE_DIR) / "test" / "apps" / "read_track.py";

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path temp_dir(const std::string& tag) {
  const auto d = fs::temp_directory_path() / ("gannet_exchange_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(PlanImportCli, WritesAPlanThatPassesPlanCheck) {
  const auto dir = temp_dir("import");
  const auto out = dir / "rover.json";
  const CliRun r = gannet("plan import " + (kQgc / "rover_waypoints.plan").string() + " -o " + out.string() + " --vehicle delfim");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("valid and verified"), std::string::npos) << r.err;
  const auto plan = json::parse(read(out));
  EXPECT_EQ(plan["name"], "rover_waypoints");
  EXPECT_EQ(plan["vehicle"], "delfim");
  EXPECT_EQ(plan["steps"].size(), 6u);
  const CliRun check = gannet("plan check " + out.string());
  EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
  fs::remove_all(dir);
}

TEST(PlanImportCli, PrintsTheWarningsWithTheItemsPointers) {
  const CliRun r = gannet("plan import " + (kQgc / "survey_fence.plan").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["steps"][1]["do"], "survey_grid");  // no -o: standard output
  for (const char* w : {"/mission/items/0/params/6: altitude 5 m", "/mission/items/2/command: command 206 (DO_SET_CAM_TRIGG_DIST)",
                        "/geoFence/polygons/1:", "/rallyPoints/points/1:"})
    EXPECT_NE(r.err.find(w), std::string::npos) << w << "\n" << r.err;
}

TEST(PlanImportCli, AMalformedFileIsAnErrorAtItsPointerAndNothingIsWritten) {
  const auto dir = temp_dir("malformed");
  auto doc = json::parse(read(kQgc / "rover_waypoints.plan"));
  doc["mission"]["items"][3]["params"][5] = -200;
  std::ofstream(dir / "bad.plan") << doc.dump();
  const auto out = dir / "out.json";
  const CliRun r = gannet("plan import " + (dir / "bad.plan").string() + " -o " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.plan: /mission/items/3/params/5: longitude must be in [-180, 180] degrees, found -200"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  std::ofstream(dir / "trunc.plan") << "{\"fileType\": \"Plan\", \"mission\": ";
  const CliRun t = gannet("plan import " + (dir / "trunc.plan").string());
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.err.find("malformed JSON"), std::string::npos) << t.err;
  EXPECT_EQ(gannet("plan import " + (dir / "none.plan").string()).exit_code, 2);
  EXPECT_EQ(gannet("plan import " + (kQgc / "loiter.plan").string() + " --vehicle nosuch").exit_code, 64);
  fs::remove_all(dir);
}

TEST(PlanImportCli, ARoundTripThroughExportKeepsTheSteps) {
  const auto dir = temp_dir("roundtrip");
  for (const char* name : {"rover_waypoints", "survey_fence", "jump_loop", "loiter"}) {
    const auto first = dir / (std::string(name) + ".json"), qgc = dir / (std::string(name) + ".plan"),
               second = dir / (std::string(name) + "_again.json");
    ASSERT_EQ(gannet("plan import " + (kQgc / (std::string(name) + ".plan")).string() + " -o " + first.string()).exit_code, 0);
    const CliRun e = gannet("plan export --qgc " + first.string() + " -o " + qgc.string());
    ASSERT_EQ(e.exit_code, 0) << e.err;
    EXPECT_EQ(json::parse(read(qgc))["fileType"], "Plan");
    const CliRun i = gannet("plan import " + qgc.string() + " -o " + second.string() + " --name " + name);
    ASSERT_EQ(i.exit_code, 0) << i.err;
    const auto a = json::parse(read(first)), b = json::parse(read(second));
    ASSERT_EQ(a["steps"].size(), b["steps"].size()) << name;
    for (std::size_t k = 0; k < a["steps"].size(); ++k) {
      EXPECT_EQ(a["steps"][k].value("do", "repeat"), b["steps"][k].value("do", "repeat")) << name << " step " << k;
      for (const char* f : {"to", "at", "area", "speed_mps", "spacing_m", "heading_deg", "duration_s", "repeat"})
        if (a["steps"][k].contains(f)) {
          EXPECT_EQ(a["steps"][k][f], b["steps"][k][f]) << name << " step " << k << " " << f;
        }
    }
    EXPECT_EQ(a.value("limits", json()), b.value("limits", json())) << name;
    EXPECT_EQ(a.value("obstacles", json()), b.value("obstacles", json())) << name;
    EXPECT_EQ(a["origin"], b["origin"]);
    // Both plans conform to the published JSON Schema too.
    const CliRun v = gannet::test::run_command(
        "/usr/bin/python3", (fs::path(GANNET_SOURCE_DIR) / "test" / "apps" / "validate_plan.py").string() + " " +
                                (fs::path(GANNET_SOURCE_DIR) / "missions" / "plan.schema.json").string() + " " + first.string() +
                                " " + second.string(),
        "validate_plan");
    EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  }
  fs::remove_all(dir);
}

TEST(PlanExportCli, APlanWithoutOriginIsRefusedWithThePointer) {
  const auto dir = temp_dir("noorigin");
  std::ofstream(dir / "local.json") << json{{"gannet_plan", 1}, {"name", "local"}, {"vehicle", "delfim"},
                                            {"steps", {{{"id", "a"}, {"do", "goto"}, {"to", {{"n", 10}, {"e", 0}}}, {"speed_mps", 1}}}}}
                                           .dump();
  const CliRun r = gannet("plan export --qgc " + (dir / "local.json").string() + " -o " + (dir / "x.plan").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/origin"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.plan"));
  fs::remove_all(dir);
}

// ---- log export ----

// Tangent-plane metres -> degrees with the WGS-84 radii of curvature at the origin: an
// approximation independent of GeographicLib, good to well under 1 cm within 1 km.
std::pair<double, double> approx_lat_lon(double lat0, double lon0, double n, double e) {
  constexpr double a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
  const double phi = lat0 * std::numbers::pi / 180, s = std::sin(phi);
  const double w = std::sqrt(1 - e2 * s * s);
  const double meridional = a * (1 - e2) / (w * w * w), normal = a / w;
  return {lat0 + n / meridional * 180 / std::numbers::pi, lon0 + e / (normal * std::cos(phi)) * 180 / std::numbers::pi};
}

class LogExportCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(temp_dir("log"));
    ASSERT_EQ(gannet("plan import " + (kQgc / "rover_waypoints.plan").string() + " -o " + (*dir_ / "rover.json").string()).exit_code, 0);
    const CliRun sim = gannet("sim " + (*dir_ / "rover.json").string() + " --quiet --seed 5 --db " + db().string());
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path db() { return *dir_ / "run.db"; }
  static json read_back(const std::string& format, const fs::path& file) {
    const CliRun r = gannet::test::run_command("/usr/bin/python3", kReader.string() + " " + format + " " + file.string(), "read_track");
    if (r.exit_code == 77) return json();
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
  }
  static inline fs::path* dir_ = nullptr;
};

TEST_F(LogExportCli, GeoJsonHasBothTracksStepBoundariesAndEventsOnWgs84) {
  const auto file = *dir_ / "run.geojson";
  const CliRun r = gannet("log export " + db().string() + " --format geojson -o " + file.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = read_back("geojson", file);
  if (j.is_null()) GTEST_SKIP() << "python3-geojson missing (scripts/install-deps.sh)";
  EXPECT_TRUE(j["valid"].get<bool>()) << j["errors"].dump();
  EXPECT_EQ(j["type"], "FeatureCollection");
  EXPECT_EQ(j["gannet"]["frame"], "wgs84");

  const auto database = gannet::storage::Database::open(db().string());
  const auto run = database.runs().back();
  const auto telemetry = database.telemetry(run.id, -1e9, 1e9, 100000);
  const auto events = database.events_after(run.id, 0, 100000);
  const auto& est = j["tracks"]["estimated_track"];
  const auto& truth = j["tracks"]["true_track"];
  ASSERT_EQ(est.size(), telemetry.size());
  ASSERT_EQ(truth.size(), telemetry.size());
  const double tol_deg = 0.02 / 111000.0;  // 2 cm
  for (std::size_t i = 0; i < telemetry.size(); i += 25) {
    const auto [lat, lon] = approx_lat_lon(38.7, -9.4, telemetry[i].est_n_m, telemetry[i].est_e_m);
    EXPECT_NEAR(est[i][0].get<double>(), lon, tol_deg) << i;  // GeoJSON: [lon, lat]
    EXPECT_NEAR(est[i][1].get<double>(), lat, tol_deg) << i;
    const auto [tlat, tlon] = approx_lat_lon(38.7, -9.4, telemetry[i].true_n_m, telemetry[i].true_e_m);
    EXPECT_NEAR(truth[i][1].get<double>(), tlat, tol_deg) << i;
    EXPECT_NEAR(truth[i][0].get<double>(), tlon, tol_deg) << i;
  }
  ASSERT_EQ(j["events"].size(), events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(j["events"][i]["seq"], events[i].seq);
    EXPECT_EQ(j["events"][i]["name"], events[i].name);
  }
  // One boundary per step the vehicle flew, in the plan's order.
  std::vector<std::string> steps;
  for (const auto& b : j["step_boundaries"])
    if (!b["step"].is_null()) steps.push_back(b["step"]);
  EXPECT_EQ(steps, (std::vector<std::string>{"wp1", "wp3", "wp3_hold", "wp4", "wp6", "rtl7"}));
}

TEST_F(LogExportCli, GpxIsVersion11WithTracksAndWaypoints) {
  const auto file = *dir_ / "run.gpx";
  const CliRun r = gannet("log export " + db().string() + " --run 1 --format gpx -o " + file.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = read_back("gpx", file);
  if (j.is_null()) GTEST_SKIP() << "python3-gpxpy missing (scripts/install-deps.sh)";
  EXPECT_EQ(j["version"], "1.1");
  const auto database = gannet::storage::Database::open(db().string());
  const auto telemetry = database.telemetry(1, -1e9, 1e9, 100000);
  ASSERT_EQ(j["tracks"]["estimated_track"].size(), telemetry.size());
  ASSERT_EQ(j["tracks"]["true_track"].size(), telemetry.size());
  const auto [lat, lon] = approx_lat_lon(38.7, -9.4, telemetry.back().true_n_m, telemetry.back().true_e_m);
  EXPECT_NEAR(j["tracks"]["true_track"].back()[1].get<double>(), lat, 1e-6);
  EXPECT_NEAR(j["tracks"]["true_track"].back()[0].get<double>(), lon, 1e-6);
  std::size_t boundaries = 0, events = 0;
  for (const auto& w : j["waypoints"]) {
    if (w["type"] == "step_boundary") ++boundaries;
    else if (w["type"].get<std::string>().rfind("event ", 0) == 0) ++events;
  }
  EXPECT_EQ(boundaries, 6u);  // one per step started (the log ends inside the last step)
  EXPECT_EQ(events, database.events_after(1, 0, 100000).size());
}

TEST_F(LogExportCli, CsvHasATrackRowPerSampleAndAnEventRowPerEvent) {
  const CliRun r = gannet("log export " + db().string() + " --format csv -o " + (*dir_ / "run.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = read_back("csv", *dir_ / "run.csv");
  const auto database = gannet::storage::Database::open(db().string());
  const auto telemetry = database.telemetry(1, -1e9, 1e9, 100000);
  EXPECT_EQ(j["counts"]["track"], telemetry.size());
  EXPECT_EQ(j["counts"]["event"], database.events_after(1, 0, 100000).size());
  EXPECT_EQ(j["counts"]["step_boundary"], 6);
  for (std::size_t i = 0; i < telemetry.size(); i += 50) {
    EXPECT_NEAR(j["track"][i][0].get<double>(), telemetry[i].est_n_m, 1e-3);
    const auto [lat, lon] = approx_lat_lon(38.7, -9.4, telemetry[i].est_n_m, telemetry[i].est_e_m);
    EXPECT_NEAR(j["track"][i][2].get<double>(), lat, 1e-7);
    EXPECT_NEAR(j["track"][i][3].get<double>(), lon, 1e-7);
  }
}

TEST(LogExportLocal, APlanWithoutOriginIsWrittenInLocalMetresAndSaysSo) {
  const auto dir = temp_dir("local");
  std::ofstream(dir / "local.json") << json{{"gannet_plan", 1}, {"name", "local"}, {"vehicle", "delfim"},
                                            {"steps", {{{"id", "out"}, {"do", "goto"}, {"to", {{"n", 60}, {"e", 20}}}, {"speed_mps", 1.5}}}}}
                                           .dump();
  const auto db = dir / "run.db";
  ASSERT_EQ(gannet("sim " + (dir / "local.json").string() + " --quiet --db " + db.string()).exit_code, 0);
  const CliRun r = gannet("log export " + db.string() + " --format geojson -o " + (dir / "run.geojson").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("local metres"), std::string::npos) << r.err;
  const auto doc = json::parse(read(dir / "run.geojson"));
  EXPECT_EQ(doc["gannet"]["frame"], "local_ned_m");
  EXPECT_NE(doc["gannet"]["frame_note"].get<std::string>().find("NOT longitude/latitude"), std::string::npos);
  const auto& est = doc["features"][1]["geometry"]["coordinates"];
  // [east, north] in metres (swapped or in degrees, these would be 40 m or more out): the last
  // 1 Hz estimate, up to a second before the arrival, within the 5 m arrival radius plus that
  // second at 1.5 m/s plus DELFIM's complementary-filter error (about 2 m).
  EXPECT_NEAR(est.back()[0].get<double>(), 20.0, 10.0);
  EXPECT_NEAR(est.back()[1].get<double>(), 60.0, 10.0);
  const CliRun gpx = gannet("log export " + db.string() + " --format gpx -o " + (dir / "run.gpx").string());
  EXPECT_EQ(gpx.exit_code, 2);
  EXPECT_NE(gpx.err.find("has no \"origin\""), std::string::npos) << gpx.err;
  EXPECT_FALSE(fs::exists(dir / "run.gpx"));
  fs::remove_all(dir);
}

TEST(LogExportErrors, BadArgumentsAreOneClearLine) {
  EXPECT_EQ(gannet("log export /nonexistent.db --format csv").exit_code, 2);
  const CliRun f = gannet("log export /nonexistent.db --format kml");
  EXPECT_EQ(f.exit_code, 64);
  EXPECT_NE(f.err.find("kml"), std::string::npos) << f.err;
}

}  // namespace
