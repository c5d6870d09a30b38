// `gannet hil`: a process that is the boat for the onboard stack (hardware in the loop, in the
// manner of ArduPilot's SITL). It plays the thruster nodes on the actuator CAN bus, integrates
// the vehicle model in real time, and writes the navigation sensors as NMEA 0183 onto
// pseudo-terminals that gpsd or `gannet run`'s serial:// drivers read (drivers/hil_boat.hpp).

#include <CLI/CLI.hpp>

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "serve.hpp"
#include "gannet/drivers/can_bus.hpp"
#include "gannet/drivers/driver_io.hpp"
#include "gannet/drivers/hil_boat.hpp"
#include "gannet/drivers/slcan.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::apps {

namespace {

struct HilArgs {
  std::string vehicle = "delfim";
  std::string origin = "38.7433333333,-9.155";
  std::string start = "0,0,0";
  std::string current = "0@0";
  std::uint64_t seed = 1;
  double gnss_rate_hz = 2.0;
  double dropout = 0.0;
  std::string nmea;
  std::string gnss;
  std::string can_pty;
  std::string can_uri;
  std::uint32_t bitrate = 500000;
  double duration_s = 0.0;
  double rate_hz = 100.0;
  std::string truth;
};

/// "a,b" or "a,b,c" of finite numbers.
bool parse_numbers(const std::string& text, std::vector<double>& out, std::size_t min_n, std::size_t max_n) {
  out.clear();
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto comma = text.find(',', pos);
    const std::string part = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    char* end = nullptr;
    const double v = std::strtod(part.c_str(), &end);
    if (part.empty() || end != part.c_str() + part.size() || !std::isfinite(v)) return false;
    out.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out.size() >= min_n && out.size() <= max_n;
}

bool parse_current(const std::string& text, double& speed, double& dir_deg) {
  const auto at = text.find('@');
  if (at == std::string::npos) return false;
  char* e1 = nullptr;
  char* e2 = nullptr;
  const std::string a = text.substr(0, at), b = text.substr(at + 1);
  speed = std::strtod(a.c_str(), &e1);
  dir_deg = std::strtod(b.c_str(), &e2);
  return !a.empty() && !b.empty() && e1 == a.c_str() + a.size() && e2 == b.c_str() + b.size() && speed >= 0 &&
         speed < 10 && std::isfinite(dir_deg);
}

/// A pseudo-terminal whose slave is linked at `link` (as socat's pty,link=): the boat writes
/// the master, the onboard opens the link as a serial device. The slave stays open here too,
/// so the onboard can close and reopen it (reconnect) without the master seeing a hang-up.
struct Pty {
  int master = -1;
  int slave = -1;
  std::string link;
  std::uint64_t dropped_bytes = 0;
  ~Pty() {
    if (!link.empty()) std::filesystem::remove(link);
    if (slave >= 0) ::close(slave);
    if (master >= 0) ::close(master);
  }
  /// Writes what the tty takes; a full buffer (no reader) drops the rest, as a serial line would.
  void write(const std::string& bytes) {
    std::size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = ::write(master, bytes.data() + off, bytes.size() - off);
      if (n <= 0) {
        if (n < 0 && errno == EINTR) continue;
        dropped_bytes += bytes.size() - off;
        return;
      }
      off += static_cast<std::size_t>(n);
    }
  }
};

std::optional<std::string> open_pty(Pty& p, const std::string& link, bool nonblocking) {
  p.master = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p.master < 0 || ::grantpt(p.master) != 0 || ::unlockpt(p.master) != 0)
    return std::string("cannot create a pseudo-terminal: ") + std::strerror(errno);
  const char* name = ::ptsname(p.master);
  if (!name) return std::string("ptsname: ") + std::strerror(errno);
  p.slave = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p.slave < 0) return std::string("open ") + name + ": " + std::strerror(errno);
  termios t{};
  if (::tcgetattr(p.slave, &t) == 0) {
    ::cfmakeraw(&t);
    ::tcsetattr(p.slave, TCSANOW, &t);
  }
  if (nonblocking) ::fcntl(p.master, F_SETFL, ::fcntl(p.master, F_GETFL) | O_NONBLOCK);
  std::error_code ec;
  const auto st = std::filesystem::symlink_status(link, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_symlink(st))
    return link + " exists and is not a link; refusing to replace it";
  std::filesystem::remove(link, ec);
  std::filesystem::create_symlink(name, link, ec);
  if (ec) return "cannot link " + link + " -> " + name + ": " + ec.message();
  p.link = link;
  return std::nullopt;
}

int fail(const std::string& what) {
  std::fprintf(stderr, "gannet hil: %s\n", what.c_str());
  return kExitUsage;
}

