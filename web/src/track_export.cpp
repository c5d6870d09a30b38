#include "gannet/web/track_export.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <sstream>

#include "gannet/math/geodesy.hpp"

namespace gannet::web {

namespace {

using nlohmann::json;

constexpr double kDeg = std::numbers::pi / 180.0;

double heading_deg_of(double rad) {
  double d = std::fmod(rad / kDeg, 360.0);
  return d < 0 ? d + 360.0 : d;
}

double round_to(double v, double unit) { return std::round(v / unit) * unit; }

/// A position both ways: local metres and, with an origin, WGS-84.
struct Place {
  double n = 0, e = 0;
  bool geodetic = false;
  double lat = 0, lon = 0;
};

class Frame {
 public:
  explicit Frame(const RunTrack& t) {
    if (t.origin_lat_deg && t.origin_lon_deg)
      plane_.emplace(math::GeodeticPosition{*t.origin_lat_deg * kDeg, *t.origin_lon_deg * kDeg, 0.0});
  }
  [[nodiscard]] bool geodetic() const { return plane_.has_value(); }
  [[nodiscard]] Place place(double n, double e) const {
    Place p{n, e};
    if (plane_) {
      const auto g = plane_->to_geodetic(math::Vec3(n, e, 0.0));
      p.geodetic = true;
      p.lat = g.lat_rad / kDeg;
      p.lon = g.lon_rad / kDeg;
    }
    return p;
  }
  /// GeoJSON coordinates: [lon, lat] (degrees, 1e-8 ≈ 1 mm) or [east, north] metres.
  [[nodiscard]] json coordinates(const Place& p) const {
    if (p.geodetic) return json::array({round_to(p.lon, 1e-8), round_to(p.lat, 1e-8)});
    return json::array({round_to(p.e, 1e-3), round_to(p.n, 1e-3)});
  }

