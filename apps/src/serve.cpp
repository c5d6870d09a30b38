#include "serve.hpp"

#include <CLI/CLI.hpp>

#include <pthread.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>

#include "gannet/web/auth.hpp"
#include "gannet/web/server.hpp"
#include "gannet/web/vehicle_api.hpp"

namespace gannet::apps {

void add_serve_options(CLI::App& cmd, ServeArgs& a) {
  cmd.add_option("--token", a.token, "Bearer token for commands (default: $GANNET_TOKEN, else one is generated and printed)");
  cmd.add_flag("--protect-reads", a.protect_reads, "Require the token for reads (GET, /ws) too");
  cmd.add_option("--ui", a.ui_dir, "Folder of the web UI (default: web/ui/dist of the source tree)");
  cmd.add_option("--telemetry-rate", a.telemetry_hz, "Default WebSocket telemetry rate, Hz")
      ->check(CLI::Range(0.1, 50.0))
      ->capture_default_str();
}

bool parse_listen(const std::string& text, std::string& address, std::uint16_t& port, const char* option) {
  const auto colon = text.rfind(':');
  const std::string host = colon == std::string::npos ? "127.0.0.1" : text.substr(0, colon);
  const std::string digits = colon == std::string::npos ? text : text.substr(colon + 1);
  unsigned long p = 0;
  std::size_t used = 0;
  try {
    p = std::stoul(digits, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != digits.size() || p > 65535 || host.empty()) {
    std::fprintf(stderr, "gannet: %s expects ADDR:PORT or PORT, e.g. 127.0.0.1:8080 (got \"%s\")\n", option, text.c_str());
    return false;
  }
  address = host;
  port = static_cast<std::uint16_t>(p);
  return true;
}

void block_stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

int wait_for_signal(double timeout_s) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_s);
  ts.tv_nsec = static_cast<long>((timeout_s - std::floor(timeout_s)) * 1e9);
  const int sig = sigtimedwait(&set, nullptr, &ts);
  return sig > 0 ? sig : 0;
}

std::unique_ptr<web::VehicleApi> start_api(runtime::Vehicle& vehicle, const ServeArgs& a) {
  web::ServerOptions so;
  if (!parse_listen(a.listen, so.address, so.port, a.option)) throw std::runtime_error(std::string("bad ") + a.option + " address");
  const auto token = web::resolve_token(a.token);
  so.token = token.token;
  so.protect_reads = a.protect_reads;
  so.static_dir = a.ui_dir.empty() ? web::default_static_dir() : std::filesystem::path(a.ui_dir);
  web::LiveHubOptions live;
  live.default_rate_hz = a.telemetry_hz;
  auto api = std::make_unique<web::VehicleApi>(vehicle, so, live);
  try {
    api->start();
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot serve on " + a.listen + ": " + e.what());
  }
  if (token.generated) std::fprintf(stderr, "gannet: API token (commands need it): %s\n", token.token.c_str());
  if (!std::filesystem::exists(so.static_dir / "index.html"))
    std::fprintf(stderr, "gannet: no web UI in %s (build it with scripts/build-ui.sh); the API is served\n",
                 so.static_dir.string().c_str());
  std::cout << "listening on http://" << so.address << ":" << api->port() << "/" << std::endl;
  return api;
}

}  // namespace gannet::apps
