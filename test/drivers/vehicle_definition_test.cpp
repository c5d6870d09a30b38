#include "gannet/drivers/vehicle_definition.hpp"

#include <fstream>

#include <gtest/gtest.h>

#include <tuple>
#include <vector>
#include <nlohmann/json.hpp>

namespace gannet::drivers {
namespace {

using nlohmann::json;

json morvarid_json() { return json::parse(builtin_vehicle_json("morvarid")); }

VehicleLoadResult parse(const json& j) { return parse_vehicle_definition(j.dump(), "test.json"); }

/// The single diagnostic a broken file must produce (one rule per test).
math::Diagnostic only(const VehicleLoadResult& r) {
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.diagnostics.size(), 1u) << r.error_text();
  return r.diagnostics.empty() ? math::Diagnostic{} : r.diagnostics.front();
}

TEST(VehicleDefinition, BuiltinsLoadAndMatchReferenceFigures) {
  for (const auto& name : builtin_vehicle_names()) {
    const auto r = load_builtin_vehicle(name);
    ASSERT_TRUE(r.ok()) << name << "\n" << r.error_text();
    EXPECT_EQ(r.vehicle->name, name);
    EXPECT_FALSE(r.vehicle->source.empty());
  }
  const auto m = load_builtin_vehicle("morvarid").vehicle.value();
  EXPECT_DOUBLE_EQ(m.hull.m11_kg, 735.0);
  EXPECT_DOUBLE_EQ(m.hull.m11_kg / m.hull.du, 10.0);  // REFERENCE.md §2.1 ratios
  EXPECT_DOUBLE_EQ(m.hull.m22_kg / m.hull.dv, 5.0);
  EXPECT_DOUBLE_EQ(m.hull.m33_kgm2 / m.hull.dr, 2.0);
  EXPECT_NEAR(m.model_max_speed_mps(), 3.8, 0.01);
}

TEST(VehicleDefinition, DelfimTopSpeedIsFiveKnots) {
  // The file's thrust limit is chosen so that the model reaches 5 kn (REFERENCE.md §1):
  // 94 N was rounded from 94.03 N, which moves the speed by < 0.5 mm/s.
  const auto d = load_builtin_vehicle("delfim").vehicle.value();
  EXPECT_NEAR(d.model_max_speed_mps(), d.rated_max_speed_mps, 0.005);
}

TEST(VehicleDefinition, OtterTopSpeedIsSixKnots) {
  // MSS defines Xu from Umax = 6 kn at full bollard thrust; 12.2 kgf reproduces it within 1 %.
  const auto o = load_builtin_vehicle("otter").vehicle.value();
  EXPECT_NEAR(o.model_max_speed_mps(), o.rated_max_speed_mps, 0.01 * o.rated_max_speed_mps);
}

TEST(VehicleDefinition, ConvertsUnitsOnce) {
  json j = morvarid_json();
  j["thrusters"]["max_forward"] = {{"value", 100}, {"unit", "lbf"}};
  j["hull"]["rated_max_speed"] = {{"value", 5}, {"unit", "kn"}};
  const auto r = parse(j);
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_NEAR(r.vehicle->thrusters.max_forward_n, 444.822, 1e-3);
  EXPECT_NEAR(r.vehicle->rated_max_speed_mps, 2.5722, 1e-4);
}

TEST(VehicleDefinition, RejectsMissingParameter) {
  json j = morvarid_json();
  j["inertia"].erase("m22");
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.missing_field");
  EXPECT_EQ(d.pointer, "/inertia/m22");
  EXPECT_EQ(d.source, "test.json");
}

TEST(VehicleDefinition, RejectsWrongUnit) {
  json j = morvarid_json();
  j["inertia"]["m11"]["unit"] = "lb";
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.unit");
  EXPECT_EQ(d.pointer, "/inertia/m11/unit");
  EXPECT_NE(d.message.find("\"kg\""), std::string::npos) << d.message;
}

TEST(VehicleDefinition, RejectsMissingUnit) {
  json j = morvarid_json();
  j["damping"]["du"].erase("unit");
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.missing_field");
  EXPECT_EQ(d.pointer, "/damping/du/unit");
}

TEST(VehicleDefinition, RejectsNonNumericValue) {
  json j = morvarid_json();
  j["damping"]["dv"]["value"] = "290";
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.type");
  EXPECT_EQ(d.pointer, "/damping/dv/value");
}

TEST(VehicleDefinition, RejectsOutOfRangeValue) {
  json j = morvarid_json();
  j["damping"]["dr"]["value"] = 0.0;  // no yaw equilibrium without linear damping
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.range");
  EXPECT_EQ(d.pointer, "/damping/dr/value");
}

TEST(VehicleDefinition, RejectsNegativeQuadraticDamping) {
  json j = morvarid_json();
  j["damping"]["du2"]["value"] = -1.0;
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.range");
  EXPECT_EQ(d.pointer, "/damping/du2/value");
}

TEST(VehicleDefinition, RejectsUnknownField) {
  json j = morvarid_json();
  j["thrusters"]["max_foward"] = j["thrusters"]["max_forward"];  // typo
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.unknown_field");
  EXPECT_EQ(d.pointer, "/thrusters/max_foward");
}

TEST(VehicleDefinition, NavigationDefaultsToTheEkfAndAcceptsComplementary) {
  json j = morvarid_json();
  ASSERT_FALSE(j.contains("navigation"));
  EXPECT_EQ(parse(j).vehicle.value().navigation, NavigationKind::CurrentEkf);
  j["navigation"] = "complementary";
  EXPECT_EQ(parse(j).vehicle.value().navigation, NavigationKind::Complementary);
  // Every shipped vehicle flies the EKF (DELFIM's complementary filter is a selectable reference).
  for (const char* name : {"morvarid", "delfim", "otter"})
    EXPECT_EQ(load_builtin_vehicle(name).vehicle.value().navigation, NavigationKind::CurrentEkf) << name;
}

TEST(VehicleDefinition, RejectsUnknownNavigation) {
  json j = morvarid_json();
  j["navigation"] = "kalman";
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.navigation");
  EXPECT_EQ(d.pointer, "/navigation");
}

TEST(VehicleDefinition, ThrusterRateLimitIsOptionalAndConverted) {
  json j = morvarid_json();
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().thrusters.max_rate_nps, 220.0);
  j["thrusters"].erase("max_rate");
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().thrusters.max_rate_nps, 0.0);  // no limit
  j["thrusters"]["max_rate"] = {{"value", 10.0}, {"unit", "kgf/s"}};
  EXPECT_NEAR(parse(j).vehicle.value().thrusters.max_rate_nps, 98.0665, 1e-9);
  j["thrusters"]["max_rate"] = {{"value", 10.0}, {"unit", "N"}};
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.unit");
  EXPECT_EQ(d.pointer, "/thrusters/max_rate/unit");
}