 private:
  std::optional<math::LocalTangentPlane> plane_;
};

bool has_true(const storage::TelemetryRecord& r) { return std::isfinite(r.true_n_m) && std::isfinite(r.true_e_m); }
bool has_est(const storage::TelemetryRecord& r) { return std::isfinite(r.est_n_m) && std::isfinite(r.est_e_m); }

/// Where the vehicle was (estimated and true) at mission time t, by linear interpolation.
struct Located {
  std::optional<std::pair<double, double>> est, truth;
};

Located locate(const std::vector<storage::TelemetryRecord>& tel, double t) {
  Located out;
  if (tel.empty()) return out;
  std::size_t i = 0;
  while (i + 1 < tel.size() && tel[i + 1].sim_time_s <= t) ++i;
  const auto& a = tel[i];
  const auto& b = i + 1 < tel.size() ? tel[i + 1] : tel[i];
  const double span = b.sim_time_s - a.sim_time_s;
  const double w = span > 0 ? std::clamp((t - a.sim_time_s) / span, 0.0, 1.0) : 0.0;
  if (has_est(a) && has_est(b))
    out.est = {{a.est_n_m + w * (b.est_n_m - a.est_n_m), a.est_e_m + w * (b.est_e_m - a.est_e_m)}};
  if (has_true(a) && has_true(b))
    out.truth = {{a.true_n_m + w * (b.true_n_m - a.true_n_m), a.true_e_m + w * (b.true_e_m - a.true_e_m)}};
  return out;
}

/// Mission time at which each step first appears in the telemetry (its boundary), in order.
struct Boundary {
  std::size_t sample = 0;
  std::string step;        ///< the step starting here ("" if none)
  std::string previous;    ///< the step ending here
};

std::vector<Boundary> boundaries(const std::vector<storage::TelemetryRecord>& tel) {
  std::vector<Boundary> out;
  for (std::size_t i = 0; i < tel.size(); ++i)
    if (i == 0 ? !tel[i].step.empty() : tel[i].step != tel[i - 1].step)
      out.push_back({i, tel[i].step, i == 0 ? std::string() : tel[i - 1].step});
  return out;
}

json detail_of(const storage::EventRecord& e) {
  if (e.detail_json.empty()) return json::object();
  json d = json::parse(e.detail_json, nullptr, false);
  return d.is_discarded() ? json(e.detail_json) : d;
}

std::string frame_note(const RunTrack& t) {
  if (t.origin_lat_deg && t.origin_lon_deg)
    return "WGS-84 latitude/longitude, placed from the plan's local NED frame about its origin lat " +
           std::to_string(*t.origin_lat_deg) + ", lon " + std::to_string(*t.origin_lon_deg);
  return "local NED metres about the plan's frame origin (the plan has no geodetic origin): coordinates are "
         "[east_m, north_m], NOT longitude/latitude";
}

// ---- GeoJSON ----

std::string geojson(const RunTrack& t, const Frame& f) {
  json features = json::array();
  auto line = [&](const char* name, bool truth) {
    json coords = json::array();
    double t0 = NAN, t1 = NAN;
    for (const auto& r : t.telemetry) {
      if (truth ? !has_true(r) : !has_est(r)) continue;
      coords.push_back(f.coordinates(truth ? f.place(r.true_n_m, r.true_e_m) : f.place(r.est_n_m, r.est_e_m)));
      if (std::isnan(t0)) t0 = r.sim_time_s;
      t1 = r.sim_time_s;
    }
    if (coords.size() < 2) return;
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "LineString"}, {"coordinates", std::move(coords)}}},
                        {"properties", {{"feature", name}, {"run", t.run.id}, {"t_start", t0}, {"t_end", t1}}}});
  };
  line("true_track", true);
  line("estimated_track", false);
  for (const auto& b : boundaries(t.telemetry)) {
    const auto& r = t.telemetry[b.sample];
    if (!has_est(r)) continue;
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "Point"}, {"coordinates", f.coordinates(f.place(r.est_n_m, r.est_e_m))}}},
                        {"properties",
                         {{"feature", "step_boundary"},
                          {"t", r.sim_time_s},
                          {"step", b.step.empty() ? json(nullptr) : json(b.step)},
                          {"previous_step", b.previous.empty() ? json(nullptr) : json(b.previous)}}}});
  }
  for (const auto& e : t.events) {
    const auto at = locate(t.telemetry, e.sim_time_s);
    const auto pos = at.est ? at.est : at.truth;
    json geometry = nullptr;  // RFC 7946 §3.2: a feature without a position has a null geometry
    if (pos) geometry = {{"type", "Point"}, {"coordinates", f.coordinates(f.place(pos->first, pos->second))}};
    features.push_back({{"type", "Feature"},
                        {"geometry", std::move(geometry)},
                        {"properties",
                         {{"feature", "event"},
                          {"seq", e.seq},
                          {"t", e.sim_time_s},
                          {"wall_ms", e.wall_ms},
                          {"kind", e.kind},
                          {"name", e.name},
                          {"step", e.step.empty() ? json(nullptr) : json(e.step)},
                          {"detail", detail_of(e)}}}});
  }
  json doc = {{"type", "FeatureCollection"},
              {"gannet",
               {{"run", t.run.id},
                {"plan", t.plan_name},
                {"plan_id", t.run.plan_hash},
                {"vehicle", t.run.vehicle},
                {"outcome", t.run.outcome},
                {"frame", f.geodetic() ? "wgs84" : "local_ned_m"},
                {"frame_note", frame_note(t)}}},
              {"features", std::move(features)}};
  if (t.origin_lat_deg) doc["gannet"]["origin"] = {{"lat", *t.origin_lat_deg}, {"lon", *t.origin_lon_deg}};
  return doc.dump(1) + "\n";
}

// ---- GPX 1.1 ----

std::string xml_escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default:
        // GPX is XML 1.0: control characters other than tab and newline are not allowed.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') out += ' ';
        else out += c;
    }
  }
  return out;
}

std::string iso_time(std::int64_t wall_ms) {
  const std::time_t secs = static_cast<std::time_t>(wall_ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                tm.tm_min, tm.tm_sec, static_cast<int>(wall_ms % 1000));
  return buf;
}

std::string ll(const Place& p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "lat=\"%.8f\" lon=\"%.8f\"", p.lat, p.lon);
  return buf;
}

