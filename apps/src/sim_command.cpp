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
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/engine/pnml.hpp"
#include "gannet/runtime/mission_runner.hpp"
#include "gannet/storage/database.hpp"
#include "gannet/storage/log_writer.hpp"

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
  std::string db;
  std::string report;
  std::string svg;
  bool quiet = false;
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
                     {"state", s.state},
                     {"t_start", s.t_start < 0 ? json(nullptr) : json(std::round(s.t_start * 100) / 100)},
                     {"t_end", s.t_end < 0 ? json(nullptr) : json(std::round(s.t_end * 100) / 100)}});
  }
  auto opt = [](const auto& o) { return o ? json(*o) : json(nullptr); };
  return {{"outcome", r.outcome},
          {"sim_time_s", r.sim_time_s},
          {"wall_time_s", r.wall_time_s},
          {"speedup", r.wall_time_s > 0 ? r.sim_time_s / r.wall_time_s : 0.0},
          {"steps", steps},
          {"track_length_m", r.track_length_m},
          {"cross_track_rms_m", r.cross_track_rms_m},
          {"cross_track_max_m", r.cross_track_max_m},
          {"nav_error_rms_m", r.nav_error_rms_m},
          {"min_obstacle_distance_m", opt(r.min_obstacle_distance_m)},
          {"geofence_breaches", r.geofence_breaches},
          {"docked", opt(r.docked)},
          {"dock_rel_speed_mps", opt(r.dock_rel_speed_mps)},
          {"miss_distance_m", opt(r.miss_distance_m)},
          {"cycles", r.cycles}};
}

/// Plan geometry and tracks as SVG, north up, 1 px per metre scaled to fit 1000 px.
void write_svg(const std::string& path, const missions::Plan& plan, const runtime::MissionRunner& runner) {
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
  all.insert(all.end(), runner.true_track().begin(), runner.true_track().end());
  if (all.empty()) all.emplace_back(0, 0);
  double n0 = 1e18, n1 = -1e18, e0 = 1e18, e1 = -1e18;
  for (const auto& p : all) n0 = std::min(n0, p.x()), n1 = std::max(n1, p.x()), e0 = std::min(e0, p.y()), e1 = std::max(e1, p.y());
  const double margin = 20, span = std::max({n1 - n0, e1 - e0, 10.0}), scale = 1000.0 / (span + 2 * margin);
  auto X = [&](const math::Vec2& p) { return (p.y() - e0 + margin) * scale; };
  auto Y = [&](const math::Vec2& p) { return (n1 - p.x() + margin) * scale; };
  std::ofstream out(path);
  char buf[128];
  const double w = (e1 - e0 + 2 * margin) * scale, h = (n1 - n0 + 2 * margin) * scale;
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h << "\" viewBox=\"0 0 " << w << " " << h
      << "\">\n<rect width=\"100%\" height=\"100%\" fill=\"#f4f8fb\"/>\n";
  out << "<text x=\"8\" y=\"18\" font-family=\"sans-serif\" font-size=\"14\">" << plan.name
      << " — plan (grey), true track (blue), estimate (orange); north up</text>\n";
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
  polyline(runner.est_track(), "stroke=\"#e67e22\" stroke-width=\"1\"");
  polyline(runner.true_track(), "stroke=\"#2471a3\" stroke-width=\"1.5\"");
  out << "</svg>\n";
}

