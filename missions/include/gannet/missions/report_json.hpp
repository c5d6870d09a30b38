#pragma once
// JSON views of a checked plan, shared by `gannet plan check --json`, `gannet sim` and the
// vehicle API (docs/api.md): the check report and the geometry the map draws.

#include <nlohmann/json.hpp>

#include "gannet/missions/checker.hpp"

namespace gannet::missions {

/// `gannet plan check --json`'s object: validity, verification verdict, every error and
/// warning as {code, pointer, message}, stats and the expanded steps (survey grids with their
/// generated waypoints).
[[nodiscard]] nlohmann::json check_report_json(const CheckReport& report);

/// Diagnostics as [{code, pointer, message}].
[[nodiscard]] nlohmann::json diagnostics_json(const Diagnostics& diagnostics);

/// What a map draws of a plan (docs/api.md, GEOMETRY): origin, start, every step's path
/// (generated survey lines included) and area, geofence and obstacles, in local NED metres.
[[nodiscard]] nlohmann::json plan_geometry_json(const Plan& plan);

}  // namespace gannet::missions
