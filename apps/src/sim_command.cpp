// `gannet sim PLAN.json`: check, compile and run a plan closed-loop against the simulated
// vehicle (sensors -> filter -> primitives/guidance/control -> thrusters -> model).

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "serve.hpp"
#include "gannet/web/vehicle_api.hpp"
#include "gannet/web/vehicle_broker.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/runtime/vehicle.hpp"

namespace gannet::apps {

namespace {

using nlohmann::json;

struct SimArgs {
  std::string plan;
  std::string vehicle;
  std::uint64_t seed = 1;
  std::string current = "0@0";
  double speedup = 0;  // 0: as fast as possible
  bool realtime = false;
  double after_s = 0;  // keep simulating this long after the end, holding station
  double charge_pct = 100;  // battery state of charge at the start
  bool start_now = false;   // post the start at the first cycle (no start gate)
  double start_position_sigma_m = runtime::SimOptions{}.start_position_sigma_m;
  double start_current_sigma_mps = runtime::SimOptions{}.start_current_sigma_mps;
  double start_timeout_s = runtime::SimOptions{}.start_timeout_s;
  std::vector<std::string> gps_outages;  // FROM:TO, seconds of mission time
  std::vector<std::string> thruster_faults;  // T:PORT,STBD (fractions of force delivered)
  std::string db;
  std::string report;
  std::string svg;
  bool quiet = false;
  double log_rate_hz = 1.0;
  ServeArgs serve;
  BrokerArgs broker;
};

bool parse_current(const std::string& text, double& speed, double& dir_deg) {
  const auto at = text.find('@');
  if (at == std::string::npos) return false;
  try {
    std::size_t a = 0, b = 0;
    speed = std::stod(text.substr(0, at), &a);
    dir_deg = std::stod(text.substr(at + 1), &b);
    return a == at && b == text.size() - at - 1 && speed >= 0 && speed < 10 && std::isfinite(dir_deg);
  } catch (const std::exception&) {
    return false;
  }
}

json report_json(const runtime::RunReport& r) {
  json steps = json::array();
  for (const auto& s : r.steps) {
    steps.push_back({{"id", s.id},
                     {"state", runtime::step_state_name(s.state)},
                     {"t_start", s.t_start < 0 ? json(nullptr) : json(std::round(s.t_start * 100) / 100)},
                     {"t_end", s.t_end < 0 ? json(nullptr) : json(std::round(s.t_end * 100) / 100)},
                     {"cross_track_rms_m", s.cross_track_rms_m < 0 ? json(nullptr) : json(s.cross_track_rms_m)},
                     {"cross_track_max_m", s.cross_track_max_m < 0 ? json(nullptr) : json(s.cross_track_max_m)}});
  }
  auto opt = [](const auto& o) { return o ? json(*o) : json(nullptr); };
  json encounters = json::array();
  for (const auto& e : r.encounters)
    encounters.push_back({{"contact", e.contact},
                          {"situation", e.situation},
                          {"first_action_deg", opt(e.first_action_deg)},
                          {"t_action_s", e.first_action_deg ? json(e.t_action_s) : json(nullptr)},
                          {"tcpa_at_action_s", e.first_action_deg ? json(e.tcpa_at_action_s) : json(nullptr)},
                          {"range_at_action_m", e.first_action_deg ? json(e.range_at_action_m) : json(nullptr)},
                          {"cpa_m", opt(e.cpa_m)},
                          {"t_cpa_s", opt(e.t_cpa_s)},
                          {"rule_ok", e.rule_ok}});
  return {{"outcome", r.outcome},
          {"sim_time_s", r.sim_time_s},
          {"wall_time_s", r.wall_time_s},
          {"speedup", r.wall_time_s > 0 ? r.sim_time_s / r.wall_time_s : 0.0},
          {"steps", steps},
          {"track_length_m", r.track_length_m},
          {"cross_track_rms_m", r.cross_track_rms_m},
          {"cross_track_max_m", r.cross_track_max_m},
          {"survey_cross_track_rms_m", r.survey_cross_track_rms_m < 0 ? json(nullptr) : json(r.survey_cross_track_rms_m)},
          {"nav_error_rms_m", r.nav_error_rms_m},
          {"thrust_diff_std_n", r.thrust_diff_std_n},
          {"thrust_reversals", r.thrust_reversals},
          {"thrust_rate_rms_nps", r.thrust_rate_rms_nps},
          {"min_obstacle_distance_m", opt(r.min_obstacle_distance_m)},
          {"min_contact_distance_m", opt(r.min_contact_distance_m)},
          {"encounters", encounters},
          {"geofence_breaches", r.geofence_breaches},
          {"docked", opt(r.docked)},
          {"dock_rel_speed_mps", opt(r.dock_rel_speed_mps)},
          {"miss_distance_m", opt(r.miss_distance_m)},
          {"hold_after_max_m", opt(r.hold_after_max_m)},
          {"energy_used_wh", opt(r.energy_used_wh)},
          {"battery_soc_end", opt(r.battery_soc_end)},
          {"time_limited", r.time_limited},
          {"start_wait_s", r.start_wait_s},
          {"cycles", r.cycles}};
}

/// A "round" grid step (1, 2 or 5 × 10^k) giving about `lines` lines over `span`.
double nice_step(double span, double lines) {
  const double raw = std::max(span, 1e-9) / lines;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10.0 * p;
}

/// One time-series panel of the SVG below the map: `series` are (style, label, value of a
/// sample: NaN leaves a gap). Wrapped angles (`wrap` > 0, e.g. 360) are not joined across
/// the wrap: a polyline ends where consecutive samples differ by more than half of it.
struct Series {
  const char* style;
  const char* label;
  std::function<double(const runtime::TraceSample&)> value;
};
void write_panel(std::ostream& out, double top, double width, double height, const char* title, const char* unit,
                 const std::vector<runtime::TraceSample>& trace, const std::vector<Series>& series, double wrap = 0) {
  const double left = 60, right = 10, plot_w = width - left - right, plot_h = height - 40;
  double v0 = 1e18, v1 = -1e18;
  for (const auto& s : series)
    for (const auto& t : trace)
      if (const double v = s.value(t); std::isfinite(v)) v0 = std::min(v0, v), v1 = std::max(v1, v);
  if (wrap > 0) v0 = 0, v1 = wrap;
  if (!(v1 > v0)) v0 = (v0 > 1e17 ? 0 : v0) - 1, v1 = v0 + 2;
  const double t0 = trace.empty() ? 0 : trace.front().t_s, t1 = trace.empty() ? 1 : std::max(trace.back().t_s, t0 + 1);
  auto X = [&](double t) { return left + (t - t0) / (t1 - t0) * plot_w; };
  auto Y = [&](double v) { return top + 25 + (v1 - v) / (v1 - v0) * plot_h; };
  char buf[256];
  std::snprintf(buf, sizeof buf, "<text x=\"%.0f\" y=\"%.0f\" font-family=\"sans-serif\" font-size=\"13\">%s (%s)", left,
                top + 16, title, unit);
  out << buf;
  for (const auto& s : series) out << " — " << s.label;
  out << "</text>\n";
  std::snprintf(buf, sizeof buf, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"#ffffff\" stroke=\"#7f8c8d\"/>\n", left,
                top + 25, plot_w, plot_h);
  out << buf;
  const double vs = wrap > 0 ? 90.0 : nice_step(v1 - v0, 4);
  for (double v = std::ceil(v0 / vs) * vs; v <= v1 + 1e-9; v += vs) {
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#dfe6e9\"/><text x=\"%.1f\" y=\"%.1f\" "
                  "font-family=\"sans-serif\" font-size=\"11\" text-anchor=\"end\">%g</text>\n",
                  left, Y(v), left + plot_w, Y(v), left - 4, Y(v) + 4, v);
    out << buf;
  }
  const double ts = nice_step(t1 - t0, 8);
  for (double t = std::ceil(t0 / ts) * ts; t <= t1 + 1e-9; t += ts) {
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#dfe6e9\"/><text x=\"%.1f\" y=\"%.1f\" "
                  "font-family=\"sans-serif\" font-size=\"11\" text-anchor=\"middle\">%g s</text>\n",
                  X(t), top + 25, X(t), top + 25 + plot_h, X(t), top + 25 + plot_h + 13, t);
    out << buf;
  }
  for (const auto& s : series) {
    bool open = false;
    double last = 0;
    for (const auto& t : trace) {
      const double v = s.value(t);
      const bool gap = !std::isfinite(v) || (open && wrap > 0 && std::abs(v - last) > 0.5 * wrap);
      if (gap && open) out << "\"/>\n", open = false;
      if (!std::isfinite(v)) continue;
      if (!open) out << "<polyline fill=\"none\" " << s.style << " points=\"", open = true;
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", X(t.t_s), Y(v));
      out << buf;
      last = v;
    }
    if (open) out << "\"/>\n";
  }
}

