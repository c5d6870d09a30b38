#pragma once
// A vehicle definition: the coefficients of the REFERENCE.md §2.1 model plus thruster
// limits, read from a JSON file that users can copy and edit (drivers/vehicles/*.json).
//
// File format ("format": "gannet-vehicle-1"): every physical parameter is an object
// {"value": <number>, "unit": "<unit>"} (optionally "note"); accepted units are listed per
// field in vehicle_definition.cpp and converted to SI once, here. Loading validates every
// field and returns all problems at once, each naming the file and the JSON pointer.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/math/diagnostic.hpp"
#include "gannet/math/energy.hpp"
#include "gannet/math/maneuvering_model.hpp"

namespace gannet::drivers {

using ThrusterSpec = math::ThrusterSpec;

/// A validated vehicle definition, SI units.
/// The navigation filter that gives guidance its position and current (`"navigation"` in the
/// file): the EKF with current states (REFERENCE.md §2.2 plus a random-walk current, the
/// default), or the DELFIM complementary filter of §1.1 for position and current with the
/// 6-state EKF for heading, rates and water velocity (the reference design).
enum class NavigationKind : std::uint8_t { CurrentEkf, Complementary };

struct VehicleDefinition {
  std::string name;
  std::string description;
  std::string source;       ///< where the figures come from (required in the file)
  double mass_kg = 0.0;
  double length_m = 0.0;
  double beam_m = 0.0;
  double rated_max_speed_mps = 0.0;  ///< the builder's figure; informative only
  /// The fastest the vehicle may be commanded (`hull.max_operating_speed`, optional; 0: the
  /// model's top speed): where the heading stays controllable, for a hull that is directionally
  /// unstable at speed.
  double max_operating_speed_mps = 0.0;
  math::HullCoefficients hull;
  ThrusterSpec thrusters;
  NavigationKind navigation = NavigationKind::CurrentEkf;
  /// The battery and propulsion efficiency (`"battery"`, optional: capacity 0 when absent, and
  /// then nothing supervises energy); `battery_source` says where its figures come from.
  math::BatterySpec battery;
  std::string battery_source;
  /// Navigation is degraded when the position's 1 σ exceeds this (`"supervision":
  /// {"max_position_sigma"}`, optional).
  double max_position_sigma_m = 5.0;
  /// What the manoeuvring model leaves out, as a fraction of the thrusters' force authority in
  /// each axis (`"supervision": {"model_uncertainty"}`, optional): the actuator monitor's
  /// process noise (tasks::FadingFilterTask::process_noise_for).
  double model_uncertainty = 0.005;
  /// The navigation drivers' health (drivers::NavHealthParams; `"supervision"`, each optional):
  /// the sliding window of the rates (`driver_window`, 1..600 s), the fraction of its sentences
  /// failing their checksum (`max_checksum_failures`, (0, 1]) and of its bytes forming no
  /// sentence (`max_garbage`, (0, 1]) above which a driver is degraded, and how long without a
  /// sample (a fix, for a position source) it may go (`driver_stale`; 0: five of its own
  /// intervals, at least 1 s). A driver's own `params.stale_s` in the vehicle config wins.
  double driver_window_s = 10.0;
  double max_checksum_failures = 0.2;
  double max_garbage = 0.5;
  double driver_stale_s = 0.0;

  /// The model's own top speed: equilibrium surge speed at full forward thrust on both.
  double model_max_speed_mps() const noexcept;
  /// The top speed plans, guidance and the checker use: the model's, or the operating limit
  /// when the file sets a lower one.
  double max_speed_mps() const noexcept;
};

/// Result of loading: `vehicle` is set iff `diagnostics` is empty.
struct VehicleLoadResult {
  std::optional<VehicleDefinition> vehicle;
  math::Diagnostics diagnostics;
  bool ok() const noexcept { return vehicle.has_value(); }
  /// All diagnostics, one per line.
  std::string error_text() const;
};

/// Parses and validates a vehicle definition; `source` names the document in diagnostics.
VehicleLoadResult parse_vehicle_definition(std::string_view json_text, std::string_view source);

/// Reads and validates a vehicle file. A missing/unreadable file is a diagnostic too.
VehicleLoadResult load_vehicle_file(const std::string& path);

/// Names of the built-in definitions ("morvarid", "delfim", "otter").
std::vector<std::string> builtin_vehicle_names();

/// Loads a built-in definition by name (its source is "drivers/vehicles/<name>.json").
VehicleLoadResult load_builtin_vehicle(std::string_view name);

/// The built-in definition's JSON text, or empty if there is none by that name.
std::string_view builtin_vehicle_json(std::string_view name);

/// `NAME` of a built-in vehicle, else a path to a vehicle file (the CLI's --vehicle).
VehicleLoadResult resolve_vehicle(const std::string& name_or_path);

}  // namespace gannet::drivers