std::string gpx(const RunTrack& t, const Frame& f) {
  std::ostringstream o;
  auto time_of = [&](double sim_s) { return iso_time(t.run.started_wall_ms + static_cast<std::int64_t>(std::llround(sim_s * 1000))); };
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<gpx version=\"1.1\" creator=\"gannet\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n"
    << "  <metadata>\n    <name>" << xml_escape("run " + std::to_string(t.run.id) + ": " + t.plan_name) << "</name>\n"
    << "    <desc>" << xml_escape(frame_note(t) + ". Vehicle " + t.run.vehicle + ", outcome " + t.run.outcome +
                                  ". Times are the run's start plus mission time.")
    << "</desc>\n"
    << "    <time>" << iso_time(t.run.started_wall_ms) << "</time>\n  </metadata>\n";
  auto wpt = [&](const Place& p, double sim_s, const std::string& name, const std::string& desc, const std::string& type) {
    o << "  <wpt " << ll(p) << ">\n    <time>" << time_of(sim_s) << "</time>\n    <name>" << xml_escape(name)
      << "</name>\n    <desc>" << xml_escape(desc) << "</desc>\n    <type>" << xml_escape(type) << "</type>\n  </wpt>\n";
  };
  for (const auto& b : boundaries(t.telemetry)) {
    const auto& r = t.telemetry[b.sample];
    if (!has_est(r)) continue;
    char desc[96];
    std::snprintf(desc, sizeof desc, "t %.2f s", r.sim_time_s);
    wpt(f.place(r.est_n_m, r.est_e_m), r.sim_time_s, b.step.empty() ? "end of " + b.previous : "start " + b.step,
        std::string(desc) + (b.previous.empty() ? "" : ", after " + b.previous), "step_boundary");
  }
  for (const auto& e : t.events) {
    const auto at = locate(t.telemetry, e.sim_time_s);
    const auto pos = at.est ? at.est : at.truth;
    if (!pos) continue;  // GPX waypoints need a position
    char desc[64];
    std::snprintf(desc, sizeof desc, "seq %llu, t %.2f s", static_cast<unsigned long long>(e.seq), e.sim_time_s);
    wpt(f.place(pos->first, pos->second), e.sim_time_s, e.name,
        std::string(desc) + (e.step.empty() ? "" : ", step " + e.step) + ", detail " + detail_of(e).dump(), "event " + e.kind);
  }
  auto trk = [&](const char* name, bool truth) {
    bool any = false;
    for (const auto& r : t.telemetry) any = any || (truth ? has_true(r) : has_est(r));
    if (!any) return;
    o << "  <trk>\n    <name>" << name << "</name>\n    <trkseg>\n";
    for (const auto& r : t.telemetry) {
      if (truth ? !has_true(r) : !has_est(r)) continue;
      o << "      <trkpt " << ll(truth ? f.place(r.true_n_m, r.true_e_m) : f.place(r.est_n_m, r.est_e_m)) << "><time>"
        << time_of(r.sim_time_s) << "</time></trkpt>\n";
    }
    o << "    </trkseg>\n  </trk>\n";
  };
  trk("true_track", true);
  trk("estimated_track", false);
  o << "</gpx>\n";
  return o.str();
}

// ---- CSV ----

