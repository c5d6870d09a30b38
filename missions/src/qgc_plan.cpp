#include "gannet/missions/qgc_plan.hpp"

#include <GeographicLib/LocalCartesian.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <utility>

namespace gannet::missions {

namespace {

using nlohmann::json;

// MAVLink MAV_CMD values QGC writes in SimpleItem "command".
constexpr int kNavWaypoint = 16;
constexpr int kNavLoiterUnlim = 17;
constexpr int kNavLoiterTime = 19;
constexpr int kNavReturnToLaunch = 20;
constexpr int kDoJump = 177;
constexpr int kDoChangeSpeed = 178;
constexpr int kMavFrameMission = 2;
constexpr int kMavFrameGlobalRelativeAlt = 3;
constexpr int kMavTypeSurfaceBoat = 11;
constexpr int kMavAutopilotArdupilot = 3;
constexpr const char* kManualCamera = "Manual (no camera specs)";

std::string command_name(int c) {
  static const std::map<int, std::string> names = {
      {21, "NAV_LAND"},         {22, "NAV_TAKEOFF"},        {82, "NAV_SPLINE_WAYPOINT"}, {93, "NAV_DELAY"},
      {112, "CONDITION_DELAY"}, {115, "CONDITION_YAW"},     {183, "DO_SET_SERVO"},       {189, "DO_LAND_START"},
      {200, "DO_CONTROL_VIDEO"}, {201, "DO_SET_ROI"},       {203, "DO_DIGICAM_CONTROL"}, {205, "DO_MOUNT_CONTROL"},
      {206, "DO_SET_CAM_TRIGG_DIST"}, {214, "DO_SET_CAM_TRIGG_INTERVAL"}, {530, "SET_CAMERA_MODE"},
      {2000, "IMAGE_START_CAPTURE"}, {2001, "IMAGE_STOP_CAPTURE"}, {2500, "VIDEO_START_CAPTURE"},
      {2501, "VIDEO_STOP_CAPTURE"}};
  auto it = names.find(c);
  return it == names.end() ? "unknown command" : it->second;
}

std::string describe(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "the number " + j.dump();
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    default: return "a value";
  }
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct LatLon {
  double lat = 0, lon = 0;
};

json point_json(const LatLon& p) { return {{"lat", p.lat}, {"lon", p.lon}}; }

class Importer {
 public:
  Importer(std::string_view source, const QgcImportOptions& o) : source_(source), o_(o) {}

  QgcConversion run(std::string_view text) {
    json doc;
    try {
      doc = json::parse(text.begin(), text.end());
    } catch (const json::exception& e) {
      std::string what = e.what();
      if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
      error("qgc.json", "", "not a QGroundControl plan: malformed JSON: " + what);
      return std::move(r_);
    }
    if (!doc.is_object()) {
      error("qgc.type", "", "expected a QGroundControl plan object, found " + describe(doc));
      return std::move(r_);
    }
    if (!doc.contains("fileType") || doc["fileType"] != "Plan") {
      error("qgc.file_type", "/fileType",
            "expected \"Plan\" (a QGroundControl .plan file), found " +
                (doc.contains("fileType") ? doc["fileType"].dump() : std::string("nothing")));
      return std::move(r_);
    }
    const json* mission = object(doc, "", "mission", true);
    if (mission == nullptr) return std::move(r_);
    home_ = position(*mission, "/mission", "plannedHomePosition", true);
    if (!home_) return std::move(r_);
    geo_.emplace(home_->lat, home_->lon, 0.0);

    if (auto it = mission->find("cruiseSpeed"); it != mission->end() && it->is_number() && it->get<double>() > 0)
      speed_ = clamp_speed(it->get<double>(), "/mission/cruiseSpeed");
    else
      speed_ = clamp_speed(o_.default_speed_mps, "/mission/cruiseSpeed");

    const json* items = array(*mission, "/mission", "items", true);
    if (items == nullptr) return std::move(r_);
    std::vector<Entry> steps;
    for (std::size_t i = 0; i < items->size(); ++i) item((*items)[i], "/mission/items/" + std::to_string(i), i, steps);

    json plan = {{"gannet_plan", 1},
                 {"name", o_.name.empty() ? std::string("qgc-import") : o_.name},
                 {"vehicle", o_.vehicle},
                 {"description", "Imported from the QGroundControl plan " + source_},
                 {"origin", point_json(*home_)},
                 {"start", point_json(*home_)}};
    if (const json* fence = object(doc, "", "geoFence", false)) geofence(*fence, plan);
    if (const json* rally = object(doc, "", "rallyPoints", false)) rally_points(*rally, plan);
    json out = json::array();
    for (auto& e : steps) out.push_back(std::move(e.step));
    if (out.empty()) error("qgc.no_items", "/mission/items", "the mission has no item a Gannet vehicle can fly");
    plan["steps"] = std::move(out);
    r_.plan = std::move(plan);
    return std::move(r_);
  }

 private:
  /// A converted step and the QGC sequence number (doJumpId) of the item it came from.
  struct Entry {
    int seq = 0;
    json step;
  };

