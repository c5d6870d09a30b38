#include "gannet/web/json_views.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "gannet/engine/pnml.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::web {

using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// JSON has no NaN: a diverged or absent value is null.
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

double num_or_nan(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return kNaN;
  return j[key].get<double>();
}

json time_or_null(double t) { return t < 0 ? json(nullptr) : json(t); }

}  // namespace

double heading_deg(double heading_rad) noexcept {
  if (!std::isfinite(heading_rad)) return heading_rad;
  double deg = math::rad_to_deg(math::wrap_two_pi(heading_rad));
  if (deg >= 360.0) deg -= 360.0;
  return deg;
}

json event_json(const storage::EventRecord& e) {
  json detail = json::object();
  if (!e.detail_json.empty()) {
    detail = json::parse(e.detail_json, nullptr, false);
    if (detail.is_discarded()) detail = e.detail_json;  // keep what was logged, as text
  }
  return {{"seq", e.seq},   {"t", e.sim_time_s},
          {"wall_ms", e.wall_ms}, {"kind", e.kind},
          {"name", e.name}, {"step", e.step.empty() ? json(nullptr) : json(e.step)},
          {"detail", std::move(detail)}};
}

std::optional<storage::EventRecord> event_from_json(const json& j) {
  if (!j.is_object()) return std::nullopt;
  if (!j.contains("seq") || !j["seq"].is_number_unsigned() || !j.contains("t") || !j["t"].is_number() ||
      !j.contains("kind") || !j["kind"].is_string() || !j.contains("name") || !j["name"].is_string())
    return std::nullopt;
  storage::EventRecord e;
  e.seq = j["seq"].get<std::uint64_t>();
  e.sim_time_s = j["t"].get<double>();
  e.wall_ms = j.contains("wall_ms") && j["wall_ms"].is_number_integer() ? j["wall_ms"].get<std::int64_t>() : 0;
  e.kind = j["kind"].get<std::string>();
  e.name = j["name"].get<std::string>();
  e.step = j.contains("step") && j["step"].is_string() ? j["step"].get<std::string>() : std::string();
  if (j.contains("detail")) {
    const auto& d = j["detail"];
    e.detail_json = d.is_string() ? d.get<std::string>() : d.dump();
  }
  return e;
}

json telemetry_json(const storage::TelemetryRecord& t) {
  json truth = nullptr;
  if (std::isfinite(t.true_n_m) && std::isfinite(t.true_e_m)) {
    truth = {{"n", t.true_n_m}, {"e", t.true_e_m}, {"heading_deg", num(heading_deg(t.true_heading_rad))},
             {"speed_mps", num(t.true_speed_mps)}};
  }
  return {{"t", t.sim_time_s},
          {"true", std::move(truth)},
          {"est",
           {{"n", num(t.est_n_m)}, {"e", num(t.est_e_m)}, {"heading_deg", num(heading_deg(t.est_heading_rad))},
            {"speed_mps", num(t.est_speed_mps)}}},
          {"cmd", {{"port_n", num(t.cmd_port_n)}, {"stbd_n", num(t.cmd_stbd_n)}}},
          {"cross_track_m", num(t.cross_track_m)},
          {"step", t.step.empty() ? json(nullptr) : json(t.step)}};
}

std::optional<storage::TelemetryRecord> telemetry_from_json(const json& j) {
  if (!j.is_object() || !j.contains("t") || !j["t"].is_number()) return std::nullopt;
  storage::TelemetryRecord t;
  t.sim_time_s = j["t"].get<double>();
  const json empty = json::object();
  const json& truth = j.contains("true") && j["true"].is_object() ? j["true"] : empty;
  const json& est = j.contains("est") && j["est"].is_object() ? j["est"] : empty;
  const json& cmd = j.contains("cmd") && j["cmd"].is_object() ? j["cmd"] : empty;
  auto rad = [](double deg) { return std::isfinite(deg) ? math::deg_to_rad(deg) : deg; };
  t.true_n_m = num_or_nan(truth, "n");
  t.true_e_m = num_or_nan(truth, "e");
  t.true_heading_rad = rad(num_or_nan(truth, "heading_deg"));
  t.true_speed_mps = num_or_nan(truth, "speed_mps");
  t.est_n_m = num_or_nan(est, "n");
  t.est_e_m = num_or_nan(est, "e");
  t.est_heading_rad = rad(num_or_nan(est, "heading_deg"));
  t.est_speed_mps = num_or_nan(est, "speed_mps");
  t.cmd_port_n = num_or_nan(cmd, "port_n");
  t.cmd_stbd_n = num_or_nan(cmd, "stbd_n");
  t.cross_track_m = num_or_nan(j, "cross_track_m");
  t.step = j.contains("step") && j["step"].is_string() ? j["step"].get<std::string>() : std::string();
  return t;
}

