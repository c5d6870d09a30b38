#include "gannet/drivers/driver_set.hpp"

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "gannet/drivers/device_uri.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::drivers {

namespace {
using Json = nlohmann::json;

void add(math::Diagnostics& d, std::string code, std::string pointer, std::string message, std::string_view source) {
  d.push_back({std::move(code), std::move(pointer), std::move(message), std::string(source)});
}
}  // namespace

DriverConfigResult parse_driver_config(std::string_view text, std::string_view source) {
  DriverConfigResult r;
  auto& d = r.diagnostics;
  const Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    add(d, "config.json", "", "not a JSON object", source);
    return r;
  }
  if (!j.contains("format") || j["format"] != "gannet-vehicle-config-1")
    add(d, "config.format", "/format", "expected \"gannet-vehicle-config-1\"", source);
  DriverConfig c;
  const auto& o = j.contains("origin") ? j["origin"] : Json();
  auto number = [&](const char* key, double lo, double hi, double& out, bool required) {
    if (!o.is_object() || !o.contains(key)) {
      if (required) add(d, "config.origin", std::string("/origin/") + key, "required number", source);
      return;
    }
    if (!o[key].is_number() || o[key].get<double>() < lo || o[key].get<double>() > hi) {
      add(d, "config.origin", std::string("/origin/") + key,
          "must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", source);
      return;
    }
    out = o[key].get<double>();
  };
  double lat = 0.0, lon = 0.0, h = 0.0;
  number("lat_deg", -90.0, 90.0, lat, true);
  number("lon_deg", -180.0, 180.0, lon, true);
  number("height_m", -1000.0, 10000.0, h, false);
  c.origin = {math::deg_to_rad(lat), math::deg_to_rad(lon), h};
  if (!j.contains("drivers") || !j["drivers"].is_array()) {
    add(d, "config.drivers", "/drivers", "required array", source);
  } else {
    std::set<std::string> names;
    for (std::size_t i = 0; i < j["drivers"].size(); ++i) {
      const Json& e = j["drivers"][i];
      const std::string at = "/drivers/" + std::to_string(i);
      if (!e.is_object()) {
        add(d, "config.driver", at, "must be an object", source);
        continue;
      }
      DriverSpec s;
      if (!e.contains("name") || !e["name"].is_string() || e["name"].get<std::string>().empty()) {
        add(d, "config.driver.name", at + "/name", "required non-empty string", source);
      } else {
        s.name = e["name"];
        if (!names.insert(s.name).second)
          add(d, "config.driver.duplicate", at + "/name", "duplicate driver name \"" + s.name + "\"", source);
      }
      if (!e.contains("kind") || !e["kind"].is_string() || (e["kind"] != "nav" && e["kind"] != "can_actuators")) {
        add(d, "config.driver.kind", at + "/kind", "must be \"nav\" or \"can_actuators\"", source);
      } else {
        s.kind = e["kind"];
      }
      if (!e.contains("uri") || !e["uri"].is_string() || !parse_device_uri(e["uri"].get<std::string>())) {
        add(d, "config.driver.uri", at + "/uri", "required device URI (scheme://...)", source);
      } else {
        s.uri = e["uri"];
      }
      s.simulated_nodes = e.value("simulated_nodes", false);
      if (s.simulated_nodes && s.uri.rfind("loopback://", 0) != 0)
        add(d, "config.driver.uri", at + "/uri", "simulated_nodes needs a loopback:// bus", source);
      if (e.contains("params")) {
        if (!e["params"].is_object()) {
          add(d, "config.driver.params", at + "/params", "must be an object", source);
        } else {
          for (const auto& [k, v] : e["params"].items()) {
            if (v.is_boolean()) {
              s.params[k] = v.get<bool>();
            } else if (v.is_number_integer()) {
              s.params[k] = v.get<std::int64_t>();
            } else if (v.is_number()) {
              s.params[k] = v.get<double>();
            } else if (v.is_string()) {
              s.params[k] = v.get<std::string>();
            } else {
              add(d, "config.driver.params", at + "/params/" + k, "must be a number, boolean or string", source);
            }
          }
        }
      }
      c.drivers.push_back(std::move(s));
    }
  }
  if (d.empty()) r.config = std::move(c);
  return r;
}

DriverSet::DriverSet(const math::LocalTangentPlane& plane, DriverIo::Clock clock)
    : plane_(plane), io_(clock ? std::make_unique<DriverIo>(std::move(clock)) : std::make_unique<DriverIo>()) {}

void DriverSet::step_simulated_nodes(math::Time now) noexcept {
  for (auto& a : actuators_)
    for (auto& n : a.nodes) n->step(now);
}

struct DriverSetBuilder {
  static std::unique_ptr<DriverSet> make(const math::LocalTangentPlane& plane, DriverIo::Clock clock) {
    return std::unique_ptr<DriverSet>(new DriverSet(plane, std::move(clock)));
  }
};

OpenDriversResult open_drivers(const DriverConfig& config, DriverIo::Clock clock) {
  OpenDriversResult r;
  auto set = DriverSetBuilder::make(math::LocalTangentPlane(config.origin), std::move(clock));
  for (std::size_t i = 0; i < config.drivers.size(); ++i) {
    const DriverSpec& s = config.drivers[i];
    const std::string at = "/drivers/" + std::to_string(i);
    std::error_code ec;
    if (s.kind == "nav") {
      auto src = open_nav_source(s.uri, set->plane(), set->io(), ec);
      if (!src) {
        r.diagnostics.push_back({"config.driver.uri", at + "/uri", "not a navigation source URI: " + s.uri, s.name});
        continue;
      }
      double stale_s = 0.0;
      if (const auto it = s.params.find("stale_s"); it != s.params.end()) {
        const double* real = std::get_if<double>(&it->second);
        const std::int64_t* whole = std::get_if<std::int64_t>(&it->second);
        stale_s = real ? *real : whole ? static_cast<double>(*whole) : -1.0;
        if (!(stale_s > 0.0 && stale_s <= 3600.0)) {
          r.diagnostics.push_back({"config.driver.params", at + "/params/stale_s", "must be a number of seconds > 0 and <= 3600", s.name});
          stale_s = 0.0;
        }
      }
      set->nav().push_back({s.name, std::move(src), stale_s});
    } else {
      DriverSet::Actuators a;
      a.name = s.name;
      a.bus = open_can_bus(s.uri, set->io(), ec);
      if (!a.bus) {
        r.diagnostics.push_back({"config.driver.uri", at + "/uri", "not a CAN bus URI: " + s.uri, s.name});
        continue;
      }
      a.task = std::make_unique<ActuatorTask>(*a.bus);
      for (auto& diag : a.task->configure(s.params)) {
        diag.pointer = at + "/params" + diag.pointer;
        r.diagnostics.push_back(diag);
      }
      if (s.simulated_nodes) {
        for (std::uint8_t node : {actuator::kPortNode, actuator::kStbdNode}) {
          a.node_buses.push_back(open_can_bus(s.uri, set->io(), ec));
          ThrusterNodeConfig nc;
          nc.node = node;
          a.nodes.push_back(std::make_unique<ThrusterNode>(*a.node_buses.back(), nc));
        }
      }
      set->actuators().push_back(std::move(a));
    }
  }
  if (!r.diagnostics.empty()) return r;
  set->io().start();
  r.drivers = std::move(set);
  return r;
}

}  // namespace gannet::drivers