  void error(std::string code, std::string pointer, std::string message) {
    r_.errors.push_back({std::move(code), std::move(pointer), std::move(message), source_});
  }
  void warn(std::string code, std::string pointer, std::string message) {
    r_.warnings.push_back({std::move(code), std::move(pointer), std::move(message), source_});
  }

  const json* member(const json& parent, const std::string& ptr, const char* key, bool required) {
    auto it = parent.find(key);
    if (it == parent.end()) {
      if (required) error("qgc.missing_field", ptr, std::string("missing \"") + key + "\"");
      return nullptr;
    }
    return &*it;
  }
  const json* object(const json& parent, const std::string& ptr, const char* key, bool required) {
    const json* j = member(parent, ptr, key, required);
    if (j != nullptr && !j->is_object()) {
      error("qgc.type", ptr + "/" + key, "expected an object, found " + describe(*j));
      return nullptr;
    }
    return j;
  }
  const json* array(const json& parent, const std::string& ptr, const char* key, bool required) {
    const json* j = member(parent, ptr, key, required);
    if (j != nullptr && !j->is_array()) {
      error("qgc.type", ptr + "/" + key, "expected an array, found " + describe(*j));
      return nullptr;
    }
    return j;
  }

  // [lat, lon] or [lat, lon, alt] with the latitude and longitude in range.
  std::optional<LatLon> lat_lon(const json& j, const std::string& ptr) {
    if (!j.is_array() || j.size() < 2 || !j[0].is_number() || !j[1].is_number()) {
      error("qgc.type", ptr, "expected a position [latitude, longitude(, altitude)] in degrees, found " + describe(j));
      return std::nullopt;
    }
    const LatLon p{j[0].get<double>(), j[1].get<double>()};
    if (!(std::abs(p.lat) <= 90.0)) {
      error("qgc.range", ptr + "/0", "latitude must be in [-90, 90] degrees, found " + fmt(p.lat));
      return std::nullopt;
    }
    if (!(std::abs(p.lon) <= 180.0)) {
      error("qgc.range", ptr + "/1", "longitude must be in [-180, 180] degrees, found " + fmt(p.lon));
      return std::nullopt;
    }
    return p;
  }
  std::optional<LatLon> position(const json& parent, const std::string& ptr, const char* key, bool required) {
    const json* j = member(parent, ptr, key, required);
    if (j == nullptr) return std::nullopt;
    return lat_lon(*j, ptr + "/" + key);
  }

  double clamp_speed(double v, const std::string& ptr) {
    if (o_.max_speed_mps && v > *o_.max_speed_mps) {
      warn("qgc.speed_clamped", ptr,
           "speed " + fmt(v) + " m/s is above the vehicle's top speed; using " + fmt(*o_.max_speed_mps) + " m/s");
      return *o_.max_speed_mps;
    }
    return v;
  }

  // params[i] as a number; QGC writes NaN as null.
  static std::optional<double> param(const json& params, std::size_t i) {
    if (i >= params.size() || !params[i].is_number()) return std::nullopt;
    const double v = params[i].get<double>();
    if (!std::isfinite(v)) return std::nullopt;
    return v;
  }

  std::optional<LatLon> item_position(const json& params, const std::string& ptr) {
    const auto lat = param(params, 4), lon = param(params, 5);
    if (!lat || !lon) {
      error("qgc.missing_field", ptr + "/params/" + (lat ? "5" : "4"),
            "this command needs its latitude and longitude in degrees (params 5 and 6)");
      return std::nullopt;
    }
    if (*lat == 0.0 && *lon == 0.0) {
      error("qgc.range", ptr + "/params/4", "position 0, 0 (no position given) for a navigation command");
      return std::nullopt;
    }
    if (!(std::abs(*lat) <= 90.0)) {
      error("qgc.range", ptr + "/params/4", "latitude must be in [-90, 90] degrees, found " + fmt(*lat));
      return std::nullopt;
    }
    if (!(std::abs(*lon) <= 180.0)) {
      error("qgc.range", ptr + "/params/5", "longitude must be in [-180, 180] degrees, found " + fmt(*lon));
      return std::nullopt;
    }
    return LatLon{*lat, *lon};
  }

  void altitude_warning(const json& params, const std::string& ptr) {
    if (const auto alt = param(params, 6); alt && *alt != 0.0)
      warn("qgc.altitude_ignored", ptr + "/params/6",
           "altitude " + fmt(*alt) + " m has no equivalent on a surface vehicle; ignored");
  }

  void item(const json& it, const std::string& ptr, std::size_t index, std::vector<Entry>& steps) {
    if (!it.is_object()) {
      error("qgc.type", ptr, "expected a mission item object, found " + describe(it));
      return;
    }
    const json* type = member(it, ptr, "type", true);
    if (type == nullptr) return;
    int seq = static_cast<int>(index) + 1;
    if (auto j = it.find("doJumpId"); j != it.end() && j->is_number_integer()) seq = j->get<int>();
    if (*type == "SimpleItem") return simple_item(it, ptr, seq, steps);
    if (*type == "ComplexItem") return complex_item(it, ptr, seq, steps);
    warn("qgc.unsupported_item", ptr + "/type", "item type " + type->dump() + " has no Gannet equivalent; dropped");
  }

