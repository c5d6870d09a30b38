#pragma once
// Checked plans on their vehicle, for the closed-loop runtime tests.

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/runtime/mission_runner.hpp"
#include "gannet/runtime/vehicle.hpp"

namespace gannet::test {

inline const std::filesystem::path kExamples = std::filesystem::path(GANNET_SOURCE_DIR) / "missions" / "examples";

/// A plan checked against the vehicle it names.
struct Loaded {
  missions::CheckReport check;
  drivers::VehicleDefinition vehicle;
};

inline Loaded load(const std::string& text) {
  Loaded l;
  const missions::VehicleLookup lookup = [&](const std::string& name) -> std::optional<missions::VehicleLimits> {
    const auto r = drivers::resolve_vehicle(name);
    if (!r.ok()) return std::nullopt;
    l.vehicle = *r.vehicle;
    return runtime::vehicle_limits(*r.vehicle);
  };
  l.check = missions::check_plan(text, "test.json", lookup);
  return l;
}

inline std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The simulation options of a run of `l` with `seed` (the plan's estimates for progress).
inline runtime::SimOptions options_for(const Loaded& l, std::uint64_t seed = 1) {
  runtime::SimOptions o;
  o.seed = seed;
  o.planned_length_m = l.check.stats.length_m;
  o.planned_duration_s = l.check.stats.duration_s;
  return o;
}

}  // namespace gannet::test