json contacts_json(const runtime::LoopSnapshot& s) {
  json out = json::array();
  for (std::size_t i = 0; i < s.contact_count && i < s.contacts.size(); ++i) {
    const runtime::ContactView& c = s.contacts[i];
    out.push_back({{"id", c.id},
                   {"name", c.name[0] != '\0' ? json(std::string(c.name.data())) : json(nullptr)},
                   {"position", {{"n", num(c.pos_ned_m.x())}, {"e", num(c.pos_ned_m.y())}}},
                   {"cog_deg", num(heading_deg(c.cog_rad))},
                   {"sog_mps", num(c.sog_mps)},
                   {"length_m", c.length_m > 0 ? num(c.length_m) : json(nullptr)},
                   {"range_m", num(c.range_m)},
                   {"cpa_m", num(c.cpa_m)},
                   {"tcpa_s", num(c.tcpa_s)},
                   {"age_s", num(c.age_s)},
                   {"warning", c.warning},
                   {"target", c.target}});
  }
  return out;
}

json loop_telemetry_json(const runtime::LoopSnapshot& s, bool simulated) {
  json truth = nullptr;
  if (simulated) {
    truth = {{"n", num(s.true_pos.x())}, {"e", num(s.true_pos.y())}, {"heading_deg", num(heading_deg(s.true_heading_rad))},
             {"speed_mps", num(s.speed_mps)}};
  }
  return {{"t", s.t_s},
          {"true", std::move(truth)},
          {"est",
           {{"n", num(s.est_pos.x())}, {"e", num(s.est_pos.y())}, {"heading_deg", num(heading_deg(s.est_heading_rad))},
            {"speed_mps", num(s.speed_mps)}}},
          {"cmd", {{"port_n", num(s.cmd_port_n)}, {"stbd_n", num(s.cmd_stbd_n)}}},
          {"cross_track_m", num(s.cross_track_m)},
          {"battery_pct", std::isfinite(s.battery_soc) ? json(std::round(s.battery_soc * 1000.0) / 10.0) : json(nullptr)},
          {"step", s.step.empty() ? json(nullptr) : json(s.step)},
          {"contacts", contacts_json(s)}};
}

namespace {
/// The battery supervisor's figures; null when the vehicle file has no battery.
json battery_json(const runtime::LoopSnapshot& l) {
  if (!std::isfinite(l.battery_soc)) return nullptr;
  return {{"soc_pct", std::round(l.battery_soc * 1000.0) / 10.0},
          {"remaining_wh", num(std::round(l.battery_remaining_wh * 10.0) / 10.0)},
          {"needed_wh", num(std::round(l.battery_needed_wh * 10.0) / 10.0)},
          {"endurance_s", num(std::round(l.battery_endurance_s))}};
}
}  // namespace

