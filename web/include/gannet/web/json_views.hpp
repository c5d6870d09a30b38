#pragma once
// The JSON shapes of docs/api.md, built from (and, for the shore's mirror, read back into) the
// runtime and storage types. Degrees and knots appear only here (STYLE.md: units at the edge).

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "gannet/missions/plan.hpp"
#include "gannet/primitives/primitive.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/storage/records.hpp"

namespace gannet::web {

/// Heading in radians (any range) -> degrees in [0, 360).
[[nodiscard]] double heading_deg(double heading_rad) noexcept;

/// EVENT. `detail_json` is parsed (an empty or unparsable detail becomes {} or the raw text).
[[nodiscard]] nlohmann::json event_json(const storage::EventRecord& e);
/// EVENT -> record; nullopt if a required field is missing or mistyped.
[[nodiscard]] std::optional<storage::EventRecord> event_from_json(const nlohmann::json& j);

/// TELEMETRY from a run-log row (NaN true state -> "true": null).
[[nodiscard]] nlohmann::json telemetry_json(const storage::TelemetryRecord& t);
/// TELEMETRY -> run-log row; nullopt if mistyped.
[[nodiscard]] std::optional<storage::TelemetryRecord> telemetry_from_json(const nlohmann::json& j);
/// TELEMETRY from the live loop snapshot (no true state unless `simulated`).
/// The contact task's tracks of a snapshot: [{id, name, position {n, e}, cog_deg, sog_mps,
/// length_m, range_m, cpa_m, tcpa_s, age_s, warning}] (GET /api/status "contacts", telemetry).
[[nodiscard]] nlohmann::json contacts_json(const runtime::LoopSnapshot& s);
[[nodiscard]] nlohmann::json loop_telemetry_json(const runtime::LoopSnapshot& s, bool simulated);

/// GET /api/status.
[[nodiscard]] nlohmann::json status_json(const runtime::VehicleStatus& s);
/// One entry of GET /api/runs.
[[nodiscard]] nlohmann::json run_json(const storage::RunRecord& r);
/// GET /api/net (DOT with the marking).
[[nodiscard]] nlohmann::json net_json(const runtime::NetView& view);
/// GET /api/primitives: every kind of `registry` with its parameter schema (the single source
/// the UI's step forms are generated from).
[[nodiscard]] nlohmann::json primitives_json(const primitives::PrimitiveRegistry& registry);

}  // namespace gannet::web