TEST(VehicleDefinition, BatteryIsOptionalConvertedAndNeedsItsSource) {
  json j = morvarid_json();
  const auto b = parse(j).vehicle.value().battery;
  EXPECT_DOUBLE_EQ(b.capacity_j, 8.0 * 3.6e6);  // seed 000 §2.1: 8 kWh
  EXPECT_DOUBLE_EQ(b.hotel_w, 80.0);
  EXPECT_DOUBLE_EQ(b.reserve_fraction, 0.15);  // given in %
  EXPECT_FALSE(parse(j).vehicle.value().battery_source.empty());
  j["battery"]["capacity"] = {{"value", 500}, {"unit", "Wh"}};
  j["battery"].erase("reserve");
  j["battery"].erase("efficiency");
  const auto d = parse(j).vehicle.value().battery;
  EXPECT_DOUBLE_EQ(d.capacity_j, 1.8e6);
  EXPECT_DOUBLE_EQ(d.reserve_fraction, 0.1);  // defaults
  EXPECT_DOUBLE_EQ(d.efficiency, 0.5);
  j.erase("battery");
  EXPECT_FALSE(parse(j).vehicle.value().battery.present());  // no battery: not supervised

  j = morvarid_json();
  j["battery"].erase("source");
  EXPECT_EQ(only(parse(j)).pointer, "/battery/source");
  j = morvarid_json();
  j["battery"]["efficiency"] = {{"value", 120}, {"unit", "%"}};
  EXPECT_EQ(only(parse(j)).pointer, "/battery/efficiency/value");
  j = morvarid_json();
  j["battery"]["capacity"] = {{"value", 8}, {"unit", "Ah"}};
  const auto unit = only(parse(j));
  EXPECT_EQ(unit.pointer, "/battery/capacity/unit");
  EXPECT_NE(unit.message.find("kWh"), std::string::npos) << unit.message;
  j = morvarid_json();
  j["battery"].erase("capacity");
  EXPECT_EQ(only(parse(j)).pointer, "/battery/capacity");
  j = morvarid_json();
  j["battery"]["voltage"] = {{"value", 24}, {"unit", "V"}};
  EXPECT_EQ(only(parse(j)).code, "vehicle.unknown_field");
}