json status_json(const runtime::VehicleStatus& s) {
  const bool idle = !s.run.has_value();
  json steps = json::array();
  for (const auto& st : s.steps) {
    steps.push_back({{"id", st.id}, {"state", runtime::step_state_name(st.state)}, {"t_start", time_or_null(st.t_start)}, {"t_end", time_or_null(st.t_end)}});
  }
  json tasks = json::array();
  for (const auto& t : s.tasks) {
    tasks.push_back({{"name", t.name},       {"state", t.state},     {"rate_hz", num(t.rate_hz)},
                     {"exec_us_p99", num(t.exec_us_p99)}, {"budget_us", num(t.budget_us)},
                     {"overruns", t.overruns}, {"faults", t.faults}});
  }
  json alarms = json::array();
  for (const auto& a : s.alarms) alarms.push_back({{"t", a.t_s}, {"name", a.name}, {"message", a.message}});
  json drivers = json::array();
  for (const auto& d : s.drivers) {
    json j = {{"name", d.name}, {"kind", d.kind}, {"state", d.state}, {"health", d.health},
              {"reason", d.reason.empty() ? json(nullptr) : json(d.reason)},
              {"message", d.message.empty() ? json(nullptr) : json(d.message)}};
    if (d.nav) {
      const auto& h = *d.nav;
      j["counts"] = {{"bytes", d.bytes}, {"accepted", d.accepted}, {"rejected", d.rejected},
                     {"checksum_failures", d.checksum_failures}, {"garbage_bytes", d.garbage_bytes}, {"fixes", d.fixes},
                     {"depths", d.depths}};
      j["depth_m"] = d.depth_m ? num(*d.depth_m) : json(nullptr);
      j["depth_offset_m"] = d.depth_m ? num(d.depth_offset_m) : json(nullptr);
      j["window"] = {{"span_s", num(h.window_span_s)}, {"sentences", h.window_sentences},
                     {"checksum_failure_pct", num(100.0 * h.checksum_fraction)}, {"garbage_pct", num(100.0 * h.garbage_fraction)}};
      j["age_s"] = num(h.age_s);
      j["stale_after_s"] = num(h.stale_after_s);
      j["position_source"] = h.position;
    }
    drivers.push_back(std::move(j));
  }
  const auto& l = s.loop;
  json out = {{"vehicle", s.vehicle},
              {"state", s.state},
              {"run", idle ? json(nullptr) : json(*s.run)},
              {"plan_id", idle || s.plan_id.empty() ? json(nullptr) : json(s.plan_id)},
              {"plan_name", s.plan_name.empty() ? json(nullptr) : json(s.plan_name)},
              {"step", l.step.empty() ? json(nullptr) : json(l.step)},
              {"progress_pct", num(l.progress * 100.0)},
              {"eta_s", num(l.eta_s)},
              {"step_progress_pct", l.step.empty() ? json(nullptr) : num(l.step_progress * 100.0)},
              {"step_eta_s", l.step_eta_s < 0 ? json(nullptr) : num(l.step_eta_s)},
              {"t", l.t_s},
              {"last_seq", s.last_seq},
              {"paused", l.paused},
              {"holding", l.holding},
              {"waiting_for_navigation", l.waiting_for_navigation},
              {"link_lost", s.link_lost},
              {"position", {{"n", num(l.est_pos.x())}, {"e", num(l.est_pos.y())}}},
              {"heading_deg", num(heading_deg(l.est_heading_rad))},
              {"speed_mps", num(l.speed_mps)},
              {"cmd", {{"port_n", num(l.cmd_port_n)}, {"stbd_n", num(l.cmd_stbd_n)}}},
              {"cross_track_m", num(l.cross_track_m)},
              {"battery", battery_json(l)},
              {"steps", std::move(steps)},
              {"tasks", std::move(tasks)},
              {"drivers", std::move(drivers)},
              {"alarms", std::move(alarms)},
              {"contacts", contacts_json(l)},
              {"safety_distance_m", num(l.safety_distance_m)}};
  if (s.simulated) {
    out["true_position"] = {{"n", num(l.true_pos.x())}, {"e", num(l.true_pos.y())}};
    out["true_heading_deg"] = num(heading_deg(l.true_heading_rad));
  }
  return out;
}

json run_json(const storage::RunRecord& r) {
  return {{"run", r.id},
          {"plan_id", r.plan_hash},
          {"vehicle", r.vehicle},
          {"seed", r.seed},
          {"started_wall_ms", r.started_wall_ms},
          {"ended_wall_ms", r.ended_wall_ms ? json(*r.ended_wall_ms) : json(nullptr)},
          {"outcome", r.outcome}};
}