  void simple_item(const json& it, const std::string& ptr, int seq, std::vector<Entry>& steps) {
    const json* command = member(it, ptr, "command", true);
    const json* params = array(it, ptr, "params", true);
    if (command == nullptr || params == nullptr) return;
    if (!command->is_number_integer()) {
      error("qgc.type", ptr + "/command", "expected a MAVLink command number, found " + describe(*command));
      return;
    }
    const int cmd = command->get<int>();
    const std::string n = std::to_string(seq);
    switch (cmd) {
      case kNavWaypoint: {
        const auto at = item_position(*params, ptr);
        if (!at) return;
        altitude_warning(*params, ptr);
        if (const auto yaw = param(*params, 3); yaw && *yaw != 0.0)
          warn("qgc.yaw_ignored", ptr + "/params/3", "waypoint yaw " + fmt(*yaw) + " deg has no equivalent; ignored");
        json step = {{"id", "wp" + n}, {"do", "goto"}, {"to", point_json(*at)}, {"speed_mps", speed_}};
        if (const auto r = param(*params, 1); r && *r > 0) step["radius_m"] = std::clamp(*r, 0.5, 1000.0);
        steps.push_back({seq, std::move(step)});
        if (const auto hold = param(*params, 0); hold && *hold > 0)
          steps.push_back({seq, {{"id", "wp" + n + "_hold"}, {"do", "station_keep"}, {"at", point_json(*at)}, {"duration_s", *hold}}});
        return;
      }
      case kNavLoiterUnlim:
      case kNavLoiterTime: {
        const auto at = item_position(*params, ptr);
        if (!at) return;
        altitude_warning(*params, ptr);
        double duration = o_.loiter_unlimited_s;
        if (cmd == kNavLoiterTime) {
          const auto t = param(*params, 0);
          if (!t || *t < 0) {
            error("qgc.range", ptr + "/params/0", "LOITER_TIME needs its time in seconds (param 1) >= 0");
            return;
          }
          duration = *t;
        } else {
          warn("qgc.loiter_unlimited", ptr + "/command",
               "LOITER_UNLIM never ends; it becomes a station_keep of " + fmt(duration) + " s");
        }
        // A loiter's time counts from arrival (MAVLink: "loiter at the location for an amount of
        // time"), a station_keep's from its start: the transit is a goto of its own.
        steps.push_back({seq, {{"id", "to_loiter" + n}, {"do", "goto"}, {"to", point_json(*at)}, {"speed_mps", speed_}}});
        json step = {{"id", "loiter" + n}, {"do", "station_keep"}, {"at", point_json(*at)}, {"duration_s", duration}};
        if (const auto r = param(*params, 2); r && *r != 0) step["radius_m"] = std::clamp(std::abs(*r), 0.5, 1000.0);
        steps.push_back({seq, std::move(step)});
        return;
      }
      case kNavReturnToLaunch:
        steps.push_back({seq, {{"id", "rtl" + n}, {"do", "goto"}, {"to", point_json(*home_)}, {"speed_mps", speed_}}});
        return;
      case kDoChangeSpeed: {
        const auto s = param(*params, 1);
        if (const auto throttle = param(*params, 2); throttle && *throttle > 0)
          warn("qgc.throttle_ignored", ptr + "/params/2", "throttle " + fmt(*throttle) + " % has no equivalent; ignored");
        if (!s || *s <= 0) {
          if (!s || *s != -1)
            warn("qgc.speed_ignored", ptr + "/params/1", "DO_CHANGE_SPEED without a positive speed; the speed stays " + fmt(speed_) + " m/s");
          return;
        }
        speed_ = clamp_speed(*s, ptr + "/params/1");
        return;
      }
      case kDoJump: return jump(*params, ptr, seq, steps);
      default:
        warn("qgc.unsupported_command", ptr + "/command",
             "command " + std::to_string(cmd) + " (" + command_name(cmd) + ") has no Gannet equivalent; dropped");
    }
  }

  // DO_JUMP to item `target` `count` times: the items from the target up to the jump run
  // count + 1 times in all (MAVLink counts the jumps, not the passes).
  void jump(const json& params, const std::string& ptr, int seq, std::vector<Entry>& steps) {
    const auto target = param(params, 0), count = param(params, 1);
    if (!target || !count) {
      error("qgc.missing_field", ptr + "/params", "DO_JUMP needs the item to jump to (param 1) and a repeat count (param 2)");
      return;
    }
    if (*count < 0) {
      warn("qgc.unsupported_jump", ptr + "/params/1", "a DO_JUMP repeated forever has no equivalent; its items run once");
      return;
    }
    if (*count == 0) return;
    auto first = std::find_if(steps.begin(), steps.end(), [&](const Entry& e) { return e.seq >= *target; });
    if (*target >= seq || first == steps.end()) {
      warn("qgc.unsupported_jump", ptr + "/params/0",
           "DO_JUMP to item " + fmt(*target) + " does not jump back over converted items; ignored");
      return;
    }
    json body = json::array();
    for (auto e = first; e != steps.end(); ++e) body.push_back(std::move(e->step));
    const int first_seq = first->seq;
    steps.erase(first, steps.end());
    int passes = static_cast<int>(*count) + 1;
    if (passes > 1000) {
      warn("qgc.jump_capped", ptr + "/params/1", "repeat count " + fmt(*count) + " is capped to 999 jumps (1000 passes)");
      passes = 1000;
    }
    steps.push_back({first_seq, {{"id", "repeat" + std::to_string(seq)}, {"repeat", passes}, {"steps", std::move(body)}}});
  }