TEST(VehicleDefinition, NavigationLimitIsOptional) {
  json j = morvarid_json();
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().max_position_sigma_m, 5.0);
  j["supervision"] = {{"max_position_sigma", {{"value", 12}, {"unit", "m"}}}};
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().max_position_sigma_m, 12.0);
  j["supervision"]["max_heading_sigma"] = {{"value", 5}, {"unit", "deg"}};
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.unknown_field");
  EXPECT_EQ(d.pointer, "/supervision/max_heading_sigma");
}

TEST(VehicleDefinition, DriverHealthThresholdsAreOptionalWithUnitsAndRanges) {
  json j = morvarid_json();
  const auto d = parse(j).vehicle.value();
  EXPECT_DOUBLE_EQ(d.driver_window_s, 10.0);
  EXPECT_DOUBLE_EQ(d.max_checksum_failures, 0.2);
  EXPECT_DOUBLE_EQ(d.max_garbage, 0.5);
  EXPECT_DOUBLE_EQ(d.driver_stale_s, 0.0);
  j["supervision"] = {{"driver_window", {{"value", 30}, {"unit", "s"}}},
                      {"max_checksum_failures", {{"value", 5}, {"unit", "%"}}},
                      {"max_garbage", {{"value", 0.25}, {"unit", "1"}}},
                      {"driver_stale", {{"value", 2.5}, {"unit", "s"}}}};
  const auto v = parse(j).vehicle.value();
  EXPECT_DOUBLE_EQ(v.driver_window_s, 30.0);
  EXPECT_DOUBLE_EQ(v.max_checksum_failures, 0.05);
  EXPECT_DOUBLE_EQ(v.max_garbage, 0.25);
  EXPECT_DOUBLE_EQ(v.driver_stale_s, 2.5);
  for (const auto& [key, value, unit] : std::vector<std::tuple<std::string, double, std::string>>{
           {"driver_window", 0.5, "s"}, {"max_checksum_failures", 0, "%"}, {"max_garbage", 120, "%"}, {"driver_stale", -1, "s"}}) {
    json bad = morvarid_json();
    bad["supervision"] = {{key, {{"value", value}, {"unit", unit}}}};
    const auto e = only(parse(bad));
    EXPECT_EQ(e.code, "vehicle.range") << key;
    EXPECT_EQ(e.pointer, "/supervision/" + key + "/value") << key;
  }
  json unit = morvarid_json();
  unit["supervision"] = {{"driver_stale", {{"value", 3}, {"unit", "ms"}}}};
  EXPECT_EQ(only(parse(unit)).pointer, "/supervision/driver_stale/unit");
}