int run_hil(const HilArgs& a) {
  const auto resolved = drivers::resolve_vehicle(a.vehicle);
  if (!resolved.ok()) {
    for (const auto& d : resolved.diagnostics) std::fprintf(stderr, "gannet hil: %s\n", d.to_string().c_str());
    return kExitUsage;
  }
  std::vector<double> origin, start;
  if (!parse_numbers(a.origin, origin, 2, 2) || std::abs(origin[0]) > 90 || std::abs(origin[1]) > 180)
    return fail("--origin expects LAT,LON in degrees (e.g. 38.53,-28.63), got \"" + a.origin + "\"");
  if (!parse_numbers(a.start, start, 2, 3))
    return fail("--start expects N,E[,HEADING_DEG] (metres about the origin), got \"" + a.start + "\"");
  double cur_speed = 0, cur_dir = 0;
  if (!parse_current(a.current, cur_speed, cur_dir))
    return fail("--current expects SPEED@DIR_DEG (m/s, flowing towards DIR from north), e.g. 0.2@90, got \"" +
                a.current + "\"");
  if (a.nmea.empty()) return fail("give --nmea PATH (the pty the onboard's serial:// driver or gpsd reads)");
  if (a.can_pty.empty() == a.can_uri.empty())
    return fail("give exactly one of --can-pty PATH (slcan on a pty) or --can URI (socketcan://can0, slcan:///dev/ttyACM0)");
  if (!drivers::slcan_bitrate_code(a.bitrate)) return fail("--bitrate: slcan has no code for " + std::to_string(a.bitrate));

  drivers::HilBoatConfig cfg;
  cfg.origin = {math::deg_to_rad(origin[0]), math::deg_to_rad(origin[1]), 0.0};
  cfg.start.pos_ned_m = {start[0], start[1]};
  cfg.start.heading_rad = start.size() > 2 ? math::wrap_pi(math::deg_to_rad(start[2])) : 0.0;
  cfg.simulation.current.mean_ned_mps = math::current_velocity_ned(cur_speed, math::deg_to_rad(cur_dir));
  cfg.simulation.seed = a.seed;
  cfg.sensors.seed = a.seed;
  cfg.sensors.gps.timing.rate_hz = a.gnss_rate_hz;
  for (auto* t : {&cfg.sensors.gps.timing, &cfg.sensors.compass.timing, &cfg.sensors.imu.timing,
                  &cfg.sensors.doppler.timing})
    t->dropout_probability = a.dropout;
  cfg.utc_at_zero = std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());

  const auto t0 = std::chrono::steady_clock::now();
  auto clock = [t0] {
    return math::Time{std::chrono::duration_cast<math::Duration>(std::chrono::steady_clock::now() - t0)};
  };
  block_stop_signals();  // before the I/O thread starts
  drivers::DriverIo io(clock);
  Pty nmea_pty, gnss_pty, can_pty;
  if (auto e = open_pty(nmea_pty, a.nmea, true)) return fail("--nmea: " + *e);
  if (!a.gnss.empty())
    if (auto e = open_pty(gnss_pty, a.gnss, true)) return fail("--gnss: " + *e);
  std::unique_ptr<drivers::CanBus> bus;
  if (!a.can_pty.empty()) {
    if (auto e = open_pty(can_pty, a.can_pty, false)) return fail("--can-pty: " + *e);
    bus = drivers::open_slcan_fd(can_pty.master, a.bitrate, io);
    can_pty.master = -1;  // the slcan backend owns it now
  } else {
    std::error_code ec;
    bus = drivers::open_can_bus(a.can_uri, io, ec);
    if (!bus) return fail("--can: not a CAN bus URI: " + a.can_uri);
  }
  std::optional<drivers::HilBoat> boat;
  try {
    boat.emplace(*resolved.vehicle, cfg, *bus);
  } catch (const std::exception& e) {
    return fail(std::string("--gnss-rate: ") + e.what());
  }
  std::FILE* truth = nullptr;
  if (!a.truth.empty()) {
    truth = std::fopen(a.truth.c_str(), "w");
    if (!truth) return fail("--truth: cannot write " + a.truth);
    std::fputs("t_s,wall_ms,n_m,e_m,heading_deg,speed_mps,port_n,stbd_n\n", truth);
  }
  io.start();
  std::printf("gannet hil: boat %s at %.7f,%.7f; nmea %s%s%s; can %s\n", resolved.vehicle->name.c_str(), origin[0],
              origin[1], a.nmea.c_str(), a.gnss.empty() ? "" : "; gnss ", a.gnss.c_str(),
              a.can_pty.empty() ? a.can_uri.c_str() : ("slcan pty " + a.can_pty).c_str());
  std::fflush(stdout);

  const math::Duration period = math::from_seconds(1.0 / a.rate_hz);
  math::Time next = clock();
  math::Time next_truth = next;
  std::string gnss_text, sensor_text;
  int signal = 0;
  while (signal == 0) {
    const math::Time now = clock();
    if (a.duration_s > 0 && math::to_seconds(now.time_since_epoch()) >= a.duration_s) break;
    gnss_text.clear();
    sensor_text.clear();
    boat->step(now, gnss_text, sensor_text);
    if (gnss_pty.master >= 0) {
      gnss_pty.write(gnss_text);
      nmea_pty.write(sensor_text);
    } else {
      nmea_pty.write(gnss_text + sensor_text);
    }
    if (truth && now >= next_truth) {
      const auto& tr = boat->truth();
      const auto applied = boat->applied_thrust_n();
      const auto wall_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
      std::fprintf(truth, "%.3f,%lld,%.4f,%.4f,%.3f,%.4f,%.1f,%.1f\n", math::to_seconds(now.time_since_epoch()),
                   static_cast<long long>(wall_ms), tr.pos_ned_m.x(),
                   tr.pos_ned_m.y(), math::rad_to_deg(tr.heading_rad), tr.vel_ned_mps.norm(), applied.x(),
                   applied.y());
      next_truth += std::chrono::milliseconds(100);
    }
    // Absolute deadlines (no drift); the wait is where SIGINT/SIGTERM end the boat.
    next += period;
    const math::Time after = clock();
    if (next <= after) next = after;
    signal = wait_for_signal(std::max(0.0, math::to_seconds(next - after)));
  }
  if (truth) std::fclose(truth);
  const auto& s = boat->stats();
  std::fprintf(stderr,
               "gannet hil: stopped after %.1f s: %llu fixes, %llu headings, %llu imu, %llu doppler; %llu setpoints, "
               "%llu frames in, %llu out; %llu bytes dropped (no reader)\n",
               math::to_seconds(clock().time_since_epoch()), static_cast<unsigned long long>(s.fixes),
               static_cast<unsigned long long>(s.headings), static_cast<unsigned long long>(s.imus),
               static_cast<unsigned long long>(s.dopplers), static_cast<unsigned long long>(s.setpoints),
               static_cast<unsigned long long>(s.frames_in), static_cast<unsigned long long>(s.frames_out),
               static_cast<unsigned long long>(nmea_pty.dropped_bytes + gnss_pty.dropped_bytes));
  io.stop();
  return kExitOk;
}

}  // namespace