/// Plan geometry and tracks as SVG, north up, scaled to fit 1000 px, with a grid and a scale
/// bar; below the map the run's thrust, cross-track and heading against time.
void write_svg(const std::string& path, const missions::Plan& plan, const std::vector<math::Vec2>& true_track,
               const std::vector<math::Vec2>& est_track, const std::vector<runtime::TraceSample>& trace) {
  std::vector<math::Vec2> all;
  std::vector<std::vector<math::Vec2>> plan_lines;
  std::function<void(const std::vector<missions::PlanStep>&)> walk = [&](const std::vector<missions::PlanStep>& steps) {
    for (const auto& s : steps) {
      for (const auto& b : s.branches) walk(b);
      walk(s.body);
      std::vector<math::Vec2> line;
      if (s.survey)
        for (const auto& p : s.survey->waypoints) line.emplace_back(p.north_m, p.east_m);
      for (const auto& [name, pts] : s.points)
        if (name != "area")
          for (const auto& p : pts) line.emplace_back(p.ned.north_m, p.ned.east_m);
      if (!line.empty()) plan_lines.push_back(line);
    }
  };
  walk(plan.steps);
  for (const auto& l : plan_lines) all.insert(all.end(), l.begin(), l.end());
  for (const auto& p : plan.limits.geofence) all.emplace_back(p.ned.north_m, p.ned.east_m);
  all.insert(all.end(), true_track.begin(), true_track.end());
  if (all.empty()) all.emplace_back(0, 0);
  double n0 = 1e18, n1 = -1e18, e0 = 1e18, e1 = -1e18;
  for (const auto& p : all) n0 = std::min(n0, p.x()), n1 = std::max(n1, p.x()), e0 = std::min(e0, p.y()), e1 = std::max(e1, p.y());
  const double margin = 20, span = std::max({n1 - n0, e1 - e0, 10.0}), scale = 1000.0 / (span + 2 * margin);
  auto X = [&](const math::Vec2& p) { return (p.y() - e0 + margin) * scale; };
  auto Y = [&](const math::Vec2& p) { return (n1 - p.x() + margin) * scale; };
  std::ofstream out(path);
  char buf[256];
  const double w = std::max(1000.0, (e1 - e0 + 2 * margin) * scale), map_h = (n1 - n0 + 2 * margin) * scale;
  constexpr double kPanel = 200;
  const double h = map_h + (trace.empty() ? 0 : 3 * kPanel);
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h << "\" viewBox=\"0 0 " << w << " " << h
      << "\">\n<rect width=\"100%\" height=\"100%\" fill=\"#f4f8fb\"/>\n";
  // Grid in round metres of north and east, labelled at the edges.
  const double step = nice_step(span, 8);
  for (double e = std::ceil((e0 - margin) / step) * step; e <= e1 + margin; e += step) {
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"0\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#dfe6e9\"/><text x=\"%.1f\" y=\"%.1f\" "
                  "font-family=\"sans-serif\" font-size=\"10\" fill=\"#7f8c8d\">E %g</text>\n",
                  X({0, e}), X({0, e}), map_h, X({0, e}) + 2, map_h - 4, e);
    out << buf;
  }
  for (double n = std::ceil((n0 - margin) / step) * step; n <= n1 + margin; n += step) {
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"0\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#dfe6e9\"/><text x=\"2\" y=\"%.1f\" "
                  "font-family=\"sans-serif\" font-size=\"10\" fill=\"#7f8c8d\">N %g</text>\n",
                  Y({n, 0}), w, Y({n, 0}), Y({n, 0}) - 2, n);
    out << buf;
  }
  out << "<text x=\"8\" y=\"18\" font-family=\"sans-serif\" font-size=\"14\">" << plan.name
      << " — plan (grey), true track (blue), estimate (orange); north up, grid " << step << " m</text>\n";
  {
    const double bar = step;  // scale bar: one grid step, bottom right
    const double x1 = w - 20, x0 = x1 - bar * scale, y = map_h - 20;
    std::snprintf(buf, sizeof buf,
                  "<path d=\"M%.1f %.1f v6 H%.1f v-6\" fill=\"none\" stroke=\"#2d3436\" stroke-width=\"2\"/>"
                  "<text x=\"%.1f\" y=\"%.1f\" font-family=\"sans-serif\" font-size=\"12\" text-anchor=\"middle\">%g m</text>\n",
                  x0, y - 6, x1, 0.5 * (x0 + x1), y - 10, bar);
    out << buf;
  }
  auto polyline = [&](const std::vector<math::Vec2>& pts, const char* style) {
    out << "<polyline fill=\"none\" " << style << " points=\"";
    for (const auto& p : pts) {
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", X(p), Y(p));
      out << buf;
    }
    out << "\"/>\n";
  };
  if (!plan.limits.geofence.empty()) {
    std::vector<math::Vec2> fence;
    for (const auto& p : plan.limits.geofence) fence.emplace_back(p.ned.north_m, p.ned.east_m);
    fence.push_back(fence.front());
    polyline(fence, "stroke=\"#c0392b\" stroke-width=\"2\" stroke-dasharray=\"8 6\"");
  }
  for (const auto& ob : plan.obstacles) {
    const math::Vec2 c(ob.center.ned.north_m, ob.center.ned.east_m);
    std::snprintf(buf, sizeof buf, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"#e67e22\" fill-opacity=\"0.35\"/>\n", X(c),
                  Y(c), ob.radius_m * scale);
    out << buf;
  }
  for (const auto& l : plan_lines) polyline(l, "stroke=\"#95a5a6\" stroke-width=\"1.5\"");
  polyline(est_track, "stroke=\"#e67e22\" stroke-width=\"1\"");
  polyline(true_track, "stroke=\"#2471a3\" stroke-width=\"1.5\"");
  if (!trace.empty()) {
    using S = runtime::TraceSample;
    write_panel(out, map_h, w, kPanel, "Thrust commands", "N", trace,
                {{"stroke=\"#c0392b\" stroke-width=\"1\"", "port (red)", [](const S& s) { return s.cmd_port_n; }},
                 {"stroke=\"#27ae60\" stroke-width=\"1\"", "starboard (green)", [](const S& s) { return s.cmd_stbd_n; }}});
    write_panel(out, map_h + kPanel, w, kPanel, "Cross-track error, true, on scored legs", "m", trace,
                {{"stroke=\"#2471a3\" stroke-width=\"1\"", "positive to starboard of the leg",
                  [](const S& s) { return s.cross_track_m; }}});
    auto deg360 = [](double rad) {
      const double d = std::fmod(math::rad_to_deg(rad), 360.0);
      return std::isfinite(d) ? (d < 0 ? d + 360.0 : d) : d;
    };
    write_panel(out, map_h + 2 * kPanel, w, kPanel, "Heading", "deg", trace,
                {{"stroke=\"#2471a3\" stroke-width=\"1.5\"", "true (blue)", [&](const S& s) { return deg360(s.true_heading_rad); }},
                 {"stroke=\"#e67e22\" stroke-width=\"1\"", "estimate (orange)", [&](const S& s) { return deg360(s.est_heading_rad); }}},
                360.0);
  }
  out << "</svg>\n";
}

