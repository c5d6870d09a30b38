#include "serve.hpp"

#include <CLI/CLI.hpp>

#include <pthread.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <ctime>
#include <iostream>

#include "gannet/web/auth.hpp"
#include "gannet/web/server.hpp"
#include "gannet/web/vehicle_api.hpp"
#include "gannet/web/vehicle_broker.hpp"

namespace gannet::apps {

void add_serve_options(CLI::App& cmd, ServeArgs& a) {
  cmd.add_option("--token", a.token, "Bearer token for commands (default: $GANNET_TOKEN, else one is generated and printed)");
  cmd.add_flag("--protect-reads", a.protect_reads, "Require the token for reads (GET, /ws) too");
  cmd.add_option("--ui", a.ui_dir, "Folder of the web UI (default: web/ui/dist of the source tree)");
  cmd.add_option("--telemetry-rate", a.telemetry_hz, "Default WebSocket telemetry rate, Hz")
      ->check(CLI::Range(0.1, 50.0))
      ->capture_default_str();
  add_tls_server_options(cmd, a.tls_cert, a.tls_key);
}

void add_tls_server_options(CLI::App& cmd, std::string& cert, std::string& key) {
  cmd.add_option("--tls-cert", cert, "Serve HTTPS/WSS only, with this PEM certificate (chain); needs --tls-key");
  cmd.add_option("--tls-key", key, "The PEM private key of --tls-cert");
}

bool tls_server_args_ok(const std::string& cert, const std::string& key, const char* command) {
  if (cert.empty() == key.empty()) return true;
  std::fprintf(stderr, "gannet %s: %s needs %s too\n", command, cert.empty() ? "--tls-key" : "--tls-cert",
               cert.empty() ? "--tls-cert" : "--tls-key");
  return false;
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
  so.tls_cert = a.tls_cert;
  so.tls_key = a.tls_key;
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
  std::cout << "listening on " << (so.tls() ? "https://" : "http://") << so.address << ":" << api->port() << "/" << std::endl;
  return api;
}

void add_broker_options(CLI::App& cmd, BrokerArgs& a) {
  cmd.add_option("--broker", a.url,
                 "MQTT broker, mqtt://HOST[:PORT] or mqtts://[USER@]HOST[:PORT] (password: $GANNET_BROKER_PASSWORD)");
  cmd.add_option("--tls-ca", a.tls_ca,
                 "CA certificate (PEM) that signed the broker's certificate (mqtts://); for gannet shore also the "
                 "vehicles' (https://)");
}

web::MqttOptions broker_options(const BrokerArgs& a) {
  std::string error;
  auto url = web::parse_broker_url(a.url, error);
  if (!url) throw std::runtime_error("--broker " + a.url + ": " + error);
  if (!url->username.empty() && url->password.empty()) {
    if (const char* pw = std::getenv("GANNET_BROKER_PASSWORD"); pw != nullptr) url->password = pw;
  }
  if (!url->tls && !url->password.empty())
    std::fprintf(stderr, "gannet: warning: the broker password crosses %s in clear (use mqtts://)\n", url->str().c_str());
  if (url->tls && a.tls_ca.empty())
    throw std::runtime_error("--broker " + a.url + ": mqtts:// needs --tls-ca FILE (the CA that signed the broker's certificate)");
  if (!url->tls && !a.tls_ca.empty())
    throw std::runtime_error("--tls-ca is given but --broker " + url->str() +
                             " is plain: refusing to send tokens over a plain link (use mqtts://)");
  if (!a.tls_ca.empty() && !std::ifstream(a.tls_ca))
    throw std::runtime_error("--tls-ca " + a.tls_ca + " cannot be read");
  web::MqttOptions o;
  o.url = *url;
  o.tls_ca_file = a.tls_ca;
  return o;
}

bool broker_args_ok(const BrokerArgs& a, const char* command) {
  if (a.url.empty()) return true;
  try {
    (void)broker_options(a);
    return true;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gannet %s: %s\n", command, e.what());
    return false;
  }
}

void settle_token(ServeArgs& a) {
  const auto token = web::resolve_token(a.token);
  if (token.generated) std::fprintf(stderr, "gannet: API token (commands need it): %s\n", token.token.c_str());
  a.token = token.token;
}

std::unique_ptr<web::VehicleBroker> start_broker(runtime::Vehicle& vehicle, const BrokerArgs& b, const ServeArgs& a,
                                                 double telemetry_hz) {
  web::VehicleBrokerOptions o;
  o.mqtt = broker_options(b);
  o.token = a.token.value_or("");
  o.protect_reads = a.protect_reads;
  o.telemetry_hz = telemetry_hz;
  std::unique_ptr<web::VehicleBroker> broker;
  try {
    broker = std::make_unique<web::VehicleBroker>(vehicle, o);
  } catch (const std::exception& e) {
    throw std::runtime_error("--broker " + b.url + ": " + e.what());
  }
  if (const auto warning = broker->start(); !warning.empty()) std::fprintf(stderr, "gannet: warning: %s\n", warning.c_str());
  std::cout << "publishing to " << o.mqtt.url.str() << " under gannet/" << vehicle.name() << "/" << std::endl;
  return broker;
}

}  // namespace gannet::apps