  void complex_item(const json& it, const std::string& ptr, int seq, std::vector<Entry>& steps) {
    const json* kind = member(it, ptr, "complexItemType", true);
    if (kind == nullptr) return;
    if (*kind != "survey") {
      warn("qgc.unsupported_item", ptr + "/complexItemType",
           "complex item " + kind->dump() + " has no Gannet equivalent; dropped");
      return;
    }
    // Survey items of version 4 and 5 (QGC 3.3 on) keep their settings in
    // TransectStyleComplexItem; versions 2 and 3 in a "grid" object, which QGC still reads.
    int version = 5;
    if (auto v = it.find("version"); v != it.end()) {
      const double d = v->is_number() ? v->get<double>() : 0.0;
      if (!(d >= 2 && d <= 5 && d == std::floor(d))) {
        error("qgc.range", ptr + "/version", "survey items of version 2 to 5 are read, found " + describe(*v));
        return;
      }
      version = static_cast<int>(d);
    }
    const json* polygon = array(it, ptr, "polygon", true);
    if (polygon == nullptr) return;
    const json* spacing = nullptr;
    std::string spacing_ptr;
    bool refly = false;
    const char* angle_key = "angle";
    const json* angle_holder = &it;
    std::string angle_ptr = ptr + "/angle";
    if (version >= 4) {
      const json* transect = object(it, ptr, "TransectStyleComplexItem", true);
      if (transect == nullptr) return;
      const std::string tptr = ptr + "/TransectStyleComplexItem";
      const json* camera = object(*transect, tptr, "CameraCalc", true);
      if (camera == nullptr) return;
      const std::string cptr = tptr + "/CameraCalc";
      spacing = member(*camera, cptr, "AdjustedFootprintSide", true);
      spacing_ptr = cptr + "/AdjustedFootprintSide";
      if (auto t = transect->find("TurnAroundDistance"); t != transect->end() && t->is_number() && t->get<double>() > 0)
        warn("qgc.turnaround_ignored", tptr + "/TurnAroundDistance",
             "turnaround distance " + fmt(t->get<double>()) + " m is not used: Gannet turns at the vehicle's own turn radius");
      if (auto c = camera->find("CameraName"); c != camera->end() && c->is_string() && *c != kManualCamera)
        warn("qgc.camera_ignored", cptr + "/CameraName",
             "camera " + c->dump() + " triggering has no equivalent; only the transect spacing is used");
      if (auto d = camera->find("DistanceToSurface"); d != camera->end() && d->is_number() && d->get<double>() != 0)
        warn("qgc.altitude_ignored", cptr + "/DistanceToSurface",
             "altitude " + fmt(d->get<double>()) + " m has no equivalent on a surface vehicle; ignored");
      if (auto f = transect->find("FollowTerrain"); f != transect->end() && *f == true)
        warn("qgc.terrain_ignored", tptr + "/FollowTerrain", "terrain following has no equivalent; ignored");
      if (auto h = transect->find("HoverAndCapture"); h != transect->end() && *h == true)
        warn("qgc.camera_ignored", tptr + "/HoverAndCapture", "hover and capture has no equivalent; ignored");
      if (auto r = transect->find("Refly90Degrees"); r != transect->end() && *r == true) refly = true;
    } else {
      const json* grid = object(it, ptr, "grid", true);
      if (grid == nullptr) return;
      const std::string gptr = ptr + "/grid";
      spacing = member(*grid, gptr, "spacing", true);
      spacing_ptr = gptr + "/spacing";
      angle_holder = grid;
      angle_ptr = gptr + "/angle";
      if (auto t = grid->find("turnAroundDistance"); t != grid->end() && t->is_number() && t->get<double>() > 0)
        warn("qgc.turnaround_ignored", gptr + "/turnAroundDistance",
             "turnaround distance " + fmt(t->get<double>()) + " m is not used: Gannet turns at the vehicle's own turn radius");
      if (auto d = grid->find("altitude"); d != grid->end() && d->is_number() && d->get<double>() != 0)
        warn("qgc.altitude_ignored", gptr + "/altitude",
             "altitude " + fmt(d->get<double>()) + " m has no equivalent on a surface vehicle; ignored");
      if (auto m = it.find("manualGrid"); m != it.end() && *m == false)
        warn("qgc.camera_ignored", ptr + "/manualGrid", "camera triggering has no equivalent; only the grid spacing is used");
      if (auto h = it.find("hoverAndCapture"); h != it.end() && *h == true)
        warn("qgc.camera_ignored", ptr + "/hoverAndCapture", "hover and capture has no equivalent; ignored");
      if (auto r = it.find("refly90Degrees"); r != it.end() && *r == true) refly = true;
    }
    if (spacing == nullptr) return;
    if (!spacing->is_number() || !(spacing->get<double>() > 0)) {
      error("qgc.range", spacing_ptr, "the transect spacing must be a number > 0 m, found " + describe(*spacing));
      return;
    }
    json area = json::array();
    for (std::size_t i = 0; i < polygon->size(); ++i) {
      const auto p = lat_lon((*polygon)[i], ptr + "/polygon/" + std::to_string(i));
      if (!p) return;
      area.push_back(point_json(*p));
    }
    if (area.size() < 3) {
      error("qgc.range", ptr + "/polygon", "a survey polygon needs at least 3 vertices, found " + std::to_string(area.size()));
      return;
    }
    double angle = 0;
    if (auto a = angle_holder->find(angle_key); a != angle_holder->end()) {
      if (!a->is_number()) {
        error("qgc.type", angle_ptr, "expected the grid angle in degrees, found " + describe(*a));
        return;
      }
      angle = std::fmod(a->get<double>(), 360.0);
      if (angle < 0) angle += 360.0;
    }
    const std::string n = std::to_string(seq);
    steps.push_back({seq,
                     {{"id", "survey" + n},
                      {"do", "survey_grid"},
                      {"area", area},
                      {"spacing_m", spacing->get<double>()},
                      {"speed_mps", speed_},
                      {"heading_deg", angle}}});
    if (refly)
      steps.push_back({seq,
                       {{"id", "survey" + n + "_cross"},
                        {"do", "survey_grid"},
                        {"area", area},
                        {"spacing_m", spacing->get<double>()},
                        {"speed_mps", speed_},
                        {"heading_deg", std::fmod(angle + 90.0, 360.0)}}});
  }