std::string clock_text(double s) {
  const long t = std::lround(std::max(0.0, s));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

int run_sim(const SimArgs& a) {
  const bool listening = !a.serve.listen.empty();
  // A vehicle on a broker stays up like a served one: shores read its log and command it.
  const bool serving = listening || !a.broker.url.empty();
  if (a.plan.empty() && !serving) {
    std::fprintf(stderr, "gannet sim: give a PLAN (or --serve ADDR:PORT or --broker URL to wait for one)\n");
    return kExitUsage;
  }
  std::stringstream ss;
  if (!a.plan.empty()) {
    std::ifstream in(a.plan, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "gannet: %s: no such file\n", a.plan.c_str());
      return 2;
    }
    ss << in.rdbuf();
  }
  double cur_speed = 0, cur_dir = 0;
  if (!parse_current(a.current, cur_speed, cur_dir)) {
    std::fprintf(stderr, "gannet sim: --current expects SPEED@DIR_DEG (m/s, flowing towards DIR from north), e.g. 0.2@90 (got \"%s\")\n",
                 a.current.c_str());
    return kExitUsage;
  }
  std::vector<std::pair<double, double>> outages;
  for (const std::string& w : a.gps_outages) {
    double from = 0, to = 0;
    char tail = 0;
    if (std::sscanf(w.c_str(), "%lf:%lf%c", &from, &to, &tail) != 2 || !(from >= 0) || !(to > from)) {
      std::fprintf(stderr, "gannet sim: --gps-outage expects FROM:TO in seconds of mission time, FROM < TO, e.g. 300:420 (got \"%s\")\n",
                   w.c_str());
      return kExitUsage;
    }
    outages.emplace_back(from, to);
  }
  std::vector<runtime::SimOptions::ThrusterFault> faults;
  for (const std::string& w : a.thruster_faults) {
    runtime::SimOptions::ThrusterFault f;
    char tail = 0;
    if (std::sscanf(w.c_str(), "%lf:%lf,%lf%c", &f.t_s, &f.port, &f.stbd, &tail) != 3 || !(f.t_s >= 0) ||
        !(f.port >= 0 && f.port <= 1) || !(f.stbd >= 0 && f.stbd <= 1)) {
      std::fprintf(stderr,
                   "gannet sim: --thruster-fault expects T:PORT,STBD (from T seconds of mission time, the fraction 0..1 "
                   "of each thruster's force delivered), e.g. 600:0.4,1 (got \"%s\")\n",
                   w.c_str());
      return kExitUsage;
    }
    faults.push_back(f);
  }
  if (a.speedup < 0 || (a.speedup > 0 && a.realtime)) {
    std::fprintf(stderr, "gannet sim: give either --realtime or --speedup X (X > 0)\n");
    return kExitUsage;
  }
  std::string listen_address;
  std::uint16_t listen_port = 0;
  if (listening && !parse_listen(a.serve.listen, listen_address, listen_port)) return kExitUsage;
  if (!broker_args_ok(a.broker, "sim")) return kExitUsage;
  if (!tls_server_args_ok(a.serve.tls_cert, a.serve.tls_key, "sim")) return kExitUsage;

  // The vehicle: --vehicle overrides the plan's (without a plan: --vehicle, else DELFIM).
  std::optional<drivers::VehicleDefinition> vehicle;
  std::optional<missions::CheckReport> check;
  if (!a.plan.empty()) {
    const missions::VehicleLookup lookup = [&](const std::string& plan_vehicle) -> std::optional<missions::VehicleLimits> {
      const auto r = drivers::resolve_vehicle(a.vehicle.empty() ? plan_vehicle : a.vehicle);
      if (!r.ok()) return std::nullopt;
      vehicle = *r.vehicle;
      return runtime::vehicle_limits(*r.vehicle);
    };
    check.emplace(missions::check_plan(ss.str(), a.plan, lookup));
    for (const auto& d : check->warnings) std::fprintf(stderr, "warning: %s\n", d.to_string().c_str());
    if (!check->valid() || !check->verified()) {
      for (const auto& d : check->errors) std::fprintf(stderr, "error: %s\n", d.to_string().c_str());
      std::fprintf(stderr, "gannet sim: refusing to run %s: the plan %s\n", a.plan.c_str(),
                   check->valid() ? "failed verification" : "is invalid");
      return check->exit_code();
    }
  } else {
    const auto r = drivers::resolve_vehicle(a.vehicle.empty() ? "delfim" : a.vehicle);
    if (!r.ok()) {
      std::fprintf(stderr, "gannet sim: --vehicle %s: %s\n", a.vehicle.c_str(),
                   r.diagnostics.empty() ? "unknown vehicle" : r.diagnostics.front().to_string().c_str());
      return kExitUsage;
    }
    vehicle = *r.vehicle;
  }

  runtime::VehicleOptions vo;
  vo.vehicle = *vehicle;
  vo.db_path = a.db;
  vo.sim.seed = a.seed;
  vo.log_telemetry_hz = a.log_rate_hz;
  vo.sim.current_ned_mps = math::current_velocity_ned(cur_speed, math::deg_to_rad(cur_dir));
  vo.sim.after_s = a.after_s;
  vo.sim.battery_charge = a.charge_pct / 100.0;
  vo.sim.start_now = a.start_now;
  vo.sim.start_position_sigma_m = a.start_position_sigma_m;
  vo.sim.start_current_sigma_mps = a.start_current_sigma_mps;
  vo.sim.start_timeout_s = a.start_timeout_s;
  vo.sim.gps_outages = outages;
  vo.sim.thruster_faults = faults;
  // Served runs are watched: real time unless --speedup says otherwise.
  vo.speedup = a.realtime ? 1.0 : a.speedup > 0 ? a.speedup : serving ? 1.0 : 0.0;
  block_stop_signals();  // before any thread starts: SIGINT/SIGTERM come to wait_for_signal
  std::optional<runtime::Vehicle> car;
  try {
    car.emplace(vo);  // resumes a run left unfinished in --db (kill -9, power loss)
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gannet sim: run log %s: %s\n", a.db.c_str(), e.what());
    return kExitFailure;
  }
  std::unique_ptr<web::VehicleApi> api;
  std::unique_ptr<web::VehicleBroker> broker;
  if (serving) {
    try {
      ServeArgs served = a.serve;
      settle_token(served);
      if (listening) api = start_api(*car, served);
      if (!a.broker.url.empty()) broker = start_broker(*car, a.broker, served, a.log_rate_hz);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gannet sim: %s\n", e.what());
      return kExitFailure;
    }
  }
  const runtime::VehicleStatus resumed = car->status();
  if (!a.plan.empty()) {
    const auto upload = car->upload_plan(ss.str(), a.plan);
    if (resumed.run && resumed.state != "idle") {
      if (resumed.plan_id != upload.plan_id)
        std::fprintf(stderr,
                     "gannet sim: %s holds unfinished run %lld of another plan (%s): resumed it instead; run this plan "
                     "again after it\n",
                     a.db.c_str(), static_cast<long long>(*resumed.run), resumed.plan_name.c_str());
    } else if (auto started = car->start(upload.plan_id); !started.ok()) {
      std::fprintf(stderr, "gannet sim: cannot start %s: %s\n", a.plan.c_str(), started.message.c_str());
      return kExitFailure;
    }
  }
  const bool mission_running = car->status().run.has_value() && car->status().state != "idle";

  const bool tty = ::isatty(2) != 0 && !a.quiet;
  int last_decile = -1;
  auto progress = [&](const runtime::LoopSnapshot& s) {
    if (a.quiet || (s.t_s == 0 && s.step.empty())) return;  // nothing published yet
    if (tty) {
      const int width = 30, filled = static_cast<int>(s.progress * width);
      std::fprintf(stderr, "\r[%.*s%*s] %3.0f%%  %-16.16s  sim %s  ETA %s%s", filled, "##############################",
                   width - filled, "", 100 * s.progress, s.step.c_str(), clock_text(s.t_s).c_str(),
                   clock_text(s.eta_s).c_str(), s.paused ? "  PAUSED" : "");
      std::fflush(stderr);
    } else if (static_cast<int>(s.progress * 10) != last_decile) {
      last_decile = static_cast<int>(s.progress * 10);
      std::fprintf(stderr, "%3.0f%%  step %s  sim %s  ETA %s\n", 100 * s.progress, s.step.c_str(), clock_text(s.t_s).c_str(),
                   clock_text(s.eta_s).c_str());
    }
  };
  std::optional<runtime::RunReport> done;
  int signal = 0;
  if (mission_running) {
    while (!(done = car->wait(0.0)) && signal == 0) {
      progress(car->status().loop);
      signal = wait_for_signal(0.1);
    }
  }
  if (!serving && signal != 0) {
    // Ctrl-C: stop cleanly and still write what there is (report, track, log so far).
    std::fprintf(stderr, "\ngannet sim: stopping (signal %d)%s\n", signal,
                 !a.db.empty() ? "; the mission is checkpointed and resumes when started again with the same --db" : "");
    car->stop();
    done = car->last_report();
    if (!done) return kExitFailure;
  }
  if (serving) {
    if (done) {
      if (tty) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "gannet sim: mission %s; still serving (Ctrl-C to stop)\n", done->outcome.c_str());
    }
    while (signal == 0) signal = wait_for_signal(1.0);
    std::fprintf(stderr, "gannet sim: stopping (signal %d)%s\n", signal,
                 !a.db.empty() && (car->status().state == "running" || car->status().state == "paused")
                     ? "; the mission is checkpointed and resumes when started again with the same --db"
                     : "");
    if (broker) broker->stop();
    if (api) api->stop();
    if (!done) {
      // Stopped mid-mission: as without --serve, stop the run cleanly (checkpointed) and still
      // write its report, track and log so far.
      car->stop();
      done = car->last_report();
    }
    if (!done) return kExitOk;
  }
  const runtime::RunReport report = *done;
  json timing = nullptr;
  if (auto t = car->loop_timing()) {
    timing = json{{"cycles", t->cycles},
                  {"jitter_ms", {{"p50", t->jitter_p50_ms}, {"p99", t->jitter_p99_ms}, {"max", t->jitter_max_ms}}},
                  {"compute_us", {{"p50", t->compute_p50_us}, {"p99", t->compute_p99_us}, {"max", t->compute_max_us}}}};
    if (!a.quiet)
      std::fprintf(stderr, "\nloop: jitter p50 %.3f ms, p99 %.3f ms, max %.3f ms; compute p50 %.1f us, p99 %.1f us\n",
                   t->jitter_p50_ms, t->jitter_p99_ms, t->jitter_max_ms, t->compute_p50_us, t->compute_p99_us);
  }
  if (tty) std::fprintf(stderr, "\n");

  if (!a.report.empty()) {
    std::ofstream out(a.report);
    if (!out) {
      std::fprintf(stderr, "gannet sim: cannot write %s\n", a.report.c_str());
      return kExitFailure;
    }
    json j = report_json(report);
    if (!timing.is_null()) j["loop"] = timing;
    out << j.dump(2) << '\n';
  }
  if (!a.svg.empty() && car) write_svg(a.svg, *check->plan, car->true_track(), car->est_track(), car->trace());
  if (!a.quiet) {
    std::printf("%s: %s after %s of mission time (%.2f s wall, %.0fx real time)\n",
                check ? check->plan->name.c_str() : "mission",
                report.outcome.c_str(), clock_text(report.sim_time_s).c_str(), report.wall_time_s,
                report.wall_time_s > 0 ? report.sim_time_s / report.wall_time_s : 0.0);
    std::printf("  track %.0f m, cross-track RMS %.2f m (max %.2f m), navigation error RMS %.2f m", report.track_length_m,
                report.cross_track_rms_m, report.cross_track_max_m, report.nav_error_rms_m);
    if (report.survey_cross_track_rms_m >= 0) std::printf(", survey transects %.2f m", report.survey_cross_track_rms_m);
    if (report.min_obstacle_distance_m) std::printf(", closest obstacle %.1f m", *report.min_obstacle_distance_m);
    if (report.min_contact_distance_m) std::printf(", closest vessel %.1f m", *report.min_contact_distance_m);
    std::printf("\n");
    for (const auto& e : report.encounters)
      std::printf("  encounter %s: %s, first action %s, CPA %s%s\n", e.contact.c_str(), e.situation.c_str(),
                  e.first_action_deg ? (std::to_string(static_cast<int>(std::lround(*e.first_action_deg))) + " deg").c_str() : "none",
                  e.cpa_m ? (std::to_string(static_cast<int>(std::lround(*e.cpa_m))) + " m").c_str() : "-",
                  e.rule_ok ? "" : "  (rule not kept)");
    std::printf("  thrusters cruising: differential std %.1f N, %d reversals, rate RMS %.1f N/s\n", report.thrust_diff_std_n,
                report.thrust_reversals, report.thrust_rate_rms_nps);
    for (const auto& s : report.steps)
      std::printf("  %-18s %-8s %s -> %s%s\n", s.id.c_str(), std::string(runtime::step_state_name(s.state)).c_str(), s.t_start < 0 ? "-" : clock_text(s.t_start).c_str(),
                  s.t_end < 0 ? "-" : clock_text(s.t_end).c_str(),
                  s.cross_track_rms_m < 0 ? "" : ("  cross-track RMS " + std::to_string(std::round(s.cross_track_rms_m * 100) / 100).substr(0, 4) + " m").c_str());
  }
  return report.outcome == "completed" ? kExitOk : kExitFailure;
}

}  // namespace

