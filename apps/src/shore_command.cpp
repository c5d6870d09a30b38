// `gannet shore --vehicle NAME=URL ...`: the shore station (docs/web.md): mirrors each vehicle's
// run log into its own database and serves the UI and /api/vehicles/... for all of them.

#include <cstdio>
#include <iostream>
#include <map>

#include "commands.hpp"
#include "gannet/web/auth.hpp"
#include "gannet/web/shore.hpp"
#include "gannet/web/shore_broker.hpp"
#include "serve.hpp"

namespace gannet::apps {

namespace {

struct ShoreArgs {
  std::vector<std::string> vehicles;
  std::vector<std::string> vehicle_tokens;
  std::string db = "shore.db";
  std::string listen = "127.0.0.1:8090";
  std::optional<std::string> token;
  bool protect_reads = false;
  std::string ui_dir;
  double mirror_hz = 1.0;
  BrokerArgs broker;
};

int run_shore(const ShoreArgs& a) {
  if (a.vehicles.empty() && a.broker.url.empty()) {
    std::fprintf(stderr, "gannet shore: give --vehicle NAME=URL (repeatable) or --broker URL\n");
    return kExitUsage;
  }
  std::optional<web::ShoreBrokerOptions> bo;
  if (!a.broker.url.empty()) {
    try {
      bo.emplace();
      bo->mqtt = broker_options(a.broker);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gannet shore: %s\n", e.what());
      return kExitUsage;
    }
  }
  web::ShoreOptions o;
  o.db_path = a.db;
  if (!parse_listen(a.listen, o.server.address, o.server.port, "--listen")) return kExitUsage;
  const auto token = web::resolve_token(a.token);
  o.server.token = token.token;
  o.server.protect_reads = a.protect_reads;
  o.server.static_dir = a.ui_dir.empty() ? web::default_static_dir() : std::filesystem::path(a.ui_dir);
  o.telemetry_rate_hz = a.mirror_hz;
  std::map<std::string, std::string> tokens;
  for (const auto& t : a.vehicle_tokens) {
    const auto eq = t.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == t.size()) {
      std::fprintf(stderr, "gannet shore: --vehicle-token expects NAME=TOKEN (got \"%s\")\n", t.c_str());
      return kExitUsage;
    }
    tokens[t.substr(0, eq)] = t.substr(eq + 1);
  }
  for (const auto& arg : a.vehicles) {
    auto v = web::parse_vehicle_arg(arg);
    if (!v) {
      std::fprintf(stderr, "gannet shore: --vehicle expects NAME=http://HOST:PORT (got \"%s\")\n", arg.c_str());
      return kExitUsage;
    }
    for (const auto& existing : o.vehicles) {
      if (existing.name == v->name) {
        std::fprintf(stderr, "gannet shore: vehicle \"%s\" given twice\n", v->name.c_str());
        return kExitUsage;
      }
    }
    // A fleet usually shares one token: the vehicle's defaults to the shore's own.
    v->token = tokens.count(v->name) ? tokens[v->name] : token.token;
    o.vehicles.push_back(std::move(*v));
  }
  for (const auto& [name, t] : tokens) {
    bool known = false;
    for (const auto& v : o.vehicles) known |= v.name == name;
    if (!known) {
      std::fprintf(stderr, "gannet shore: --vehicle-token for unknown vehicle \"%s\"\n", name.c_str());
      return kExitUsage;
    }
  }
  block_stop_signals();
  std::unique_ptr<web::Shore> shore;
  std::unique_ptr<web::ShoreBroker> broker;
  try {
    shore = std::make_unique<web::Shore>(o);
    shore->start();
    if (bo) {
      bo->token = token.token;  // a fleet on one broker shares the shore's token
      broker = std::make_unique<web::ShoreBroker>(*shore, *bo);
      if (const auto warning = broker->start(); !warning.empty())
        std::fprintf(stderr, "gannet shore: warning: %s\n", warning.c_str());
      std::cout << "following every vehicle on " << bo->mqtt.url.str() << std::endl;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gannet shore: %s\n", e.what());
    return kExitFailure;
  }
  if (token.generated) std::fprintf(stderr, "gannet shore: API token (commands need it): %s\n", token.token.c_str());
  std::cout << "shore listening on http://" << o.server.address << ":" << shore->port() << "/ (" << o.vehicles.size()
            << " vehicle" << (o.vehicles.size() == 1 ? "" : "s") << (bo ? " listed, and every one on the broker" : "")
            << ", mirror " << a.db << ")" << std::endl;
  std::map<std::string, bool> up;
  while (wait_for_signal(0.5) == 0) {
    for (const auto& l : shore->links()) {
      if (up[l.name] != l.up) std::cout << "link " << l.name << " " << (l.up ? "up" : "down") << std::endl;
      up[l.name] = l.up;
    }
  }
  if (broker) broker->stop();
  shore->stop();
  return kExitOk;
}

}  // namespace

void register_shore_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<ShoreArgs>();
  auto* cmd = app.add_subcommand("shore", "Shore station: mirror vehicles' run logs and serve the UI for all of them");
  cmd->add_option("--vehicle", args->vehicles, "A vehicle to follow, NAME=http://HOST:PORT (repeatable)");
  cmd->add_option("--vehicle-token", args->vehicle_tokens,
                  "The command token of a vehicle, NAME=TOKEN (default: the shore's own token)");
  cmd->add_option("--db", args->db, "The shore's mirror database")->capture_default_str();
  cmd->add_option("--listen", args->listen, "Where to serve the UI and API, ADDR:PORT")->capture_default_str();
  cmd->add_option("--token", args->token, "Bearer token for commands (default: $GANNET_TOKEN, else generated and printed)");
  cmd->add_flag("--protect-reads", args->protect_reads, "Require the token for reads too");
  cmd->add_option("--ui", args->ui_dir, "Folder of the web UI (default: web/ui/dist of the source tree)");
  cmd->add_option("--mirror-rate", args->mirror_hz, "Telemetry mirrored from each vehicle, Hz")
      ->check(CLI::Range(0.1, 50.0))
      ->capture_default_str();
  add_broker_options(*cmd, args->broker);
  cmd->callback([args, &exit_code] { exit_code = run_shore(*args); });
}

}  // namespace gannet::apps