  void geofence(const json& fence, json& plan) {
    json obstacles = json::array();
    bool have_fence = false;
    if (const json* polygons = array(fence, "/geoFence", "polygons", false))
      fence_polygons(*polygons, plan, obstacles, have_fence);
    if (const json* circles = array(fence, "/geoFence", "circles", false))
      fence_circles(*circles, plan, obstacles, have_fence);
    if (!obstacles.empty()) plan["obstacles"] = std::move(obstacles);
  }

  void fence_polygons(const json& polygons, json& plan, json& obstacles, bool& have_fence) {
    for (std::size_t i = 0; i < polygons.size(); ++i) {
      const std::string ptr = "/geoFence/polygons/" + std::to_string(i);
      const json& p = polygons[i];
      if (!p.is_object()) {
        error("qgc.type", ptr, "expected a fence polygon object, found " + describe(p));
        continue;
      }
      const json* pts = array(p, ptr, "polygon", true);
      if (pts == nullptr) continue;
      std::vector<LatLon> vertices;
      for (std::size_t k = 0; k < pts->size(); ++k)
        if (const auto v = lat_lon((*pts)[k], ptr + "/polygon/" + std::to_string(k))) vertices.push_back(*v);
      if (vertices.size() != pts->size()) continue;
      if (vertices.size() < 3) {
        error("qgc.range", ptr + "/polygon", "a fence polygon needs at least 3 vertices, found " + std::to_string(vertices.size()));
        continue;
      }
      const bool inclusion = !p.contains("inclusion") || p["inclusion"] == true;
      if (inclusion) {
        if (have_fence) {
          warn("qgc.extra_fence", ptr, "Gannet has one geofence: only the first inclusion area is used");
          continue;
        }
        json g = json::array();
        for (const auto& v : vertices) g.push_back(point_json(v));
        plan["limits"]["geofence"] = std::move(g);
        have_fence = true;
      } else {
        // The enclosing circle about the vertices' centroid: never smaller than the polygon.
        double cn = 0, ce = 0;
        std::vector<std::pair<double, double>> ned;
        for (const auto& v : vertices) {
          double e, n, u;
          geo_->Forward(v.lat, v.lon, 0.0, e, n, u);
          ned.emplace_back(n, e);
          cn += n;
          ce += e;
        }
        cn /= static_cast<double>(ned.size());
        ce /= static_cast<double>(ned.size());
        double radius = 0;
        for (const auto& [n, e] : ned) radius = std::max(radius, std::hypot(n - cn, e - ce));
        double lat, lon, h;
        geo_->Reverse(ce, cn, 0.0, lat, lon, h);
        const double r = std::ceil(radius * 10.0) / 10.0;
        warn("qgc.polygon_as_circle", ptr,
             "exclusion polygon becomes an obstacle circle of radius " + fmt(r) + " m enclosing it");
        obstacles.push_back({{"center", point_json({lat, lon})}, {"radius_m", r}});
      }
    }
  }