std::string clock_text(double s) {
  const long t = std::lround(std::max(0.0, s));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

int run_sim(const SimArgs& a) {
  std::ifstream in(a.plan, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "gannet: %s: no such file\n", a.plan.c_str());
    return 2;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  double cur_speed = 0, cur_dir = 0;
  if (!parse_current(a.current, cur_speed, cur_dir)) {
    std::fprintf(stderr, "gannet sim: --current expects SPEED@DIR_DEG (m/s, flowing towards DIR from north), e.g. 0.2@90 (got \"%s\")\n",
                 a.current.c_str());
    return kExitUsage;
  }
  if (a.speedup < 0 || (a.speedup > 0 && a.realtime)) {
    std::fprintf(stderr, "gannet sim: give either --realtime or --speedup X (X > 0)\n");
    return kExitUsage;
  }

  // The vehicle: --vehicle overrides the plan's.
  std::optional<drivers::VehicleDefinition> vehicle;
  const missions::VehicleLookup lookup = [&](const std::string& plan_vehicle) -> std::optional<missions::VehicleLimits> {
    const auto r = drivers::resolve_vehicle(a.vehicle.empty() ? plan_vehicle : a.vehicle);
    if (!r.ok()) return std::nullopt;
    vehicle = *r.vehicle;
    return missions::VehicleLimits{r.vehicle->model_max_speed_mps(), 2.0 * r.vehicle->length_m};
  };
  const missions::CheckReport check = missions::check_plan(ss.str(), a.plan, lookup);
  for (const auto& d : check.warnings) std::fprintf(stderr, "warning: %s\n", d.to_string().c_str());
  if (!check.valid() || !check.verified()) {
    for (const auto& d : check.errors) std::fprintf(stderr, "error: %s\n", d.to_string().c_str());
    std::fprintf(stderr, "gannet sim: refusing to run %s: the plan %s\n", a.plan.c_str(),
                 check.valid() ? "failed verification" : "is invalid");
    return check.exit_code();
  }

  runtime::SimOptions options;
  options.seed = a.seed;
  options.current_ned_mps = math::current_velocity_ned(cur_speed, math::deg_to_rad(cur_dir));
  options.planned_length_m = check.stats.length_m;
  options.planned_duration_s = check.stats.duration_s;
  runtime::MissionRunner runner(*check.mission, *vehicle, options);

  // The run log: plan and compiled net, the run, then events, telemetry (1 Hz) and checkpoints
  // (every 10 s of mission time) through the writer thread; the loop never waits on disk.
  std::unique_ptr<storage::LogWriter> writer;
  std::int64_t run_id = 0;
  std::optional<storage::Database> db;
  const auto wall_ms = [] {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  };
  if (!a.db.empty()) {
    try {
      db.emplace(storage::Database::open(a.db));
      std::uint64_t h = 1469598103934665603ull;  // FNV-1a of the plan text: the plan's content hash
      for (const char c : ss.str()) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
      char hash[17];
      std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(h));
      std::ostringstream pnml;
      engine::write_pnml(check.mission->net, pnml);
      db->put_plan({hash, check.plan->name, ss.str(), pnml.str(), wall_ms()});
      storage::RunRecord run;
      run.plan_hash = hash;
      run.vehicle = vehicle->name;
      run.config_json = json{{"seed", a.seed}, {"current", a.current}, {"plan", a.plan}}.dump();
      run.seed = a.seed;
      run.started_wall_ms = wall_ms();
      run_id = db->begin_run(run);
      writer = std::make_unique<storage::LogWriter>(a.db, run_id);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gannet sim: run log %s: %s\n", a.db.c_str(), e.what());
      return kExitFailure;
    }
  }
  std::size_t logged = 0;
  double next_telemetry = 0, next_checkpoint = 10;
  auto log_cycle = [&] {
    if (!writer) return;
    const auto& log = runner.log();
    for (; logged < log.size(); ++logged) {
      const auto& e = log[logged];
      if (!writer->push(storage::EventRecord{e.seq, e.t_s, wall_ms(), e.kind, e.name, e.step, "{}"}))
        std::fprintf(stderr, "gannet sim: run log queue full at event %llu\n", static_cast<unsigned long long>(e.seq));
    }
    const auto& s = runner.snapshot();
    if (s.t_s >= next_telemetry) {
      next_telemetry += 1.0;
      writer->push(storage::TelemetryRecord{s.t_s, s.true_pos.x(), s.true_pos.y(), s.true_heading_rad, s.speed_mps,
                                            s.est_pos.x(), s.est_pos.y(), s.est_heading_rad, s.speed_mps, s.cmd_port_n,
                                            s.cmd_stbd_n, s.cross_track_m, s.step});
    }
    if (s.t_s >= next_checkpoint || runner.finished()) {
      next_checkpoint += 10.0;
      const auto snap = runner.executor().snapshot();
      json state = {{"marking", snap.marking}, {"latched", snap.latched_events}, {"firings", snap.firings}, {"t_s", s.t_s}};
      writer->push(storage::Checkpoint{log.empty() ? 0 : log.back().seq, s.t_s, state.dump()});
    }
  };

  const bool tty = ::isatty(2) != 0 && !a.quiet;
  int last_decile = -1;
  auto progress = [&](const runtime::LoopSnapshot& s) {
    if (a.quiet) return;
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

  runtime::RunReport report;
  json timing = nullptr;  // paced runs: loop period jitter and compute time
  const double pace = a.realtime ? 1.0 : a.speedup;
  if (pace > 0) {
    // Paced on absolute deadlines so the loop does not drift.
    const auto start = std::chrono::steady_clock::now();
    const double dt = 1.0 / options.control_rate_hz;
    std::uint64_t n = 0;
    const auto wall0 = std::chrono::steady_clock::now();
    std::vector<double> late_ms, compute_us;  // wake-up lateness and per-cycle compute
    auto deadline = start;
    while (true) {
      const auto woke = std::chrono::steady_clock::now();
      if (n > 0) late_ms.push_back(std::chrono::duration<double, std::milli>(woke - deadline).count());
      const bool more = runner.cycle();
      compute_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - woke).count());
      if (!more) break;
      ++n;
      log_cycle();
      if (n % 25 == 0) progress(runner.snapshot());
      deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(static_cast<double>(n) * dt / pace));
      std::this_thread::sleep_until(deadline);
    }
    report = runner.report();
    report.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    auto pct = [](std::vector<double> v, double q) {
      if (v.empty()) return 0.0;
      std::sort(v.begin(), v.end());
      return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
    };
    timing = json{{"cycles", compute_us.size()},
                  {"jitter_ms", {{"p50", pct(late_ms, 0.5)}, {"p99", pct(late_ms, 0.99)}, {"max", pct(late_ms, 1.0)}}},
                  {"compute_us", {{"p50", pct(compute_us, 0.5)}, {"p99", pct(compute_us, 0.99)}, {"max", pct(compute_us, 1.0)}}}};
    if (!a.quiet)
      std::fprintf(stderr, "\nloop: jitter p50 %.3f ms, p99 %.3f ms, max %.3f ms; compute p50 %.1f us, p99 %.1f us\n",
                   pct(late_ms, 0.5), pct(late_ms, 0.99), pct(late_ms, 1.0), pct(compute_us, 0.5), pct(compute_us, 0.99));
  } else {
    const auto wall0 = std::chrono::steady_clock::now();
    std::uint64_t n = 0;
    while (runner.cycle()) {
      log_cycle();
      if (++n % 2000 == 0) progress(runner.snapshot());
    }
    log_cycle();
    report = runner.report();
    report.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  }
  if (writer) {
    log_cycle();
    writer->flush();
    if (auto err = writer->error()) std::fprintf(stderr, "gannet sim: run log: %s\n", err->c_str());
    writer.reset();
    db->end_run(run_id, report.outcome, wall_ms());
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
  if (!a.svg.empty()) write_svg(a.svg, *check.plan, runner);
  if (!a.quiet) {
    std::printf("%s: %s after %s of mission time (%.2f s wall, %.0fx real time)\n", check.plan->name.c_str(),
                report.outcome.c_str(), clock_text(report.sim_time_s).c_str(), report.wall_time_s,
                report.wall_time_s > 0 ? report.sim_time_s / report.wall_time_s : 0.0);
    std::printf("  track %.0f m, cross-track RMS %.2f m (max %.2f m), navigation error RMS %.2f m", report.track_length_m,
                report.cross_track_rms_m, report.cross_track_max_m, report.nav_error_rms_m);
    if (report.min_obstacle_distance_m) std::printf(", closest obstacle %.1f m", *report.min_obstacle_distance_m);
    std::printf("\n");
    for (const auto& s : report.steps)
      std::printf("  %-18s %-8s %s -> %s\n", s.id.c_str(), s.state.c_str(), s.t_start < 0 ? "-" : clock_text(s.t_start).c_str(),
                  s.t_end < 0 ? "-" : clock_text(s.t_end).c_str());
  }
  return report.outcome == "completed" ? kExitOk : kExitFailure;
}

}  // namespace

