// Navigation sources against real peers on loopback: a TCP NMEA server, UDP datagrams, a log
// replayed at its own timing, and a real gpsd started by gpsfake (Debian gpsd, gpsd-clients).
#include "gannet/drivers/nav_source.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "gannet/drivers/driver_io.hpp"
#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::drivers {
namespace {

using namespace std::chrono_literals;

template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

const std::string kData = std::string(GANNET_SOURCE_DIR) + "/test/drivers/data/";
const math::GeodeticPosition kOrigin{math::deg_to_rad(38.7433333333), math::deg_to_rad(-9.155), 0.0};

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// The fixes of a log according to our decoder (GGA epochs), in the plane.
std::vector<math::Vec2> log_fixes(const std::string& path, const math::LocalTangentPlane& plane) {
  NmeaDecoder d;
  std::vector<math::Vec2> out;
  for (const char c : read_file(path))
    if (d.feed(c) == NmeaFeed::Accepted)
      if (const auto* g = std::get_if<NmeaGga>(&d.sentence().data)) out.push_back(plane.to_ned_horizontal(g->lat_rad, g->lon_rad));
  return out;
}

std::vector<math::GpsFix> drain(NavSource& s) {
  std::vector<math::GpsFix> out;
  math::GpsFix f;
  while (s.channels().pop(f)) out.push_back(f);
  return out;
}

int listen_loopback(int type, std::uint16_t& port) {
  const int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  port = ntohs(a.sin_port);
  if (type == SOCK_STREAM) ::listen(fd, 1);
  return fd;
}

TEST(NavSourceTcp, ReadsAStreamAndReconnectsWhenTheServerCloses) {
  std::uint16_t port = 0;
  const int server = listen_loopback(SOCK_STREAM, port);
  const math::LocalTangentPlane plane(kOrigin);
  DriverIo io;
  io.start();
  std::error_code ec;
  auto src = open_nav_source("tcp://127.0.0.1:" + std::to_string(port), plane, io, ec);
  ASSERT_FALSE(ec);
  const std::string log = read_file(kData + "track_12s.nmea");
  for (int round = 0; round < 2; ++round) {
    const int c = ::accept(server, nullptr, nullptr);
    ASSERT_GE(c, 0);
    ASSERT_EQ(::write(c, log.data(), log.size()), static_cast<ssize_t>(log.size()));
    ::close(c);  // the server goes away; the driver must come back
  }
  ASSERT_TRUE(wait_until([&] { return src->status().gps_fixes >= 24; }, 5000ms));
  const auto st = src->status();
  EXPECT_EQ(st.gps_fixes, 24u);
  EXPECT_GE(st.reconnects, 1u);
  const auto want = log_fixes(kData + "track_12s.nmea", plane);
  const auto got = drain(*src);
  ASSERT_EQ(got.size(), 24u);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_LT((got[i].pos_ned_m - want[i % 12]).norm(), 1e-9);
  ::close(server);
  io.stop();
}

TEST(NavSourceUdp, ReadsDatagrams) {
  std::uint16_t port = 0;
  const int probe = listen_loopback(SOCK_DGRAM, port);  // find a free port
  ::close(probe);
  const math::LocalTangentPlane plane(kOrigin);
  DriverIo io;
  io.start();
  std::error_code ec;
  auto src = open_nav_source("udp://127.0.0.1:" + std::to_string(port), plane, io, ec);
  ASSERT_FALSE(ec);
  ASSERT_TRUE(wait_until([&] { return src->status().state == LinkState::Connected; }, 2000ms));
  const int tx = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  to.sin_port = htons(port);
  // One sentence per datagram, without line ends, as many instruments send them.
  for (const char* s : {"$VDVBW,3.12,-0.08,A,3.05,0.11,A*72", "$HEHDT,271.1,T*2A"})
    ::sendto(tx, s, std::strlen(s), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  ASSERT_TRUE(wait_until([&] { return src->status().headings >= 1 && src->status().dopplers >= 1; }, 3000ms))
      << src->status().accepted << " accepted, " << src->status().rejected << " rejected";
  math::DopplerSample d;
  ASSERT_TRUE(src->channels().pop(d));
  EXPECT_NEAR(d.vel_water_body_mps.x(), 3.12 * 1852.0 / 3600.0, 1e-12);
  ::close(tx);
  io.stop();
}

TEST(NavSourceFile, ReplaysAtTheLogsOwnTiming) {
  // 12 epochs 1 s apart replayed at 10x: 11 gaps of 0.1 s.
  const math::LocalTangentPlane plane(kOrigin);
  DriverIo io;
  io.start();
  std::error_code ec;
  const auto t0 = std::chrono::steady_clock::now();
  auto src = open_nav_source("file://" + kData + "track_12s.nmea?speed=10", plane, io, ec);
  ASSERT_FALSE(ec);
  ASSERT_TRUE(wait_until([&] { return src->status().state == LinkState::Finished; }, 5000ms));
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(elapsed, 1.1 - 0.02);
  EXPECT_LT(elapsed, 2.5);
  EXPECT_EQ(src->status().gps_fixes, 12u);
  // Mission-time stamps follow the same pacing: consecutive fixes ≈ 0.1 s apart.
  const auto got = drain(*src);
  ASSERT_EQ(got.size(), 12u);
  for (std::size_t i = 1; i < got.size(); ++i) {
    const double gap = math::to_seconds(got[i].stamp - got[i - 1].stamp);
    EXPECT_GT(gap, 0.09) << i;
    EXPECT_LT(gap, 0.3) << i;
  }
  auto fast = open_nav_source("file://" + kData + "track_12s.nmea?speed=0", plane, io, ec);
  ASSERT_TRUE(wait_until([&] { return fast->status().state == LinkState::Finished; }, 2000ms));
  EXPECT_EQ(fast->status().gps_fixes, 12u);
  io.stop();
}

// A depth sounder that gives its position in GLL only (gpsd's sounder.log: SDDBT + ECGLL, 122
// of each): every GLL is a fix and every DBT a depth reading.
TEST(NavSourceFile, ASounderGivesFixesFromGllAndDepthsFromDbt) {
  const std::string log = std::string(GANNET_SHARED_DIR) + "/gpsd-logs/sounder.log";
  if (!std::ifstream(log)) GTEST_SKIP() << "no " << log << " (the shared gpsd logs)";
  std::size_t gll = 0, dbt = 0;
  {
    std::ifstream in(log);
    for (std::string line; std::getline(in, line);) gll += line.rfind("$ECGLL", 0) == 0, dbt += line.rfind("$SDDBT", 0) == 0;
  }
  ASSERT_GT(gll, 100u);
  const math::LocalTangentPlane plane({math::deg_to_rad(51.33), math::deg_to_rad(1.42), 0.0});
  DriverIo io;
  io.start();
  std::error_code ec;
  auto src = open_nav_source("file://" + log + "?speed=0", plane, io, ec);
  ASSERT_FALSE(ec);
  ASSERT_TRUE(wait_until([&] { return src->status().state == LinkState::Finished; }, 5000ms));
  io.stop();
  const auto st = src->status();
  EXPECT_EQ(st.gps_fixes, gll);
  EXPECT_EQ(st.depths, dbt);
  EXPECT_DOUBLE_EQ(st.last_depth_m, 2.3);  // the log's last DBT: 7.6 ft, 2.3 m, 1.3 fathoms
  EXPECT_TRUE(std::isnan(st.last_depth_offset_m));
  EXPECT_NEAR(st.last_lat_deg, 51.3314, 1e-4);  // 51°19.88' N, moored
  const auto got = drain(*src);
  ASSERT_FALSE(got.empty());
  EXPECT_LT(got.back().pos_ned_m.norm(), 1000.0);
}

TEST(NavSourceUri, RejectsMalformedUris) {
  const math::LocalTangentPlane plane(kOrigin);
  DriverIo io;
  std::error_code ec;
  for (const char* u : {"ttyUSB0", "serial:///dev/ttyUSB0?baud=1234", "tcp://127.0.0.1", "udp://:x",
                        "file:///x.nmea?speed=-1", "gpsd://127.0.0.1:0", "nmea://x"}) {
    EXPECT_EQ(open_nav_source(u, plane, io, ec), nullptr) << u;
    EXPECT_TRUE(ec) << u;
  }
}

bool have_gpsfake() {
  return std::system("PATH=/usr/sbin:/usr/bin:$PATH command -v gpsfake >/dev/null 2>&1 && "
                     "PATH=/usr/sbin:/usr/bin:$PATH command -v gpsd >/dev/null 2>&1") == 0;
}

/// gpsfake (a real gpsd behind it) replaying `log` once on a free loopback port, a line every
/// `cycle_s`, in its own process group (kill(-pid) stops gpsfake and its gpsd).
pid_t start_gpsfake(const std::string& log, const char* cycle_s, std::uint16_t& port) {
  const int probe = listen_loopback(SOCK_STREAM, port);
  ::close(probe);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("PATH", "/usr/sbin:/usr/bin:/bin", 1);
    ::setpgid(0, 0);
    const std::string p = std::to_string(port);
    ::execlp("gpsfake", "gpsfake", "-q", "-1", "-c", cycle_s, "-P", p.c_str(), log.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

// A real gpsd, started by gpsfake on a loopback port, replays the log; our gpsd client must
// receive TPV fixes at the log's positions (gpsd's NMEA decoder and ours must agree).
TEST(GpsdClientGpsfake, ReceivesTheLoggedPositions) {
  if (!have_gpsfake()) GTEST_SKIP() << "gpsfake/gpsd not installed (apt-get install gpsd gpsd-clients)";
  const std::string log = kData + "gpsd_track_40s.nmea";
  std::uint16_t port = 0;
  const pid_t pid = start_gpsfake(log, "0.05", port);
  ASSERT_GE(pid, 0);
  const math::LocalTangentPlane plane(kOrigin);
  DriverIo io;
  io.start();
  std::error_code ec;
  auto src = open_nav_source("gpsd://127.0.0.1:" + std::to_string(port), plane, io, ec);
  ASSERT_FALSE(ec);
  // gpsfake starts gpsd, which then waits for a client; ours retries until it is up.
  const bool got_enough = wait_until([&] { return src->status().gps_fixes >= 20; }, 30000ms);
  const auto st = src->status();
  ::kill(-pid, SIGTERM);
  int wstatus = 0;
  ::waitpid(pid, &wstatus, 0);
  io.stop();
  ASSERT_TRUE(got_enough) << st.gps_fixes << " fixes, " << st.accepted << " reports, last error: " << st.last_error;
  const auto want = log_fixes(log, plane);
  std::vector<math::GpsFix> got;
  math::GpsFix f;
  while (src->channels().pop(f)) got.push_back(f);
  ASSERT_GE(got.size(), 20u);
  std::size_t previous = 0;
  for (const auto& g : got) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < want.size(); ++i)
      if ((want[i] - g.pos_ned_m).norm() < (want[best] - g.pos_ned_m).norm()) best = i;
    // gpsd prints lat/lon with 9 decimals (0.1 mm); allow 1 mm.
    EXPECT_LT((want[best] - g.pos_ned_m).norm(), 1e-3) << g.pos_ned_m.transpose();
    EXPECT_GE(best, previous);  // in order along the track
    previous = best;
  }
}

// The same sounder through a real gpsd: gpsd (3.22) puts the DBT's depth into its TPV reports
// and our client counts it as a depth reading beside the fixes.
TEST(GpsdClientGpsfake, ReadsTheSoundersDepthThroughGpsd) {
  if (!have_gpsfake()) GTEST_SKIP() << "gpsfake/gpsd not installed (apt-get install gpsd gpsd-clients)";
  const std::string log = std::string(GANNET_SHARED_DIR) + "/gpsd-logs/sounder.log";
  if (!std::ifstream(log)) GTEST_SKIP() << "no " << log << " (the shared gpsd logs)";
  std::uint16_t port = 0;
  const pid_t pid = start_gpsfake(log, "0.01", port);
  ASSERT_GE(pid, 0);
  const math::LocalTangentPlane plane({math::deg_to_rad(51.33), math::deg_to_rad(1.42), 0.0});
  DriverIo io;
  io.start();
  std::error_code ec;
  auto src = open_nav_source("gpsd://127.0.0.1:" + std::to_string(port), plane, io, ec);
  ASSERT_FALSE(ec);
  const bool got_enough = wait_until([&] { return src->status().depths >= 20; }, 30000ms);
  const auto st = src->status();
  ::kill(-pid, SIGTERM);
  int wstatus = 0;
  ::waitpid(pid, &wstatus, 0);
  io.stop();
  ASSERT_TRUE(got_enough) << st.depths << " depths, " << st.gps_fixes << " fixes, last error: " << st.last_error;
  EXPECT_GE(st.gps_fixes, 20u);
  // The log's DBT metres are 2.3 to 2.4 m.
  EXPECT_GE(st.last_depth_m, 2.2);
  EXPECT_LE(st.last_depth_m, 2.5);
  EXPECT_NEAR(st.last_lat_deg, 51.3314, 1e-4);
}

// AIS through gpsd: gpsfake replays a real AIVDM log; gpsd decodes it and our client turns its
// "class": "AIS" reports into contacts. Every contact must be one of the reports gpsd's own
// regression decoding (the log's .chk) lists, at its position (to 1 mm) and with its course
// and speed; the static reports name the vessels.
TEST(GpsdClientGpsfake, TurnsGpsdAisReportsIntoContactsAsTheChkFileDecodesThem) {
  if (!have_gpsfake()) GTEST_SKIP() << "gpsfake/gpsd not installed (apt-get install gpsd gpsd-clients)";
  const std::string log = std::string(GANNET_SHARED_DIR) + "/gpsd-logs/ais-nmea.log";
  std::ifstream chk(log + ".chk");
  if (!chk) GTEST_SKIP() << "no " << log << ".chk (the shared gpsd logs)";
  const math::LocalTangentPlane plane({math::deg_to_rad(52.85), math::deg_to_rad(5.7), 0.0});
  struct Want {
    std::uint32_t mmsi;
    bool position;
    math::Vec2 ned;
    double sog, cog;
    std::string name;
  };
  std::vector<Want> want;
  std::size_t positions = 0;
  for (std::string line; std::getline(chk, line);) {
    const GpsdReport r = parse_gpsd_report(line);
    if (r.kind != GpsdReport::Kind::Ais || r.mmsi == 0) continue;
    if (!r.has_position && r.shipname.empty() && std::isnan(r.length_m)) continue;
    want.push_back({r.mmsi, r.has_position, r.has_position ? plane.to_ned_horizontal(r.lat_rad, r.lon_rad) : math::Vec2::Zero(),
                    r.speed_mps, r.course_rad, r.shipname});
    positions += r.has_position;
  }
  ASSERT_GE(positions, 50u);
  std::uint16_t port = 0;
  const pid_t pid = start_gpsfake(log, "0.01", port);
  ASSERT_GE(pid, 0);
  DriverIo io;
  io.start();
  std::error_code ec;
  auto src = open_nav_source("gpsd://127.0.0.1:" + std::to_string(port), plane, io, ec);
  ASSERT_FALSE(ec);
  std::vector<tasks::ContactReport> got;
  const auto drain = [&] {
    tasks::ContactReport c;
    while (src->channels().pop(c)) got.push_back(c);
    math::GpsFix f;
    while (src->channels().pop(f)) {
    }
  };
  std::size_t got_positions = 0;
  int wstatus = 0;
  bool exited = false;
  std::size_t last_count = 0;
  auto last_change = std::chrono::steady_clock::now();
  wait_until([&] {
    drain();
    got_positions = 0;
    for (const auto& c : got) got_positions += c.has_position;
    if (got.size() != last_count) last_count = got.size(), last_change = std::chrono::steady_clock::now();
    // gpsfake ends after one pass, or when its gpsd dies: gpsd here stops partway through
    // this log ("daemon died") after about half of it; then nothing more comes.
    exited = exited || ::waitpid(pid, &wstatus, WNOHANG) == pid;
    const bool stalled = got_positions > 0 && std::chrono::steady_clock::now() - last_change > 5s;
    return got_positions >= positions || exited || stalled;
  }, 60000ms);
  const auto st = src->status();
  ::kill(-pid, SIGTERM);
  // gpsfake whose gpsd died does not always honour SIGTERM: then SIGKILL.
  if (!exited && !wait_until([&] { return ::waitpid(pid, &wstatus, WNOHANG) == pid; }, 2000ms)) {
    ::kill(-pid, SIGKILL);
    ::waitpid(pid, &wstatus, 0);
  }
  io.stop();
  drain();
  got_positions = 0;
  for (const auto& c : got) got_positions += c.has_position;
  std::printf("# %zu of the log's %zu AIS position reports arrived as contacts (%llu AIS reports in all)\n", got_positions,
              positions, static_cast<unsigned long long>(st.ais_reports));
  EXPECT_EQ(st.queue_overruns, 0u);
  ASSERT_GE(got_positions, 100u) << st.ais_reports << " AIS reports, last error: " << st.last_error;
  std::size_t named = 0;
  for (const auto& c : got) {
    bool match = false;
    for (const auto& w : want) {
      if (w.mmsi != c.id || w.position != c.has_position) continue;
      if (c.has_position) {
        if ((w.ned - c.pos_ned_m).norm() > 1e-3) continue;
        if (std::isnan(w.sog) != std::isnan(c.sog_mps) || (!std::isnan(w.sog) && std::abs(w.sog - c.sog_mps) > 1e-9)) continue;
        if (std::isnan(w.cog) != std::isnan(c.cog_rad) || (!std::isnan(w.cog) && std::abs(w.cog - c.cog_rad) > 1e-9)) continue;
      } else if (std::string(c.name.data()) != std::string(tasks::contact_name(w.name).data())) {
        continue;
      }
      match = true;
      break;
    }
    EXPECT_TRUE(match) << "contact " << c.id << " at " << c.pos_ned_m.transpose() << " is not in the .chk decoding";
    named += c.name[0] != '\0';
  }
  EXPECT_GT(named, 0u);
}

}  // namespace
}  // namespace gannet::drivers
