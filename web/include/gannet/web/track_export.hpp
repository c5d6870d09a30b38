#pragma once
// A run out to GIS: its true and estimated tracks, step boundaries and events as GeoJSON
// (RFC 7946), GPX 1.1 or CSV, shared by `gannet log export` and GET /api/runs/{id}/export.
// Positions are placed on WGS-84 through the plan's origin (GeographicLib LocalCartesian, the
// same transformation the plan parser uses); a plan without an origin is written in local NED
// metres and the file says so (GPX has no such frame: it is refused).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/storage/records.hpp"

namespace gannet::web {

enum class TrackFormat : std::uint8_t { GeoJson, Gpx, Csv };

/// "geojson" | "gpx" | "csv"; nullopt otherwise.
[[nodiscard]] std::optional<TrackFormat> parse_track_format(std::string_view name) noexcept;
/// MIME type of the format (application/geo+json, application/gpx+xml, text/csv).
[[nodiscard]] const char* track_mime_type(TrackFormat f) noexcept;
/// File name suffix without the dot.
[[nodiscard]] const char* track_extension(TrackFormat f) noexcept;

/// Everything an export needs about one run.
struct RunTrack {
  storage::RunRecord run;
  std::string plan_name;
  std::optional<double> origin_lat_deg, origin_lon_deg;  ///< from the plan; none: local metres
  std::vector<storage::TelemetryRecord> telemetry;        ///< by time
  std::vector<storage::EventRecord> events;               ///< by seq
};

/// The plan's origin from its JSON text (the "origin" member); nullopt if it has none.
[[nodiscard]] std::optional<std::pair<double, double>> plan_origin(std::string_view plan_json);

/// The file text, or an error message (GPX of a plan without an origin).
struct TrackFile {
  std::string text;
  std::string error;
  [[nodiscard]] bool ok() const noexcept { return error.empty(); }
};

/// Writes the export. Allocates; any thread. Events are placed on the tracks by linear
/// interpolation of the telemetry at their mission time (the log's telemetry rate bounds the
/// error: ~1 m at 1 Hz and 1 m/s); step boundaries are the samples where the step changes.
[[nodiscard]] TrackFile export_track(const RunTrack& track, TrackFormat format);

}  // namespace gannet::web