void register_sim_command(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<SimArgs>();
  auto* sim = app.add_subcommand("sim", "Run a plan closed-loop against the simulated vehicle");
  sim->add_option("PLAN", a->plan, "Plan file (JSON, docs/plans.md)")->required();
  sim->add_option("--vehicle", a->vehicle, "Built-in vehicle name or vehicle file (default: the plan's)");
  sim->add_option("--seed", a->seed, "Seed of sensor noise and disturbances")->capture_default_str();
  sim->add_option("--current", a->current, "Water current SPEED@DIR_DEG (m/s, flowing towards DIR)")->capture_default_str();
  auto* speedup = sim->add_option("--speedup", a->speedup, "Run at X times real time (default: as fast as possible)")
                      ->check(CLI::PositiveNumber);
  sim->add_flag("--realtime", a->realtime, "Run in real time")->excludes(speedup);
  sim->add_option("--db", a->db, "SQLite run log (plans, runs, events, telemetry, checkpoints)");
  sim->add_option("--report", a->report, "Write the run report (JSON)");
  sim->add_option("--svg", a->svg, "Draw plan, obstacles and true/estimated track (SVG)");
  sim->add_flag("--quiet", a->quiet, "No progress or summary");
  sim->callback([a, &exit_code] { exit_code = run_sim(*a); });
}

}  // namespace gannet::apps