  void fence_circles(const json& circles, json& plan, json& obstacles, bool& have_fence) {
    for (std::size_t i = 0; i < circles.size(); ++i) {
      const std::string ptr = "/geoFence/circles/" + std::to_string(i);
      const json& c = circles[i];
      const json* circle = c.is_object() ? object(c, ptr, "circle", true) : nullptr;
      if (!c.is_object()) error("qgc.type", ptr, "expected a fence circle object, found " + describe(c));
      if (circle == nullptr) continue;
      const auto center = position(*circle, ptr + "/circle", "center", true);
      const json* radius = member(*circle, ptr + "/circle", "radius", true);
      if (!center || radius == nullptr) continue;
      if (!radius->is_number() || !(radius->get<double>() > 0)) {
        error("qgc.range", ptr + "/circle/radius", "a fence circle's radius must be > 0 m, found " + describe(*radius));
        continue;
      }
      const double r = radius->get<double>();
      const bool inclusion = !c.contains("inclusion") || c["inclusion"] == true;
      if (!inclusion) {
        obstacles.push_back({{"center", point_json(*center)}, {"radius_m", r}});
        continue;
      }
      if (have_fence) {
        warn("qgc.extra_fence", ptr, "Gannet has one geofence: only the first inclusion area is used");
        continue;
      }
      // A 36-gon inscribed in the circle: the fence never grows beyond QGC's.
      double cn, ce, u;
      geo_->Forward(center->lat, center->lon, 0.0, ce, cn, u);
      json g = json::array();
      for (int k = 0; k < 36; ++k) {
        const double a = 2 * std::numbers::pi * k / 36;
        double lat, lon, h;
        geo_->Reverse(ce + r * std::sin(a), cn + r * std::cos(a), 0.0, lat, lon, h);
        g.push_back(point_json({lat, lon}));
      }
      warn("qgc.circle_as_polygon", ptr, "inclusion circle becomes a 36-sided geofence polygon inscribed in it");
      plan["limits"]["geofence"] = std::move(g);
      have_fence = true;
    }
  }

  void rally_points(const json& rally, json& plan) {
    const json* points = array(rally, "/rallyPoints", "points", false);
    if (points == nullptr || points->empty()) return;
    const auto first = lat_lon((*points)[0], "/rallyPoints/points/0");
    if (!first) return;
    if ((*points)[0].size() > 2 && (*points)[0][2].is_number() && (*points)[0][2].get<double>() != 0)
      warn("qgc.altitude_ignored", "/rallyPoints/points/0/2", "rally point altitude has no equivalent; ignored");
    for (std::size_t i = 1; i < points->size(); ++i)
      warn("qgc.extra_rally_point", "/rallyPoints/points/" + std::to_string(i),
           "on_abort goes to the first rally point only; this one is not used");
    plan["on_abort"] = json::array({{{"id", "rally"}, {"do", "goto"}, {"to", point_json(*first)}, {"speed_mps", speed_}}});
  }

  std::string source_;
  const QgcImportOptions& o_;
  QgcConversion r_;
  std::optional<LatLon> home_;
  std::optional<GeographicLib::LocalCartesian> geo_;
  double speed_ = 1.0;
};

class Exporter {
 public:
  Exporter(const json& plan, const Plan& checked) : plan_(plan), checked_(checked) {}

  QgcConversion run() {
    if (!plan_.contains("origin") || !plan_["origin"].is_object()) {
      error("qgc.needs_origin", "/origin", "a QGroundControl plan is geodetic: the plan needs an \"origin\" {lat, lon}");
      return std::move(r_);
    }
    geo_.emplace(plan_["origin"]["lat"].get<double>(), plan_["origin"]["lon"].get<double>(), 0.0);
    index_steps(checked_.steps);
    const LatLon home = plan_.contains("start") ? lat_lon(plan_["start"]) : lat_lon(plan_["origin"]);
    json items = json::array();
    if (plan_.contains("steps")) steps(plan_["steps"], "/steps", items);
    cruise_ = first_speed_.value_or(1.0);

    json fence = {{"circles", json::array()}, {"polygons", json::array()}, {"version", 2}};
    if (plan_.contains("limits")) {
      const json& limits = plan_["limits"];
      if (limits.contains("geofence")) {
        json poly = json::array();
        for (const auto& p : limits["geofence"]) {
          const auto ll = lat_lon(p);
          poly.push_back({ll.lat, ll.lon});
        }
        fence["polygons"].push_back({{"inclusion", true}, {"polygon", poly}, {"version", 1}});
      }
      for (const char* k : {"max_duration_s", "max_speed_mps"})
        if (limits.contains(k)) warn("qgc.not_exported", std::string("/limits/") + k, std::string(k) + " has no QGroundControl equivalent");
    }
    if (plan_.contains("obstacles")) {
      for (std::size_t i = 0; i < plan_["obstacles"].size(); ++i) {
        const json& o = plan_["obstacles"][i];
        const auto c = lat_lon(o["center"]);
        fence["circles"].push_back({{"circle", {{"center", {c.lat, c.lon}}, {"radius", o["radius_m"]}}}, {"inclusion", false}, {"version", 1}});
        if (o.contains("velocity"))
          warn("qgc.not_exported", "/obstacles/" + std::to_string(i) + "/velocity", "QGroundControl fences do not move; the obstacle is exported where it starts");
      }
    }
    if (plan_.contains("targets")) warn("qgc.not_exported", "/targets", "moving targets have no QGroundControl equivalent");
    json rally = json::array();
    if (plan_.contains("on_abort")) {
      for (std::size_t i = 0; i < plan_["on_abort"].size(); ++i) {
        const json& s = plan_["on_abort"][i];
        if (s.value("do", "") == "goto") {
          const auto p = lat_lon(s["to"]);
          rally.push_back({p.lat, p.lon, 0});
        } else {
          warn("qgc.not_exported", "/on_abort/" + std::to_string(i), "only on_abort gotos map to QGroundControl (as rally points)");
        }
      }
    }
    r_.plan = {{"fileType", "Plan"},
               {"geoFence", fence},
               {"groundStation", "QGroundControl"},
               {"mission",
                {{"cruiseSpeed", cruise_},
                 {"firmwareType", kMavAutopilotArdupilot},
                 {"hoverSpeed", cruise_},
                 {"items", items},
                 {"plannedHomePosition", {home.lat, home.lon, 0}},
                 {"vehicleType", kMavTypeSurfaceBoat},
                 {"version", 2}}},
               {"rallyPoints", {{"points", rally}, {"version", 2}}},
               {"version", 1}};
    return std::move(r_);
  }

