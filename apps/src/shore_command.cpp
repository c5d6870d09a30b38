// `gannet shore --vehicle NAME=URL ...`: the shore station (docs/web.md): mirrors each vehicle's
// run log into its own database and serves the UI and /api/vehicles/... for all of them.

#include <unistd.h>

#include <algorithm>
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
  std::string name;  ///< --name: who the shore says it is to vehicles
  std::string tls_cert, tls_key;
  std::vector<std::string> plain_vehicles;  ///< --plain-vehicle: http:// accepted (read-only) despite --tls-ca
};

std::string default_shore_name() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') return "shore";
  return std::string("shore@") + host;
}

int run_shore(const ShoreArgs& a) {
  if (a.vehicles.empty() && a.broker.url.empty()) {
    std::fprintf(stderr, "gannet shore: give --vehicle NAME=URL (repeatable) or --broker URL\n");
    return kExitUsage;
  }
  if (!tls_server_args_ok(a.tls_cert, a.tls_key, "shore")) return kExitUsage;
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
  o.server.tls_cert = a.tls_cert;
  o.server.tls_key = a.tls_key;
  o.telemetry_rate_hz = a.mirror_hz;
  o.name = a.name.empty() ? default_shore_name() : a.name;
  if (bo && !a.name.empty()) bo->mqtt.client_id = a.name;
  if (!a.broker.tls_ca.empty()) {
    if (const auto error = web::tls_ca_error(a.broker.tls_ca); !error.empty()) {
      std::fprintf(stderr, "gannet shore: --tls-ca: %s\n", error.c_str());
      return kExitUsage;
    }
    o.vehicle_tls.ca_file = a.broker.tls_ca;
  }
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
      std::fprintf(stderr, "gannet shore: --vehicle expects NAME=http://HOST:PORT or NAME=https://HOST:PORT (got \"%s\")\n",
                   arg.c_str());
      return kExitUsage;
    }
    // No token crosses a plain link once TLS is configured: a plain vehicle is refused unless
    // named by --plain-vehicle, and even then it is mirrored read-only, without the token.
    if (!v->url.tls && !o.vehicle_tls.ca_file.empty()) {
      if (std::find(a.plain_vehicles.begin(), a.plain_vehicles.end(), v->name) == a.plain_vehicles.end()) {
        std::fprintf(stderr,
                     "gannet shore: --vehicle %s: %s is plain http:// but --tls-ca is given: refusing to send the token "
                     "in clear (use https://, or --plain-vehicle %s to mirror it read-only without the token)\n",
                     v->name.c_str(), v->url.str().c_str(), v->name.c_str());
        return kExitUsage;
      }
      std::fprintf(stderr, "gannet shore: warning: vehicle %s over plain %s: mirrored read-only, never sent the token\n",
                   v->name.c_str(), v->url.str().c_str());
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
  std::cout << "shore listening on " << (o.server.tls() ? "https://" : "http://") << o.server.address << ":" << shore->port() << "/ (" << o.vehicles.size()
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
  cmd->add_option("--vehicle", args->vehicles, "A vehicle to follow, NAME=http[s]://HOST:PORT (repeatable)");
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
  // --tls-ca (added with the broker options) also verifies https:// vehicles.
  add_tls_server_options(*cmd, args->tls_cert, args->tls_key);
  cmd->add_option("--name", args->name,
                  "Who this shore is, logged by vehicles with each command it forwards (default: shore@HOSTNAME); "
                  "also its MQTT client id");
  cmd->add_option("--plain-vehicle", args->plain_vehicles,
                  "With --tls-ca: accept this vehicle's http:// URL, mirrored read-only and never sent the token "
                  "(repeatable)");
  cmd->callback([args, &exit_code] { exit_code = run_shore(*args); });
}

}  // namespace gannet::apps
