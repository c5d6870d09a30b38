// `gannet plan import|export` (QGroundControl .plan files) and `gannet log export` (a run out
// to GIS: GeoJSON, GPX, CSV). The conversions live in missions/qgc_plan and web/track_export;
// this file reads and writes files and reports.

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/missions/qgc_plan.hpp"
#include "gannet/storage/database.hpp"
#include "gannet/web/track_export.hpp"

namespace gannet::apps {

namespace {

using nlohmann::json;

constexpr int kExitInvalid = 2;  ///< bad input file (as `gannet plan check`)

bool read_text(const std::string& path, std::string& text) {
  if (!std::filesystem::is_regular_file(path)) return false;
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  text = ss.str();
  return true;
}

// Writes `text` to `path` ("" = standard output) through a temporary file renamed into place,
// so a failed write never leaves half a file.
bool write_text(const std::string& path, const std::string& text) {
  if (path.empty()) {
    std::cout << text;
    return static_cast<bool>(std::cout.flush());
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out || !(out << text) || !out.flush()) {
      std::filesystem::remove(tmp);
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) std::filesystem::remove(tmp);
  return !ec;
}

void print(const char* what, const math::Diagnostics& ds) {
  for (const auto& d : ds) std::fprintf(stderr, "%s: %s\n", what, d.to_string().c_str());
}

missions::VehicleLookup lookup_for(const drivers::VehicleDefinition& v) { return runtime::vehicle_lookup(v); }

missions::VehicleLookup any_vehicle() { return runtime::vehicle_lookup(); }

struct ImportArgs {
  std::string file, output, vehicle = "delfim", name;
  double loiter_s = 3600;
};

int run_import(const ImportArgs& a) {
  std::string text;
  if (!read_text(a.file, text)) {
    std::fprintf(stderr, "gannet: %s: no such file\n", a.file.c_str());
    return kExitInvalid;
  }
  const auto vehicle = drivers::resolve_vehicle(a.vehicle);
  if (!vehicle.ok()) {
    print("error", vehicle.diagnostics);
    std::fprintf(stderr, "gannet: --vehicle %s: not a built-in vehicle or a vehicle file\n", a.vehicle.c_str());
    return kExitUsage;
  }
  missions::QgcImportOptions o;
  o.vehicle = a.vehicle;
  o.name = a.name.empty() ? std::filesystem::path(a.file).stem().string() : a.name;
  o.max_speed_mps = vehicle.vehicle->max_speed_mps();
  o.loiter_unlimited_s = a.loiter_s;
  const auto conv = missions::import_qgc_plan(text, a.file, o);
  print("warning", conv.warnings);
  if (!conv.ok()) {
    print("error", conv.errors);
    std::fprintf(stderr, "gannet: %s: not imported (%zu errors); nothing written\n", a.file.c_str(), conv.errors.size());
    return kExitInvalid;
  }
  const std::string plan_text = conv.plan.dump(2) + "\n";
  const std::string source = a.file + " (imported)";
  const auto report = missions::check_plan(plan_text, source, lookup_for(*vehicle.vehicle));
  if (!report.valid() || !report.verified()) {
    print("error", report.errors);
    std::fprintf(stderr, "gannet: %s: the imported plan does not pass `gannet plan check`; nothing written\n", a.file.c_str());
    return report.exit_code();
  }
  if (!write_text(a.output, plan_text)) {
    std::fprintf(stderr, "gannet: cannot write %s\n", a.output.c_str());
    return kExitFailure;
  }
  std::fprintf(stderr, "imported %s: %zu steps, %.0f m, about %.0f s; valid and verified; %zu warning%s%s%s\n", a.file.c_str(),
               report.stats.steps, report.stats.length_m, report.stats.duration_s, conv.warnings.size(),
               conv.warnings.size() == 1 ? "" : "s",
               a.output.empty() ? "" : "; written to ", a.output.c_str());
  return kExitOk;
}

struct ExportArgs {
  std::string file, output;
  bool qgc = false;
};

int run_export(const ExportArgs& a) {
  if (!a.qgc) {
    std::fprintf(stderr, "gannet: plan export: say the format: --qgc (the only one so far)\n");
    return kExitUsage;
  }
  std::string text;
  if (!read_text(a.file, text)) {
    std::fprintf(stderr, "gannet: %s: no such file\n", a.file.c_str());
    return kExitInvalid;
  }
  const auto report = missions::check_plan(text, a.file, any_vehicle());
  if (!report.valid()) {
    print("error", report.errors);
    std::fprintf(stderr, "gannet: %s: invalid plan; nothing written\n", a.file.c_str());
    return kExitInvalid;
  }
  const auto conv = missions::export_qgc_plan(json::parse(text), *report.plan);
  print("warning", conv.warnings);
  if (!conv.ok()) {
    print("error", conv.errors);
    std::fprintf(stderr, "gannet: %s: not exported; nothing written\n", a.file.c_str());
    return kExitInvalid;
  }
  if (!write_text(a.output, conv.plan.dump(4) + "\n")) {
    std::fprintf(stderr, "gannet: cannot write %s\n", a.output.c_str());
    return kExitFailure;
  }
  std::fprintf(stderr, "exported %s: %zu mission items, %zu warning%s\n", a.file.c_str(),
               conv.plan["mission"]["items"].size(), conv.warnings.size(), conv.warnings.size() == 1 ? "" : "s");
  return kExitOk;
}

struct LogExportArgs {
  std::string db, format, output;
  std::int64_t run = 0;
};

int run_log_export(const LogExportArgs& a) {
  if (!std::filesystem::is_regular_file(a.db)) {
    std::fprintf(stderr, "gannet: %s: no such file\n", a.db.c_str());
    return kExitInvalid;
  }
  const auto format = web::parse_track_format(a.format);
  web::RunTrack t;
  {
    // Opened for reading only in intent; open() migrates an older file, as every reader does.
    auto db = storage::Database::open(a.db);
    const auto runs = db.runs();
    if (runs.empty()) {
      std::fprintf(stderr, "gannet: %s: the run log holds no run\n", a.db.c_str());
      return kExitInvalid;
    }
    const auto run = a.run > 0 ? db.run(a.run) : std::optional<storage::RunRecord>(runs.back());
    if (!run) {
      std::fprintf(stderr, "gannet: %s: no run %lld (runs %lld to %lld)\n", a.db.c_str(), static_cast<long long>(a.run),
                   static_cast<long long>(runs.front().id), static_cast<long long>(runs.back().id));
      return kExitInvalid;
    }
    t.run = *run;
    if (const auto plan = db.plan(run->plan_hash)) {
      t.plan_name = plan->name;
      if (const auto o = web::plan_origin(plan->plan_json)) {
        t.origin_lat_deg = o->first;
        t.origin_lon_deg = o->second;
      }
    }
    const double inf = std::numeric_limits<double>::infinity();
    for (double from = -inf;;) {
      auto page = db.telemetry(run->id, from, inf, 10000);
      if (page.empty()) break;
      from = std::nextafter(page.back().sim_time_s, inf);
      t.telemetry.insert(t.telemetry.end(), page.begin(), page.end());
    }
    for (std::uint64_t after = 0;;) {
      auto page = db.events_after(run->id, after, 10000);
      if (page.empty()) break;
      after = page.back().seq;
      t.events.insert(t.events.end(), page.begin(), page.end());
    }
  }
  const auto file = web::export_track(t, *format);
  if (!file.ok()) {
    std::fprintf(stderr, "gannet: %s\n", file.error.c_str());
    return kExitInvalid;
  }
  if (!write_text(a.output, file.text)) {
    std::fprintf(stderr, "gannet: cannot write %s\n", a.output.c_str());
    return kExitFailure;
  }
  std::fprintf(stderr, "run %lld: %zu telemetry samples, %zu events%s\n", static_cast<long long>(t.run.id), t.telemetry.size(),
               t.events.size(), t.origin_lat_deg ? "" : "; the plan has no origin: positions in local metres");
  return kExitOk;
}

}  // namespace

void register_exchange_commands(CLI::App& app, int& exit_code) {
  CLI::App* plan = app.get_subcommand("plan");
  auto ia = std::make_shared<ImportArgs>();
  auto* imp = plan->add_subcommand("import", "Convert a QGroundControl .plan file into a Gannet plan (docs/exchange.md)");
  imp->add_option("FILE", ia->file, "QGroundControl plan (.plan JSON)")->required();
  imp->add_option("-o,--output", ia->output, "Gannet plan to write (default: standard output)");
  imp->add_option("--vehicle", ia->vehicle, "Vehicle of the plan (built-in name or vehicle file)")->capture_default_str();
  imp->add_option("--name", ia->name, "Plan name (default: the file's name)");
  imp->add_option("--loiter-s", ia->loiter_s, "Duration of the station keeping an unlimited loiter becomes")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  imp->callback([ia, &exit_code] { exit_code = run_import(*ia); });

  auto ea = std::make_shared<ExportArgs>();
  auto* exp = plan->add_subcommand("export", "Write a Gannet plan as a QGroundControl .plan file (the subset that maps)");
  exp->add_flag("--qgc", ea->qgc, "QGroundControl .plan format")->required();
  exp->add_option("PLAN", ea->file, "Gannet plan (JSON)")->required();
  exp->add_option("-o,--output", ea->output, "File to write (default: standard output)");
  exp->callback([ea, &exit_code] { exit_code = run_export(*ea); });

  auto* log = app.add_subcommand("log", "Run logs: export");
  log->require_subcommand(1);
  auto la = std::make_shared<LogExportArgs>();
  auto* lexp = log->add_subcommand("export", "Write a run's tracks, step boundaries and events for GIS tools");
  lexp->add_option("RUN_DB", la->db, "Run log (SQLite, as written by gannet sim/run)")->required();
  lexp->add_option("--run", la->run, "Run id (default: the last run)")->check(CLI::PositiveNumber);
  lexp->add_option("--format", la->format, "geojson, gpx or csv")->required()->check(CLI::IsMember({"geojson", "gpx", "csv"}));
  lexp->add_option("-o,--output", la->output, "File to write (default: standard output)");
  lexp->callback([la, &exit_code] { exit_code = run_log_export(*la); });
}

}  // namespace gannet::apps
