// `gannet fleet-sim N --broker URL [--plan P]`: N simulated vehicles in one process, each with
// its own control thread, run log and broker link, as `gannet sim --broker` would run them
// (docs/web.md "Fleets over a broker"; the scale benchmark of docs/performance.md).

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/web/vehicle_broker.hpp"
#include "serve.hpp"

namespace gannet::apps {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct FleetArgs {
  int count = 1;
  std::string plan;
  std::string vehicle = "delfim";
  std::string prefix = "sim";
  std::string dir;
  double speedup = 1.0;
  double telemetry_hz = 5.0;
  bool stay = false;
  ServeArgs serve;
  BrokerArgs broker;
};

// The plan for vehicle `i`: the file as given, or an out-and-back whose leg heads a different
// way for each vehicle so that the fleet view shows them apart.
std::string plan_for(const FleetArgs& a, const std::string& text, int i) {
  if (!text.empty()) return text;
  const double angle = 2.0 * 3.141592653589793 * i / std::max(1, a.count);
  const double n = 60.0 * std::cos(angle), e = 60.0 * std::sin(angle);
  return json{{"gannet_plan", 1},
              {"name", "fleet-out-and-back"},
              {"vehicle", a.vehicle},
              {"steps",
               {{{"id", "out"}, {"do", "goto"}, {"to", {{"n", n}, {"e", e}}}, {"speed_mps", 1.5}, {"radius_m", 5}},
                {{"id", "hold"}, {"do", "station_keep"}, {"at", {{"n", n}, {"e", e}}}, {"radius_m", 5}, {"duration_s", 30}},
                {{"id", "back"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 0}}}, {"speed_mps", 1.5}, {"radius_m", 5}}}}}
      .dump();
}

int run_fleet(FleetArgs a) {
  if (a.count < 1 || a.count > 500) {
    std::fprintf(stderr, "gannet fleet-sim: N must be in 1..500 (got %d)\n", a.count);
    return kExitUsage;
  }
  if (!broker_args_ok(a.broker, "fleet-sim")) return kExitUsage;
  std::string text;
  if (!a.plan.empty()) {
    std::ifstream in(a.plan, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "gannet fleet-sim: %s: no such file\n", a.plan.c_str());
      return kExitUsage;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  const auto def = drivers::resolve_vehicle(a.vehicle);
  if (!def.ok()) {
    std::fprintf(stderr, "gannet fleet-sim: --vehicle %s: unknown vehicle\n", a.vehicle.c_str());
    return kExitUsage;
  }
  fs::path dir = a.dir.empty() ? fs::temp_directory_path() / ("gannet-fleet-" + std::to_string(::getpid())) : fs::path(a.dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "gannet fleet-sim: --dir %s: %s\n", dir.string().c_str(), ec.message().c_str());
    return kExitFailure;
  }
  block_stop_signals();
  settle_token(a.serve);
  std::vector<std::unique_ptr<runtime::Vehicle>> vehicles;
  std::vector<std::unique_ptr<web::VehicleBroker>> links;
  try {
    for (int i = 0; i < a.count; ++i) {
      runtime::VehicleOptions vo;
      vo.vehicle = *def.vehicle;
      vo.vehicle.name = a.prefix + "-" + std::to_string(i + 1);
      vo.db_path = (dir / (vo.vehicle.name + ".db")).string();
      vo.sim.seed = static_cast<std::uint64_t>(i + 1);
      vo.speedup = a.speedup;
      vo.log_telemetry_hz = a.telemetry_hz;
      auto v = std::make_unique<runtime::Vehicle>(vo);
      const auto up = v->upload_plan(plan_for(a, text, i), a.plan.empty() ? "fleet plan" : a.plan);
      if (!up.accepted()) {
        for (const auto& d : up.report.errors) std::fprintf(stderr, "error: %s\n", d.to_string().c_str());
        std::fprintf(stderr, "gannet fleet-sim: the plan is refused for %s\n", vo.vehicle.name.c_str());
        return kExitFailure;
      }
      links.push_back(start_broker(*v, a.broker, a.serve, a.telemetry_hz));
      if (const auto s = v->status(); s.state != "running" && s.state != "paused") {
        if (const auto r = v->start(up.plan_id); !r.ok()) {
          std::fprintf(stderr, "gannet fleet-sim: %s: %s\n", vo.vehicle.name.c_str(), r.message.c_str());
          return kExitFailure;
        }
      }
      vehicles.push_back(std::move(v));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gannet fleet-sim: %s\n", e.what());
    return kExitFailure;
  }
  std::fprintf(stderr, "gannet fleet-sim: %d vehicles running (run logs in %s)\n", a.count, dir.string().c_str());
  int signal = 0;
  std::size_t done = 0;
  while (signal == 0 && (a.stay || done < vehicles.size())) {
    done = 0;
    for (auto& v : vehicles) done += v->wait(0.0).has_value() || v->last_report().has_value();
    signal = wait_for_signal(0.5);
  }
  // One line per vehicle: its loop's timing (the control loop's jitter with the fleet around it).
  for (std::size_t i = 0; i < vehicles.size(); ++i) {
    auto& v = *vehicles[i];
    json line{{"vehicle", v.name()}, {"events_published", links[i]->stats().events},
              {"telemetry_published", links[i]->stats().telemetry}};
    if (const auto r = v.last_report()) line["outcome"] = r->outcome;
    if (const auto t = v.loop_timing())
      line["jitter_ms"] = {{"p50", t->jitter_p50_ms}, {"p99", t->jitter_p99_ms}, {"max", t->jitter_max_ms}};
    std::cout << line.dump() << "\n";
  }
  std::cout.flush();
  for (auto& l : links) l->stop();
  return kExitOk;
}

}  // namespace

void register_fleet_command(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<FleetArgs>();
  auto* cmd = app.add_subcommand("fleet-sim", "N simulated vehicles in one process, each publishing on a broker");
  cmd->add_option("N", a->count, "How many vehicles")->required();
  cmd->add_option("--plan", a->plan, "Plan every vehicle runs (default: an out-and-back, each its own way)");
  cmd->add_option("--vehicle", a->vehicle, "Built-in vehicle of every one")->capture_default_str();
  cmd->add_option("--name-prefix", a->prefix, "Vehicles are PREFIX-1 … PREFIX-N")->capture_default_str();
  cmd->add_option("--dir", a->dir, "Folder of the run logs (default: a new temporary folder)");
  cmd->add_option("--speedup", a->speedup, "Pace (1: real time)")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--telemetry-rate", a->telemetry_hz, "Telemetry per vehicle, Hz (logged and published)")
      ->check(CLI::Range(0.1, 50.0))
      ->capture_default_str();
  cmd->add_flag("--stay", a->stay, "Keep publishing after the missions end, until Ctrl-C");
  cmd->add_option("--token", a->serve.token, "Command token of every vehicle (default: $GANNET_TOKEN, else generated)");
  add_broker_options(*cmd, a->broker);
  cmd->get_option("--broker")->required();
  cmd->callback([a, &exit_code] { exit_code = run_fleet(*a); });
}

}  // namespace gannet::apps
