#pragma once
// QGroundControl `.plan` files (QGC's documented JSON plan format: fileType "Plan", mission
// items, geoFence, rallyPoints) to and from Gannet plans (format 1, docs/plans.md); the mapping
// is tabled in docs/exchange.md.
//
// Import maps what has an equivalent and reports everything else as a warning with the QGC
// item's JSON pointer (altitude, camera triggering, commands Gannet has no primitive for), so
// nothing is dropped silently; a malformed file is an error with its pointer and nothing is
// produced. Export writes the subset that maps back. Both are pure functions of their input:
// no I/O, no globals; they allocate and may be called from any thread.

#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "gannet/math/diagnostic.hpp"
#include "gannet/missions/plan.hpp"

namespace gannet::missions {

/// How an import fills what a QGC file does not say.
struct QgcImportOptions {
  std::string name;                 ///< plan name; "" = "qgc-import"
  std::string vehicle = "delfim";   ///< the plan's "vehicle"
  /// The vehicle's top speed, m/s: faster QGC speeds are clamped to it (with a warning).
  std::optional<double> max_speed_mps;
  /// Speed before any DO_CHANGE_SPEED when the file's mission has no positive cruiseSpeed, m/s.
  double default_speed_mps = 1.0;
  /// LOITER_UNLIM never ends; it becomes a station_keep of this many seconds (with a warning).
  double loiter_unlimited_s = 3600.0;
};

/// A conversion's result. `plan` is meaningful only when `errors` is empty.
struct QgcConversion {
  nlohmann::json plan;
  Diagnostics errors;    ///< codes `qgc.*`; pointers into the input document
  Diagnostics warnings;  ///< what has no equivalent, each at its pointer in the input
  [[nodiscard]] bool ok() const noexcept { return errors.empty(); }
};

/// QGC `.plan` text -> Gannet plan JSON. Mapped: SimpleItem NAV_WAYPOINT (16) to goto (hold
/// time to a station_keep after it), LOITER_UNLIM (17) and LOITER_TIME (19) to station_keep,
/// RETURN_TO_LAUNCH (20) to a goto home, DO_JUMP (177) to a repeat of the items it jumps back
/// over (repeat count + 1 passes), DO_CHANGE_SPEED (178) to the speed of the following steps;
/// ComplexItem "survey" to survey_grid (Refly90Degrees to a second, crossing survey); geoFence
/// inclusion polygon (or circle) to limits.geofence, exclusion polygons and circles to
/// obstacles (a polygon by its enclosing circle); the first rally point to an on_abort goto;
/// plannedHomePosition to the origin and start.
[[nodiscard]] QgcConversion import_qgc_plan(std::string_view text, std::string_view source,
                                            const QgcImportOptions& options = {});

/// Gannet plan -> QGC `.plan` JSON. `plan_json` must be a plan whose check found no errors,
/// and `checked` its parsed plan (survey grids carry their generated path, written as the
/// survey's Items so QGC shows what Gannet flies). Exported: goto and follow_path as
/// waypoints, station_keep as LOITER_TIME, speeds as DO_CHANGE_SPEED, repeat as DO_JUMP,
/// survey_grid as a survey, the geofence, obstacles as exclusion circles, on_abort gotos as
/// rally points. Everything else is a warning at its pointer in the plan; a plan without an
/// origin is an error (QGC plans are geodetic).
[[nodiscard]] QgcConversion export_qgc_plan(const nlohmann::json& plan_json, const Plan& checked);

}  // namespace gannet::missions