void register_sim_command(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<SimArgs>();
  auto* sim = app.add_subcommand("sim", "Run a plan closed-loop against the simulated vehicle");
  sim->add_option("PLAN", a->plan, "Plan file (JSON, docs/plans.md); optional with --serve");
  sim->add_option("--vehicle", a->vehicle, "Built-in vehicle name or vehicle file (default: the plan's)");
  sim->add_option("--seed", a->seed, "Seed of sensor noise and disturbances")->capture_default_str();
  sim->add_option("--current", a->current, "Water current SPEED@DIR_DEG (m/s, flowing towards DIR)")->capture_default_str();
  auto* speedup = sim->add_option("--speedup", a->speedup, "Run at X times real time (default: as fast as possible)")
                      ->check(CLI::PositiveNumber);
  sim->add_flag("--realtime", a->realtime, "Run in real time")->excludes(speedup);
  sim->add_option("--db", a->db, "SQLite run log (plans, runs, events, telemetry, checkpoints)");
  sim->add_option("--log-rate", a->log_rate_hz, "Telemetry rows per second of mission time in the run log")
      ->check(CLI::Range(0.01, 50.0))
      ->capture_default_str();
  sim->add_option("--report", a->report, "Write the run report (JSON)");
  sim->add_option("--after", a->after_s,
                  "Keep simulating S seconds of mission time after the end, holding station (report: hold_after_max_m)")
      ->check(CLI::Range(0.0, 86400.0));
  sim->add_option("--charge", a->charge_pct,
                  "Battery state of charge at the start, percent (the vehicle file's battery; default full)")
      ->check(CLI::Range(0.0, 100.0));
  sim->add_option("--gps-outage", a->gps_outages,
                  "FROM:TO seconds after the mission's start without GPS fixes (repeatable), to rehearse the navigation "
                  "supervisor");
  sim->add_option("--thruster-fault", a->thruster_faults,
                  "T:PORT,STBD: from T seconds after the mission's start each thruster delivers that fraction of its force "
                  "(repeatable), to rehearse the actuator fault detector");
  auto* start_now = sim->add_flag("--start-now", a->start_now,
                                  "Start the mission at the first cycle, without waiting for navigation to be ready");
  sim->add_option("--start-position-sigma", a->start_position_sigma_m,
                  "Start gate: the mission starts once the position's 1 sigma is at most M metres")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str()
      ->excludes(start_now);
  sim->add_option("--start-current-sigma", a->start_current_sigma_mps,
                  "Start gate: ... and, for a filter that estimates the current, the current's 1 sigma at most V m/s")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str()
      ->excludes(start_now);
  sim->add_option("--start-timeout", a->start_timeout_s,
                  "Start gate: after S seconds of waiting the mission starts anyway, with an alarm nav.not_ready")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str()
      ->excludes(start_now);
  sim->add_option("--svg", a->svg, "Draw plan, obstacles and true/estimated track (SVG)");
  sim->add_flag("--quiet", a->quiet, "No progress or summary");
  sim->add_option("--serve", a->serve.listen,
                  "Serve the vehicle API and web UI on ADDR:PORT (docs/api.md; port 0: any free one); runs in real "
                  "time unless --speedup, and keeps serving after the mission until Ctrl-C");
  add_serve_options(*sim, a->serve);
  add_broker_options(*sim, a->broker);
  sim->callback([a, &exit_code] { exit_code = run_sim(*a); });
}

}  // namespace gannet::apps