void register_hil_command(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<HilArgs>();
  auto* hil = app.add_subcommand("hil", "Hardware in the loop: be the boat (thruster nodes on CAN, model, NMEA sensors on ptys)");
  hil->add_option("--vehicle", a->vehicle, "Built-in vehicle name or vehicle file")->capture_default_str();
  hil->add_option("--origin", a->origin, "LAT,LON (degrees) of the NED plane the boat moves in (the plan's origin)")
      ->capture_default_str();
  hil->add_option("--start", a->start, "Start pose N,E[,HEADING_DEG] in metres about the origin")->capture_default_str();
  hil->add_option("--current", a->current, "Water current SPEED@DIR_DEG (m/s, flowing towards DIR)")->capture_default_str();
  hil->add_option("--seed", a->seed, "Seed of the sensor noise, dropouts and wave disturbance")->capture_default_str();
  hil->add_option("--gnss-rate", a->gnss_rate_hz, "GNSS fixes per second (GST, GGA, RMC, VTG each), 1-10")
      ->check(CLI::Range(1.0, 10.0))
      ->capture_default_str();
  hil->add_option("--dropout", a->dropout, "Probability that any one sensor sample is lost")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  hil->add_option("--nmea", a->nmea, "Create a pty linked at PATH carrying the NMEA sentences (all of them, or "
                                     "all but the GNSS ones with --gnss)");
  hil->add_option("--gnss", a->gnss, "Create a second pty linked at PATH for the GNSS sentences only (for gpsd)");
  hil->add_option("--can-pty", a->can_pty, "Create a pty linked at PATH speaking slcan (the onboard opens slcan://PATH)");
  hil->add_option("--can", a->can_uri, "Or an existing CAN bus URI (socketcan://can0, slcan:///dev/ttyACM0)");
  hil->add_option("--bitrate", a->bitrate, "slcan bitrate")->capture_default_str();
  hil->add_option("--duration", a->duration_s, "Stop after this many seconds (0: at SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  hil->add_option("--rate", a->rate_hz, "Model steps per second")->check(CLI::Range(10.0, 1000.0))->capture_default_str();
  hil->add_option("--truth", a->truth, "Write the true track (CSV, 10 Hz) to this file");
  hil->callback([a, &exit_code] { exit_code = run_hil(*a); });
}

}  // namespace gannet::apps