json net_json(const runtime::NetView& view) {
  json places = json::array(), transitions = json::array(), arcs = json::array();
  if (!view.mission) return {{"run", view.run}, {"plan_id", view.plan_id}, {"places", places}, {"transitions", transitions}, {"arcs", arcs}, {"dot", ""}};
  const auto& m = *view.mission;
  const auto& net = m.net;
  auto step_of = [&](const std::vector<missions::SourceRef>& sources, std::size_t i) -> json {
    if (i >= sources.size()) return nullptr;
    const int s = sources[i].step;
    if (s < 0 || static_cast<std::size_t>(s) >= m.steps.size()) return nullptr;
    return m.steps[static_cast<std::size_t>(s)].id;
  };
  auto tokens = [&](engine::PlaceId p) -> engine::Tokens { return p < view.marking.size() ? view.marking[p] : 0; };
  for (std::size_t p = 0; p < net.place_count(); ++p) {
    places.push_back({{"id", net.places()[p].id}, {"step", step_of(m.place_source, p)},
                      {"tokens", tokens(static_cast<engine::PlaceId>(p))}});
  }
  for (std::size_t ti = 0; ti < net.transition_count(); ++ti) {
    const auto& t = net.transitions()[ti];
    // Enabled by the marking (events and guards are the environment's choice).
    bool enabled = true;
    for (const auto& a : t.inputs) enabled = enabled && tokens(a.place) >= a.weight;
    for (const auto& a : t.reads) enabled = enabled && tokens(a.place) >= a.weight;
    for (const auto& a : t.inhibitors) enabled = enabled && tokens(a.place) < a.weight;
    transitions.push_back({{"id", t.id}, {"step", step_of(m.transition_source, ti)}, {"enabled", enabled}});
    for (const auto& a : t.inputs) arcs.push_back({{"from", net.place(a.place).id}, {"to", t.id}, {"weight", a.weight}, {"kind", "normal"}});
    for (const auto& a : t.outputs) arcs.push_back({{"from", t.id}, {"to", net.place(a.place).id}, {"weight", a.weight}, {"kind", "normal"}});
    for (const auto& a : t.reads) arcs.push_back({{"from", net.place(a.place).id}, {"to", t.id}, {"weight", a.weight}, {"kind", "read"}});
    for (const auto& a : t.inhibitors) arcs.push_back({{"from", net.place(a.place).id}, {"to", t.id}, {"weight", a.weight}, {"kind", "inhibitor"}});
  }
  std::ostringstream dot;
  if (view.marking.size() == net.place_count()) engine::write_dot(net, dot, view.marking);
  else engine::write_dot(net, dot);
  return {{"run", view.run}, {"plan_id", view.plan_id}, {"places", std::move(places)},
          {"transitions", std::move(transitions)}, {"arcs", std::move(arcs)}, {"dot", dot.str()}};
}

namespace {

const char* param_kind_name(primitives::ParamKind k) {
  switch (k) {
    case primitives::ParamKind::Number: return "number";
    case primitives::ParamKind::Integer: return "integer";
    case primitives::ParamKind::Text: return "text";
    case primitives::ParamKind::Choice: return "choice";
    case primitives::ParamKind::Point: return "point";
    case primitives::ParamKind::PointList: return "point_list";
    case primitives::ParamKind::TargetRef: return "target";
    case primitives::ParamKind::SignalName: return "signal";
    case primitives::ParamKind::Boolean: return "boolean";
  }
  return "unknown";
}

const char* lifecycle_name(primitives::Lifecycle l) {
  switch (l) {
    case primitives::Lifecycle::Tasks: return "tasks";
    case primitives::Lifecycle::RaiseSignal: return "raise_signal";
    case primitives::Lifecycle::WaitSignal: return "wait_signal";
  }
  return "unknown";
}

}  // namespace

json primitives_json(const primitives::PrimitiveRegistry& registry) {
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  json kinds = json::array();
  for (const auto& k : registry.kinds()) {
    json params = json::array();
    for (const auto& p : k.params) {
      json d = nullptr;
      if (p.default_number) d = p.kind == primitives::ParamKind::Boolean ? json(*p.default_number != 0.0) : json(*p.default_number);
      else if (p.default_text) d = *p.default_text;
      params.push_back({{"name", p.name},
                        {"kind", param_kind_name(p.kind)},
                        {"unit", p.unit},
                        {"required", p.required},
                        {"default", d},
                        {"min", opt(p.min)},
                        {"max", opt(p.max)},
                        {"exclusive_min", p.exclusive_min},
                        {"choices", p.choices},
                        {"min_items", p.min_items},
                        {"description", p.description}});
    }
    // The composition: the system tasks the step starts, with their parameter schemas (what
    // a step's "tasks" object may set).
    json uses = json::array();
    for (const auto& t : k.tasks) {
      json specs = json::array();
      for (const auto& spec : t.schema->specs()) {
        json d = std::visit([](const auto& v) { return json(v); }, spec.default_value);
        specs.push_back({{"name", spec.name}, {"type", std::string(tasks::to_string(spec.type))}, {"unit", spec.unit},
                         {"default", d}, {"min", opt(spec.min)}, {"max", opt(spec.max)}, {"description", spec.description}});
      }
      uses.push_back({{"task", t.task},
                      {"when", t.when_param.empty() ? json(nullptr) : json{{"param", t.when_param}, {"value", t.when_value}}},
                      {"params", std::move(specs)}});
    }
    kinds.push_back({{"name", k.name},
                     {"description", k.description},
                     {"lifecycle", lifecycle_name(k.lifecycle)},
                     {"motion", k.motion},
                     {"params", std::move(params)},
                     {"tasks", std::move(uses)}});
  }
  return {{"primitives", std::move(kinds)}};
}

}  // namespace gannet::web