 private:
  void error(std::string code, std::string pointer, std::string message) {
    r_.errors.push_back({std::move(code), std::move(pointer), std::move(message), checked_.source});
  }
  void warn(std::string code, std::string pointer, std::string message) {
    r_.warnings.push_back({std::move(code), std::move(pointer), std::move(message), checked_.source});
  }

  void index_steps(const std::vector<PlanStep>& steps) {
    for (const auto& s : steps) {
      by_pointer_[s.pointer] = &s;
      for (const auto& b : s.branches) index_steps(b);
      index_steps(s.body);
    }
  }

  LatLon lat_lon(const json& p) const {
    if (p.contains("lat")) return {p["lat"].get<double>(), p["lon"].get<double>()};
    double lat, lon, h;
    geo_->Reverse(p["e"].get<double>(), p["n"].get<double>(), 0.0, lat, lon, h);
    return {lat, lon};
  }
  LatLon lat_lon(const Point2& p) const {
    double lat, lon, h;
    geo_->Reverse(p.east_m, p.north_m, 0.0, lat, lon, h);
    return {lat, lon};
  }

  json simple(int command, std::array<json, 7> params, bool nav) {
    json it = {{"autoContinue", true},
               {"command", command},
               {"doJumpId", ++seq_},
               {"frame", nav ? kMavFrameGlobalRelativeAlt : kMavFrameMission},
               {"params", json(params)},
               {"type", "SimpleItem"}};
    if (nav) {
      it["AMSLAltAboveTerrain"] = nullptr;
      it["Altitude"] = 0;
      it["AltitudeMode"] = 1;
    }
    return it;
  }

  void set_speed(const json& step, json& items) {
    if (!step.contains("speed_mps")) return;
    const double s = step["speed_mps"].get<double>();
    if (!first_speed_) {
      first_speed_ = s;
      speed_ = s;
      return;
    }
    if (s == speed_) return;
    speed_ = s;
    items.push_back(simple(kDoChangeSpeed, {1, s, -1, 0, 0, 0, 0}, false));
  }

  void steps(const json& list, const std::string& ptr, json& items) {
    for (std::size_t i = 0; i < list.size(); ++i) step(list[i], ptr + "/" + std::to_string(i), items);
  }