TEST(VehicleDefinition, ModelUncertaintyIsOptionalInPercentOrAFraction) {
  json j = morvarid_json();
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().model_uncertainty, 0.005);
  j["supervision"] = {{"model_uncertainty", {{"value", 2}, {"unit", "%"}}}};
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().model_uncertainty, 0.02);
  j["supervision"]["model_uncertainty"] = {{"value", 0.03}, {"unit", "1"}};
  EXPECT_DOUBLE_EQ(parse(j).vehicle.value().model_uncertainty, 0.03);
}

TEST(VehicleDefinition, RejectsModelUncertaintyOutOfRange) {
  json j = morvarid_json();
  j["supervision"] = {{"model_uncertainty", {{"value", 0}, {"unit", "%"}}}};  // no model is exact
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.range");
  EXPECT_EQ(d.pointer, "/supervision/model_uncertainty/value");
  j["supervision"]["model_uncertainty"]["value"] = 60;
  EXPECT_EQ(only(parse(j)).code, "vehicle.range");
}

TEST(VehicleDefinition, RejectsMassBelowHullMass) {
  json j = morvarid_json();
  j["inertia"]["m11"]["value"] = 600;  // below the 700 kg hull
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.inconsistent");
  EXPECT_EQ(d.pointer, "/inertia/m11/value");
}

TEST(VehicleDefinition, RejectsThrustersWiderThanHull) {
  json j = morvarid_json();
  j["thrusters"]["separation"]["value"] = 3.0;
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.inconsistent");
  EXPECT_EQ(d.pointer, "/thrusters/separation/value");
}

TEST(VehicleDefinition, RejectsMissingSource) {
  json j = morvarid_json();
  j.erase("source");
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.missing_field");
  EXPECT_EQ(d.pointer, "/source");
}

TEST(VehicleDefinition, RejectsWrongFormat) {
  json j = morvarid_json();
  j["format"] = "gannet-vehicle-9";
  const auto d = only(parse(j));
  EXPECT_EQ(d.code, "vehicle.format");
}

TEST(VehicleDefinition, RejectsBadJson) {
  const auto r = parse_vehicle_definition("{\"name\": ", "bad.json");
  const auto d = only(r);
  EXPECT_EQ(d.code, "vehicle.syntax");
  EXPECT_EQ(d.source, "bad.json");
}

TEST(VehicleDefinition, ReportsEveryProblemAtOnce) {
  json j = morvarid_json();
  j["inertia"].erase("m22");
  j["damping"]["du"]["unit"] = "N";
  j["thrusters"]["time_constant"]["value"] = -1;
  const auto r = parse(j);
  ASSERT_EQ(r.diagnostics.size(), 3u) << r.error_text();
}

TEST(VehicleDefinition, FileErrorsNameTheFile) {
  const std::string path = ::testing::TempDir() + "gannet_bad_vehicle.json";
  json j = morvarid_json();
  j["hull"]["mass"]["value"] = -5;
  std::ofstream(path) << j.dump(2);
  const auto r = load_vehicle_file(path);
  const auto d = only(r);
  EXPECT_EQ(d.source, path);
  EXPECT_NE(r.error_text().find(path + ": /hull/mass/value: "), std::string::npos) << r.error_text();

  const auto missing = load_vehicle_file(path + ".nope");
  EXPECT_EQ(only(missing).code, "vehicle.io");
}

TEST(VehicleDefinition, ResolvesNamesAndPaths) {
  EXPECT_TRUE(resolve_vehicle("delfim").ok());
  const auto unknown = resolve_vehicle("titanic");
  EXPECT_EQ(only(unknown).code, "vehicle.unknown");
  const std::string path = ::testing::TempDir() + "gannet_copy.json";
  std::ofstream(path) << builtin_vehicle_json("otter");
  EXPECT_TRUE(resolve_vehicle(path).ok());
}

}  // namespace
}  // namespace gannet::drivers
