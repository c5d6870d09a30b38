#include "gannet/drivers/vehicle_definition.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "gannet/math/angles.hpp"

#include "builtin_vehicles.hpp"

namespace gannet::drivers {
namespace {

using nlohmann::json;
using math::Diagnostic;
using math::Diagnostics;

constexpr std::string_view kFormat = "gannet-vehicle-1";

/// One accepted unit spelling and its factor to SI.
struct UnitFactor {
  std::string_view unit;
  double to_si;
};

/// A numeric field: where it lives, which units it accepts, its valid range (SI).
struct FieldSpec {
  std::string_view group;
  std::string_view key;
  std::vector<UnitFactor> units;  // first = canonical SI unit
  double min_si;
  double max_si;
  bool min_inclusive;
  double VehicleDefinition::*direct = nullptr;
  double math::HullCoefficients::*hull = nullptr;
  double ThrusterSpec::*thruster = nullptr;
  bool optional = false;  ///< may be left out (the member keeps its default)
  double math::BatterySpec::*battery = nullptr;
};

const std::vector<UnitFactor> kMass{{"kg", 1.0}};
const std::vector<UnitFactor> kInertia{{"kg*m^2", 1.0}, {"kg m^2", 1.0}, {"kg·m²", 1.0}};
const std::vector<UnitFactor> kLength{{"m", 1.0}};
const std::vector<UnitFactor> kSpeed{{"m/s", 1.0}, {"kn", math::kMetresPerSecondPerKnot}};
const std::vector<UnitFactor> kTime{{"s", 1.0}};
// 1 lbf = 4.4482216152605 N (exact by definition of the pound and standard gravity).
const std::vector<UnitFactor> kForce{{"N", 1.0}, {"lbf", 4.4482216152605}, {"kgf", 9.80665}};
const std::vector<UnitFactor> kForceRate{{"N/s", 1.0}, {"lbf/s", 4.4482216152605}, {"kgf/s", 9.80665}};
const std::vector<UnitFactor> kLinDamp{{"N*s/m", 1.0}};
const std::vector<UnitFactor> kQuadDamp{{"N*s^2/m^2", 1.0}};
const std::vector<UnitFactor> kCubicDamp{{"N*s^3/m^3", 1.0}};
const std::vector<UnitFactor> kYawLinDamp{{"N*m*s", 1.0}};
const std::vector<UnitFactor> kYawQuadDamp{{"N*m*s^2", 1.0}};
const std::vector<UnitFactor> kYawCubicDamp{{"N*m*s^3", 1.0}};
const std::vector<UnitFactor> kEnergy{{"J", 1.0}, {"Wh", math::kJoulesPerWattHour}, {"kWh", 1000.0 * math::kJoulesPerWattHour}};
const std::vector<UnitFactor> kPower{{"W", 1.0}, {"kW", 1000.0}};
const std::vector<UnitFactor> kFraction{{"1", 1.0}, {"%", 0.01}};

using HC = math::HullCoefficients;
using VD = VehicleDefinition;
using TS = ThrusterSpec;
using BS = math::BatterySpec;

const std::vector<FieldSpec>& field_specs() {
  // Ranges reject impossible values and obvious unit slips (a 0.7 kg or 7e6 kg boat); the
  // linear damping must be strictly positive or the model has no speed equilibrium.
  static const std::vector<FieldSpec> specs{
      {"hull", "mass", kMass, 0.0, 1e6, false, &VD::mass_kg},
      {"hull", "length", kLength, 0.0, 200.0, false, &VD::length_m},
      {"hull", "beam", kLength, 0.0, 100.0, false, &VD::beam_m},
      {"hull", "rated_max_speed", kSpeed, 0.0, 30.0, false, &VD::rated_max_speed_mps},
      {"hull", "max_operating_speed", kSpeed, 0.0, 30.0, false, &VD::max_operating_speed_mps, nullptr, nullptr, true},
      {"inertia", "m11", kMass, 0.0, 1e7, false, nullptr, &HC::m11_kg},
      {"inertia", "m22", kMass, 0.0, 1e7, false, nullptr, &HC::m22_kg},
      {"inertia", "m33", kInertia, 0.0, 1e9, false, nullptr, &HC::m33_kgm2},
      {"damping", "du", kLinDamp, 0.0, 1e7, false, nullptr, &HC::du},
      {"damping", "du2", kQuadDamp, 0.0, 1e7, true, nullptr, &HC::du2},
      {"damping", "du3", kCubicDamp, 0.0, 1e7, true, nullptr, &HC::du3},
      {"damping", "dv", kLinDamp, 0.0, 1e7, false, nullptr, &HC::dv},
      {"damping", "dv2", kQuadDamp, 0.0, 1e7, true, nullptr, &HC::dv2},
      {"damping", "dv3", kCubicDamp, 0.0, 1e7, true, nullptr, &HC::dv3},
      {"damping", "dr", kYawLinDamp, 0.0, 1e9, false, nullptr, &HC::dr},
      {"damping", "dr2", kYawQuadDamp, 0.0, 1e9, true, nullptr, &HC::dr2},
      {"damping", "dr3", kYawCubicDamp, 0.0, 1e9, true, nullptr, &HC::dr3},
      {"thrusters", "separation", kLength, 0.0, 100.0, false, nullptr, &HC::thruster_separation_m},
      {"thrusters", "max_forward", kForce, 0.0, 1e7, false, nullptr, nullptr, &TS::max_forward_n},
      {"thrusters", "max_reverse", kForce, 0.0, 1e7, true, nullptr, nullptr, &TS::max_reverse_n},
      {"thrusters", "time_constant", kTime, 0.0, 30.0, true, nullptr, nullptr, &TS::time_constant_s},
      {"thrusters", "max_rate", kForceRate, 0.0, 1e7, false, nullptr, nullptr, &TS::max_rate_nps, true},
      // "battery" is optional as a whole (no battery: no energy supervision); inside it the
      // capacity and hotel load are required, the rest have defaults (math/energy.hpp).
      {"battery", "capacity", kEnergy, 0.0, 1e10, false, nullptr, nullptr, nullptr, false, &BS::capacity_j},
      {"battery", "hotel_load", kPower, 0.0, 1e6, true, nullptr, nullptr, nullptr, false, &BS::hotel_w},
      {"battery", "reserve", kFraction, 0.0, 0.9, true, nullptr, nullptr, nullptr, true, &BS::reserve_fraction},
      {"battery", "propeller_diameter", kLength, 0.0, 10.0, false, nullptr, nullptr, nullptr, true, &BS::propeller_diameter_m},
      {"battery", "efficiency", kFraction, 0.0, 1.0, false, nullptr, nullptr, nullptr, true, &BS::efficiency},
      // "supervision" is optional as a whole, and so is each of its fields.
      {"supervision", "max_position_sigma", kLength, 0.0, 1000.0, false, &VD::max_position_sigma_m, nullptr, nullptr, true},
      {"supervision", "model_uncertainty", kFraction, 0.0, 0.5, false, &VD::model_uncertainty, nullptr, nullptr, true},
      // The navigation drivers' health (drivers/nav_health.hpp): window, rates, staleness.
      {"supervision", "driver_window", kTime, 1.0, 600.0, true, &VD::driver_window_s, nullptr, nullptr, true},
      {"supervision", "max_checksum_failures", kFraction, 0.0, 1.0, false, &VD::max_checksum_failures, nullptr, nullptr, true},
      {"supervision", "max_garbage", kFraction, 0.0, 1.0, false, &VD::max_garbage, nullptr, nullptr, true},
      {"supervision", "driver_stale", kTime, 0.0, 3600.0, true, &VD::driver_stale_s, nullptr, nullptr, true},
  };
  return specs;
}

std::string describe_units(const std::vector<UnitFactor>& units) {
  std::string out;
  for (const auto& u : units) {
    if (!out.empty()) out += ", ";
    out += '"';
    out += u.unit;
    out += '"';
  }
  return out;
}

std::string number_text(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

class Validator {
 public:
  explicit Validator(std::string source) : source_(std::move(source)) {}

  void add(std::string code, std::string pointer, std::string message) {
    diagnostics_.push_back({std::move(code), std::move(pointer), std::move(message), source_});
  }

  const Diagnostics& diagnostics() const { return diagnostics_; }
  Diagnostics take() { return std::move(diagnostics_); }

  void check_known_keys(const json& obj, const std::string& pointer,
                        const std::set<std::string>& known) {
    for (const auto& [key, value] : obj.items()) {
      if (!known.contains(key)) {
        add("vehicle.unknown_field", pointer + "/" + key,
            "unknown field \"" + key + "\" (misspelt? known fields: " + join(known) + ")");
      }
    }
  }

  bool require_object(const json& parent, const std::string& key, const std::string& pointer) {
    if (!parent.contains(key)) {
      add("vehicle.missing_field", pointer, "required object \"" + key + "\" is missing");
      return false;
    }
    if (!parent.at(key).is_object()) {
      add("vehicle.type", pointer, "must be an object");
      return false;
    }
    return true;
  }

  std::optional<std::string> string_field(const json& obj, const std::string& key, bool required) {
    const std::string pointer = "/" + key;
    if (!obj.contains(key)) {
      if (required) add("vehicle.missing_field", pointer, "required string \"" + key + "\" is missing");
      return std::nullopt;
    }
    if (!obj.at(key).is_string() || obj.at(key).get<std::string>().empty()) {
      add("vehicle.type", pointer, "must be a non-empty string");
      return std::nullopt;
    }
    return obj.at(key).get<std::string>();
  }

  /// Reads one {"value", "unit"} parameter, converting to SI; nullopt if invalid.
  std::optional<double> quantity(const json& group, const FieldSpec& spec) {
    const std::string pointer = "/" + std::string(spec.group) + "/" + std::string(spec.key);
    const std::string key(spec.key);
    if (!group.contains(key)) {
      if (spec.optional) return std::nullopt;
      add("vehicle.missing_field", pointer,
          "required parameter \"" + key + "\" is missing (unit " + describe_units(spec.units) + ")");
      return std::nullopt;
    }
    const json& q = group.at(key);
    if (!q.is_object()) {
      add("vehicle.type", pointer,
          "must be an object {\"value\": number, \"unit\": " + describe_units(spec.units) + "}");
      return std::nullopt;
    }
    check_known_keys(q, pointer, {"value", "unit", "note"});
    bool good = true;
    if (!q.contains("unit")) {
      add("vehicle.missing_field", pointer + "/unit",
          "unit is missing (expected " + describe_units(spec.units) + ")");
      good = false;
    }
    if (!q.contains("value")) {
      add("vehicle.missing_field", pointer + "/value", "value is missing");
      good = false;
    }
    if (!good) return std::nullopt;
    const json& unit = q.at("unit");
    const UnitFactor* factor = nullptr;
    if (unit.is_string()) {
      for (const auto& u : spec.units) {
        if (u.unit == unit.get<std::string>()) factor = &u;
      }
    }
    if (factor == nullptr) {
      add("vehicle.unit", pointer + "/unit",
          "unit " + unit.dump() + " is not accepted here (expected " + describe_units(spec.units) + ")");
      return std::nullopt;
    }
    const json& value = q.at("value");
    if (!value.is_number()) {
      add("vehicle.type", pointer + "/value", "must be a number, got " + value.dump());
      return std::nullopt;
    }
    const double raw = value.get<double>();
    const double si = raw * factor->to_si;
    const bool above_min = spec.min_inclusive ? si >= spec.min_si : si > spec.min_si;
    if (!std::isfinite(si) || !above_min || si > spec.max_si) {
      add("vehicle.range", pointer + "/value",
          "value " + number_text(raw) + " " + std::string(factor->unit) + " is out of range: must be " +
              (spec.min_inclusive ? ">= " : "> ") + number_text(spec.min_si) + " and <= " +
              number_text(spec.max_si) + " " + std::string(spec.units.front().unit));
      return std::nullopt;
    }
    return si;
  }

 private:
  static std::string join(const std::set<std::string>& keys) {
    std::string out;
    for (const auto& k : keys) {
      if (!out.empty()) out += ", ";
      out += k;
    }
    return out;
  }

  std::string source_;
  Diagnostics diagnostics_;
};

}  // namespace

double VehicleDefinition::model_max_speed_mps() const noexcept {
  return math::equilibrium_surge_speed(hull, 2.0 * thrusters.max_forward_n);
}

double VehicleDefinition::max_speed_mps() const noexcept {
  const double model = model_max_speed_mps();
  return max_operating_speed_mps > 0.0 ? std::min(model, max_operating_speed_mps) : model;
}

std::string VehicleLoadResult::error_text() const {
  std::string out;
  for (const auto& d : diagnostics) out += d.to_string() + "\n";
  return out;
}

VehicleLoadResult parse_vehicle_definition(std::string_view json_text, std::string_view source) {
  Validator v{std::string(source)};
  VehicleLoadResult result;
  json doc;
  try {
    doc = json::parse(json_text);
  } catch (const json::parse_error& e) {
    v.add("vehicle.syntax", "", std::string("not valid JSON: ") + e.what());
    result.diagnostics = v.take();
    return result;
  }
  if (!doc.is_object()) {
    v.add("vehicle.type", "", "a vehicle definition must be a JSON object");
    result.diagnostics = v.take();
    return result;
  }
  v.check_known_keys(doc, "", {"format", "name", "description", "source", "notes", "navigation", "hull",
                               "inertia", "damping", "thrusters", "battery", "supervision"});

  VehicleDefinition def;
  if (auto fmt = v.string_field(doc, "format", true); fmt && *fmt != kFormat) {
    v.add("vehicle.format", "/format",
          "unsupported format \"" + *fmt + "\" (expected \"" + std::string(kFormat) + "\")");
  }
  if (auto s = v.string_field(doc, "name", true)) def.name = *s;
  if (auto s = v.string_field(doc, "description", false)) def.description = *s;
  if (auto s = v.string_field(doc, "source", true)) def.source = *s;
  if (auto s = v.string_field(doc, "navigation", false)) {
    if (*s == "ekf") def.navigation = NavigationKind::CurrentEkf;
    else if (*s == "complementary") def.navigation = NavigationKind::Complementary;
    else v.add("vehicle.navigation", "/navigation", "unknown navigation \"" + *s + "\" (expected \"ekf\" or \"complementary\")");
  }
  if (doc.contains("notes")) {
    const json& notes = doc.at("notes");
    bool ok = notes.is_array();
    if (ok) {
      for (const auto& n : notes) ok = ok && n.is_string();
    }
    if (!ok) v.add("vehicle.type", "/notes", "must be an array of strings");
  }

  // Each group of quantities: the required ones must be objects; "supervision" and "battery"
  // may be left out as a whole. Known keys: the group's fields plus its extras.
  struct Group {
    const char* name;
    bool required;
    std::set<std::string> extra;
  };
  const Group groups[] = {{"damping", true, {}},     {"hull", true, {}},
                          {"inertia", true, {}},     {"thrusters", true, {}},
                          {"supervision", false, {"note"}}, {"battery", false, {"source", "note"}}};
  for (const Group& g : groups) {
    const std::string pointer = "/" + std::string(g.name);
    if (!g.required && !doc.contains(g.name)) continue;
    if (!v.require_object(doc, g.name, pointer)) continue;
    std::set<std::string> known = g.extra;
    for (const auto& spec : field_specs())
      if (spec.group == g.name) known.insert(std::string(spec.key));
    v.check_known_keys(doc.at(g.name), pointer, known);
  }
  if (doc.contains("battery") && doc.at("battery").is_object()) {
    const json& b = doc.at("battery");
    if (!b.contains("source") || !b.at("source").is_string() || b.at("source").get<std::string>().empty())
      v.add("vehicle.missing_field", "/battery/source",
            "required string \"source\" is missing: say where the battery's figures come from (or that they are an assumption)");
    else
      def.battery_source = b.at("source").get<std::string>();
  }
  for (const auto& spec : field_specs()) {
    const std::string group(spec.group);
    if (!doc.contains(group) || !doc.at(group).is_object()) continue;
    const auto value = v.quantity(doc.at(group), spec);
    if (!value) continue;
    if (spec.direct != nullptr) def.*spec.direct = *value;
    if (spec.hull != nullptr) def.hull.*spec.hull = *value;
    if (spec.thruster != nullptr) def.thrusters.*spec.thruster = *value;
    if (spec.battery != nullptr) def.battery.*spec.battery = *value;
  }

  if (v.diagnostics().empty()) {
    // Added mass and inertia are positive for a surface hull, so the model's masses cannot be
    // below the rigid-body mass: a smaller value is almost certainly a typo.
    if (def.hull.m11_kg < def.mass_kg) {
      v.add("vehicle.inconsistent", "/inertia/m11/value",
            "m11 (" + number_text(def.hull.m11_kg) + " kg) is below the hull mass (" +
                number_text(def.mass_kg) + " kg); m11 includes the rigid-body mass");
    }
    if (def.hull.m22_kg < def.mass_kg) {
      v.add("vehicle.inconsistent", "/inertia/m22/value",
            "m22 (" + number_text(def.hull.m22_kg) + " kg) is below the hull mass (" +
                number_text(def.mass_kg) + " kg); m22 includes the rigid-body mass");
    }
    if (def.hull.thruster_separation_m > def.beam_m) {
      v.add("vehicle.inconsistent", "/thrusters/separation/value",
            "thruster separation (" + number_text(def.hull.thruster_separation_m) +
                " m) exceeds the beam (" + number_text(def.beam_m) + " m)");
    }
  }

  result.diagnostics = v.take();
  if (result.diagnostics.empty()) result.vehicle = std::move(def);
  return result;
}

VehicleLoadResult load_vehicle_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    VehicleLoadResult r;
    r.diagnostics.push_back({"vehicle.io", "", "cannot open vehicle file", path});
    return r;
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_vehicle_definition(text.str(), path);
}

std::vector<std::string> builtin_vehicle_names() {
  std::vector<std::string> names;
  for (const auto& f : detail::builtin_vehicle_files()) names.emplace_back(f.name);
  return names;
}

std::string_view builtin_vehicle_json(std::string_view name) {
  for (const auto& f : detail::builtin_vehicle_files()) {
    if (f.name == name) return f.json;
  }
  return {};
}

VehicleLoadResult load_builtin_vehicle(std::string_view name) {
  for (const auto& f : detail::builtin_vehicle_files()) {
    if (f.name == name) return parse_vehicle_definition(f.json, f.path);
  }
  VehicleLoadResult r;
  std::string known;
  for (const auto& n : builtin_vehicle_names()) known += (known.empty() ? "" : ", ") + n;
  r.diagnostics.push_back({"vehicle.unknown", "", "no built-in vehicle \"" + std::string(name) +
                                                      "\" (built-in: " + known + ")",
                           "builtin"});
  return r;
}

VehicleLoadResult resolve_vehicle(const std::string& name_or_path) {
  if (!builtin_vehicle_json(name_or_path).empty()) return load_builtin_vehicle(name_or_path);
  if (name_or_path.find('/') == std::string::npos && name_or_path.find('.') == std::string::npos) {
    return load_builtin_vehicle(name_or_path);
  }
  return load_vehicle_file(name_or_path);
}

}  // namespace gannet::drivers