  void step(const json& s, const std::string& ptr, json& items) {
    const auto g = std::exchange(last_goto_, std::nullopt);  // only the step just before counts
    for (const char* k : {"timeout_s", "on_fail"})
      if (s.contains(k)) warn("qgc.not_exported", ptr + "/" + k, std::string(k) + " has no QGroundControl equivalent");
    if (s.contains("repeat")) {
      const int first = seq_ + 1;
      steps(s["steps"], ptr + "/steps", items);
      if (seq_ < first) return;
      items.push_back(simple(kDoJump, {first, s["repeat"].get<int>() - 1, 0, 0, 0, 0, 0}, false));
      return;
    }
    if (s.contains("parallel")) {
      warn("qgc.not_exported", ptr + "/parallel", "parallel branches have no QGroundControl equivalent; dropped");
      return;
    }
    const std::string kind = s.value("do", "");
    if (kind == "goto") {
      set_speed(s, items);
      const auto p = lat_lon(s["to"]);
      items.push_back(simple(kNavWaypoint, {0, s.value("radius_m", 5.0), 0, nullptr, p.lat, p.lon, 0}, true));
      last_goto_ = LastGoto{items.size() - 1, p, s.contains("radius_m")};
      return;
    } else if (kind == "follow_path") {
      set_speed(s, items);
      warn("qgc.follow_path_as_waypoints", ptr, "follow_path becomes one waypoint per point (imported back as goto steps)");
      for (const auto& pt : s["path"]) {
        const auto p = lat_lon(pt);
        items.push_back(simple(kNavWaypoint, {0, 0, 0, nullptr, p.lat, p.lon, 0}, true));
      }
    } else if (kind == "station_keep") {
      const auto p = lat_lon(s["at"]);
      if (g && g->item + 1 == items.size() && near(g->at, p)) {
        // A goto ending where the station is: QGC's loiter (time counted from arrival) or
        // waypoint hold, as the import writes them, so a plan goes round the trip unchanged.
        json& wp = items[g->item];
        if (!g->has_radius) {
          const json seq = wp["doJumpId"];
          wp = simple(kNavLoiterTime, {s["duration_s"], 0, s.value("radius_m", 5.0), nullptr, p.lat, p.lon, 0}, true);
          wp["doJumpId"] = seq;
          --seq_;
          return;
        }
        if (!s.contains("radius_m")) {
          wp["params"][0] = s["duration_s"];
          return;
        }
      }
      items.push_back(simple(kNavLoiterTime, {s["duration_s"], 0, s.value("radius_m", 5.0), nullptr, p.lat, p.lon, 0}, true));
    } else if (kind == "survey_grid") {
      set_speed(s, items);
      items.push_back(survey(s, ptr));
    } else {
      warn("qgc.not_exported", ptr + "/do", "\"" + kind + "\" has no QGroundControl equivalent; dropped");
    }
  }

  json survey(const json& s, const std::string& ptr) {
    json polygon = json::array();
    for (const auto& pt : s["area"]) {
      const auto p = lat_lon(pt);
      polygon.push_back({p.lat, p.lon});
    }
    const PlanStep* checked = by_pointer_.count(ptr) ? by_pointer_.at(ptr) : nullptr;
    double angle = s.value("heading_deg", 0.0);
    json items = json::array(), visual = json::array();
    const int seq = ++seq_;
    if (checked != nullptr && checked->survey) {
      const auto& path = *checked->survey;
      if (!s.contains("heading_deg")) angle = std::fmod(path.heading_rad * 180.0 / std::numbers::pi + 360.0, 180.0);
      // The lines Gannet flies, so QGC draws them; QGC regenerates its own when edited.
      for (const auto& wp : path.waypoints) {
        const auto p = lat_lon(wp);
        items.push_back(simple(kNavWaypoint, {0, 0, 0, nullptr, p.lat, p.lon, 0}, true));
      }
      for (const auto& [a, b] : path.transects)
        for (const std::size_t k : {a, b}) {
          const auto p = lat_lon(path.waypoints[k]);
          visual.push_back({p.lat, p.lon});
        }
    } else if (!s.contains("heading_deg")) {
      warn("qgc.survey_heading", ptr, "no heading_deg and no generated path: exported with grid angle 0");
    }
    const double spacing = s["spacing_m"].get<double>();
    json camera = {{"AdjustedFootprintFrontal", spacing},
                   {"AdjustedFootprintSide", spacing},
                   {"CameraName", kManualCamera},
                   {"DistanceToSurface", 0},
                   {"DistanceToSurfaceRelative", true},
                   {"version", 1}};
    return {{"TransectStyleComplexItem",
             {{"CameraCalc", camera},
              {"CameraTriggerInTurnAround", true},
              {"FollowTerrain", false},
              {"HoverAndCapture", false},
              {"Items", items},
              {"Refly90Degrees", false},
              {"TurnAroundDistance", 0},
              {"VisualTransectPoints", visual},
              {"version", 1}}},
            {"angle", angle},
            {"complexItemType", "survey"},
            {"doJumpId", seq},
            {"entryLocation", 0},
            {"flyAlternateTransects", false},
            {"polygon", polygon},
            {"splitConcavePolygons", true},
            {"type", "ComplexItem"},
            {"version", 5}};
  }

  const json& plan_;
  const Plan& checked_;
  QgcConversion r_;
  std::optional<GeographicLib::LocalCartesian> geo_;
  std::map<std::string, const PlanStep*> by_pointer_;
  int seq_ = 0;
  std::optional<double> first_speed_;
  struct LastGoto {
    std::size_t item;  // its NAV_WAYPOINT in the items
    LatLon at;
    bool has_radius;
  };
  std::optional<LastGoto> last_goto_;  // set by a goto, cleared by every other step
  static bool near(const LatLon& a, const LatLon& b) {
    return std::abs(a.lat - b.lat) < 1e-7 && std::abs(a.lon - b.lon) < 1e-7;  // about a centimetre
  }
  double speed_ = 0, cruise_ = 1.0;
};

}  // namespace

QgcConversion import_qgc_plan(std::string_view text, std::string_view source, const QgcImportOptions& options) {
  return Importer(source, options).run(text);
}

QgcConversion export_qgc_plan(const nlohmann::json& plan_json, const Plan& checked) {
  return Exporter(plan_json, checked).run();
}

}  // namespace gannet::missions