std::string csv_field(std::string_view s) {
  if (s.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(s);
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string num(double v, int decimals) {
  if (!std::isfinite(v)) return "";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string csv(const RunTrack& t, const Frame& f) {
  std::ostringstream o;
  o << "record,t_s,seq,kind,name,step,est_lat,est_lon,true_lat,true_lon,est_n_m,est_e_m,true_n_m,true_e_m,"
       "est_heading_deg,true_heading_deg,est_speed_mps,true_speed_mps,cmd_port_n,cmd_stbd_n,cross_track_m,detail\n";
  auto lat_lon = [&](std::optional<std::pair<double, double>> p) -> std::string {
    if (!p || !f.geodetic()) return ",";
    const auto g = f.place(p->first, p->second);
    return num(g.lat, 8) + "," + num(g.lon, 8);
  };
  auto ne = [&](std::optional<std::pair<double, double>> p) -> std::string {
    if (!p) return ",";
    return num(p->first, 3) + "," + num(p->second, 3);
  };
  auto opt = [](bool ok, double n, double e) -> std::optional<std::pair<double, double>> {
    if (!ok) return std::nullopt;
    return std::pair{n, e};
  };
  const auto bounds = boundaries(t.telemetry);
  std::size_t next_bound = 0;
  for (std::size_t i = 0; i < t.telemetry.size(); ++i) {
    const auto& r = t.telemetry[i];
    const auto est = opt(has_est(r), r.est_n_m, r.est_e_m), truth = opt(has_true(r), r.true_n_m, r.true_e_m);
    for (; next_bound < bounds.size() && bounds[next_bound].sample == i; ++next_bound) {
      const auto& b = bounds[next_bound];
      o << "step_boundary," << num(r.sim_time_s, 3) << ",,," << csv_field(b.previous) << "," << csv_field(b.step) << ","
        << lat_lon(est) << "," << lat_lon(truth) << "," << ne(est) << "," << ne(truth) << ",,,,,,,,\n";
    }
    o << "track," << num(r.sim_time_s, 3) << ",,,," << csv_field(r.step) << "," << lat_lon(est) << "," << lat_lon(truth)
      << "," << ne(est) << "," << ne(truth) << "," << num(heading_deg_of(r.est_heading_rad), 2) << ","
      << (has_true(r) ? num(heading_deg_of(r.true_heading_rad), 2) : "") << "," << num(r.est_speed_mps, 3) << ","
      << (has_true(r) ? num(r.true_speed_mps, 3) : "") << "," << num(r.cmd_port_n, 2) << "," << num(r.cmd_stbd_n, 2) << ","
      << num(r.cross_track_m, 3) << ",\n";
  }
  for (const auto& e : t.events) {
    const auto at = locate(t.telemetry, e.sim_time_s);
    o << "event," << num(e.sim_time_s, 3) << "," << e.seq << "," << csv_field(e.kind) << "," << csv_field(e.name) << ","
      << csv_field(e.step) << "," << lat_lon(at.est) << "," << lat_lon(at.truth) << "," << ne(at.est) << "," << ne(at.truth)
      << ",,,,,,,," << csv_field(detail_of(e).dump()) << "\n";
  }
  return o.str();
}

}  // namespace

std::optional<TrackFormat> parse_track_format(std::string_view name) noexcept {
  if (name == "geojson") return TrackFormat::GeoJson;
  if (name == "gpx") return TrackFormat::Gpx;
  if (name == "csv") return TrackFormat::Csv;
  return std::nullopt;
}

const char* track_mime_type(TrackFormat f) noexcept {
  switch (f) {
    case TrackFormat::GeoJson: return "application/geo+json";
    case TrackFormat::Gpx: return "application/gpx+xml";
    case TrackFormat::Csv: return "text/csv";
  }
  return "application/octet-stream";
}

const char* track_extension(TrackFormat f) noexcept {
  switch (f) {
    case TrackFormat::GeoJson: return "geojson";
    case TrackFormat::Gpx: return "gpx";
    case TrackFormat::Csv: return "csv";
  }
  return "bin";
}

std::optional<std::pair<double, double>> plan_origin(std::string_view plan_json) {
  const json j = json::parse(plan_json.begin(), plan_json.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("origin")) return std::nullopt;
  const json& o = j["origin"];
  if (!o.is_object() || !o.contains("lat") || !o.contains("lon") || !o["lat"].is_number() || !o["lon"].is_number())
    return std::nullopt;
  return std::pair{o["lat"].get<double>(), o["lon"].get<double>()};
}

TrackFile export_track(const RunTrack& track, TrackFormat format) {
  const Frame frame(track);
  TrackFile out;
  switch (format) {
    case TrackFormat::GeoJson: out.text = geojson(track, frame); break;
    case TrackFormat::Csv: out.text = csv(track, frame); break;
    case TrackFormat::Gpx:
      if (!frame.geodetic())
        out.error = "GPX holds latitude and longitude only, and run " + std::to_string(track.run.id) + "'s plan \"" +
                    track.plan_name + "\" has no \"origin\" to place its local metres on the earth; export GeoJSON or CSV";
      else
        out.text = gpx(track, frame);
      break;
  }
  return out;
}

}  // namespace gannet::web
