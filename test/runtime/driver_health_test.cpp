// Driver health feeding the navigation supervisor, on a real NMEA stream: a GNSS (GGA, RMC and
// HDT once a second, seeded noise) sent as UDP datagrams on loopback to the udp:// driver,
// through runtime::VehicleIo into the loop. The drivers' clock is simulated and stepped with
// the loop's, and every datagram is waited for before the next cycle, so the run is
// deterministic: (a) the receiver going silent, (b) half its sentences failing their
// checksum, (c) its recovery, and (d) gpsd's real receiver logs, which must never trip it.
#include "gannet/runtime/vehicle_io.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/drivers/nmea_encoder.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/runtime/mission_runner.hpp"
#include "../support/mission_fixture.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

constexpr double kLatDeg = 38.7433, kLonDeg = -9.155;

std::uint16_t free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

/// A GNSS on udp:// with the drivers' clock under the test's hand.
class UdpGnss {
 public:
  explicit UdpGnss(const std::string& extra_params = "") : port_(free_udp_port()) {
    const std::string cfg = R"({"format": "gannet-vehicle-config-1",
      "origin": {"lat_deg": 38.7433, "lon_deg": -9.155, "height_m": 0},
      "drivers": [{"name": "gnss", "kind": "nav", "uri": "udp://127.0.0.1:)" + std::to_string(port_) + "\"" +
                            extra_params + "}]}";
    const auto parsed = drivers::parse_driver_config(cfg, "test-config.json");
    EXPECT_TRUE(parsed.config.has_value());
    auto opened = drivers::open_drivers(*parsed.config, [this] { return math::Time{math::Duration{clock_ns_.load()}}; });
    EXPECT_TRUE(opened.diagnostics.empty());
    source_ = opened.drivers->nav().at(0).source.get();
    io = make_driver_io(std::move(opened.drivers));
    const auto until = std::chrono::steady_clock::now() + 3s;
    while (source_->status().state != drivers::LinkState::Connected && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(2ms);
    EXPECT_EQ(source_->status().state, drivers::LinkState::Connected);
    tx_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  }
  ~UdpGnss() { ::close(tx_); }
  UdpGnss(const UdpGnss&) = delete;
  UdpGnss& operator=(const UdpGnss&) = delete;

  void set_time(double t_s) { clock_ns_ = math::from_seconds(t_s).count(); }
  /// Sends one datagram and waits until the driver has read it (its bytes and the line end).
  void send(const std::string& bytes) {
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    to.sin_port = htons(port_);
    // The driver reads datagrams of up to 4 KiB: a longer epoch goes in several, cut where a
    // sentence begins.
    for (std::size_t at = 0; at < bytes.size();) {
      std::size_t n = std::min<std::size_t>(bytes.size() - at, 4000);
      if (at + n < bytes.size()) {
        const std::size_t cut = bytes.find_last_of("$!", at + n - 1);
        if (cut != std::string::npos && cut > at) n = cut - at;
      }
      const std::uint64_t want = source_->status().bytes + n + 2;
      ASSERT_EQ(::sendto(tx_, bytes.data() + at, n, 0, reinterpret_cast<sockaddr*>(&to), sizeof to), static_cast<ssize_t>(n));
      const auto until = std::chrono::steady_clock::now() + 3s;
      while (source_->status().bytes < want && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(200us);
      ASSERT_GE(source_->status().bytes, want) << "the driver did not read the datagram";
      at += n;
    }
  }
  const drivers::NavSource& source() const { return *source_; }

 private:
  // Before `io`: the drivers' thread reads the clock until `io` is gone.
  std::atomic<std::int64_t> clock_ns_{0};
  std::uint16_t port_;
  drivers::NavSource* source_ = nullptr;
  int tx_ = -1;

 public:
  std::shared_ptr<VehicleIo> io;
};

/// One second of the receiver at mission time t: GGA, RMC, HDT about the origin with 0.5 m of
/// seeded noise. With `corrupt_p`, each sentence independently has one body byte flipped (its
/// checksum then fails) with that probability.
struct Receiver {
  std::mt19937 rng{7};
  std::uint64_t sentences = 0, corrupted = 0;
  std::string second(double t_s, double corrupt_p = 0.0) {
    std::normal_distribution<double> noise(0.0, 0.5);
    drivers::NmeaFixReport fix;
    fix.utc = std::chrono::sys_days{std::chrono::year{2026} / 6 / 1} + std::chrono::milliseconds(std::llround(t_s * 1000.0));
    fix.lat_rad = math::deg_to_rad(kLatDeg) + noise(rng) / 6378137.0;
    fix.lon_rad = math::deg_to_rad(kLonDeg) + noise(rng) / (6378137.0 * std::cos(math::deg_to_rad(kLatDeg)));
    std::string out;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (std::string s : {drivers::encode_gga(fix), drivers::encode_rmc(fix), drivers::encode_hdt(math::deg_to_rad(10.0))}) {
      ++sentences;
      if (u(rng) < corrupt_p) {
        // A digit or letter of the body, never a delimiter: a checksum failure, not framing.
        const std::size_t star = s.find('*');
        std::uniform_int_distribution<std::size_t> at(1, star - 1);
        std::size_t k = at(rng);
        while (s[k] == ',' || s[k] == '.') k = at(rng);
        s[k] = static_cast<char>(s[k] ^ 0x01);
        ++corrupted;
      }
      out += s;
    }
    return out;
  }
};

json plan_json(const char* on_nav_degraded) {
  return {{"gannet_plan", 1},
          {"name", "keep-here"},
          {"vehicle", "delfim"},
          {"limits", {{"nav_timeout_s", 5}}},
          {"on_nav_degraded", on_nav_degraded},
          {"steps", {{{"id", "stay"}, {"do", "wait"}, {"duration_s", 60}}}},
          {"on_abort", {{{"id", "stop"}, {"do", "wait"}, {"duration_s", 2}}}}};
}

const LogEntry* find(const std::vector<LogEntry>& log, const std::string& kind, const std::string& name) {
  for (const auto& e : log)
    if (e.kind == kind && e.name == name) return &e;
  return nullptr;
}
int count(const std::vector<LogEntry>& log, const std::string& kind, const std::string& name) {
  int n = 0;
  for (const auto& e : log) n += e.kind == kind && e.name == name;
  return n;
}

/// Flies the plan with the GNSS healthy, then `bad(t)` deciding each second's datagram from
/// 30 s to 60 s (empty: silent), healthy again after; until the end or 200 s.
template <class Bad>
void fly(MissionRunner& runner, UdpGnss& gnss, Receiver& rx, Bad bad) {
  int next_second = 0;
  while (runner.time_s() < 200.0) {
    const double t = runner.time_s();
    gnss.set_time(t);
    if (t + 1e-9 >= next_second) {
      const std::string bytes = next_second >= 30 && next_second < 60 ? bad(next_second) : rx.second(next_second);
      if (!bytes.empty()) gnss.send(bytes);
      ++next_second;
    }
    if (!runner.cycle()) break;
  }
}

TEST(DriverHealth, ASilentReceiverIsStaleAndDegradesNavigationAfterTheTimeout) {
  const test::Loaded l = test::load(plan_json("hold").dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  UdpGnss gnss;
  Receiver rx;
  SimOptions o = test::options_for(l);
  o.io = gnss.io;
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  fly(runner, gnss, rx, [](int) { return std::string(); });

  const LogEntry* stale = find(runner.log(), "alarm", "driver.degraded");
  const LogEntry* degraded = find(runner.log(), "alarm", "navigation.degraded");
  const LogEntry* back = find(runner.log(), "note", "driver.recovered");
  const LogEntry* recovered = find(runner.log(), "note", "navigation.recovered");
  ASSERT_NE(stale, nullptr);
  ASSERT_NE(degraded, nullptr);
  ASSERT_NE(back, nullptr);
  ASSERT_NE(recovered, nullptr);
  std::printf("last fix 29 s: driver.degraded at %.2f s %s\nnavigation.degraded at %.2f s %s\n"
              "fixes again at 60 s: driver.recovered at %.2f s, navigation.recovered at %.2f s; end %.1f s\n",
              stale->t_s, stale->detail.c_str(), degraded->t_s, degraded->detail.c_str(), back->t_s, recovered->t_s,
              runner.time_s());
  const json s = json::parse(stale->detail);
  EXPECT_EQ(s["driver"], "gnss");
  EXPECT_EQ(s["cause"], "stale");
  EXPECT_EQ(s["reason"].get<std::string>().rfind("gnss: no position fix for 5.", 0), 0u) << s.dump();
  // The last fix came at 29 s; 5 intervals of 1 s later it is stale, 5 s (nav_timeout_s) later
  // navigation is degraded, one control period (20 ms) of slack each.
  EXPECT_NEAR(stale->t_s, 34.0, 0.05);
  EXPECT_NEAR(degraded->t_s, 39.0, 0.05);
  const json d = json::parse(degraded->detail);
  EXPECT_EQ(d["position_source_ok"], false);
  EXPECT_EQ(d["policy"], "hold");
  EXPECT_TRUE(find(runner.log(), "event", "pause") != nullptr);
  EXPECT_NEAR(back->t_s, 60.0, 0.05);
  EXPECT_GE(recovered->t_s, back->t_s);
  EXPECT_LT(recovered->t_s, 61.0);
  EXPECT_EQ(count(runner.log(), "alarm", "driver.degraded"), 1);
  EXPECT_EQ(count(runner.log(), "alarm", "navigation.degraded"), 1);
  EXPECT_EQ(runner.report().outcome, "completed");
  EXPECT_TRUE(gnss.io->position_source_ok());
}

TEST(DriverHealth, HalfTheChecksumsFailingDegradesWithTheRateAndRecovers) {
  const test::Loaded l = test::load(plan_json("hold").dump());
  ASSERT_TRUE(l.check.verified());
  UdpGnss gnss;
  Receiver rx;
  SimOptions o = test::options_for(l);
  o.io = gnss.io;
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  fly(runner, gnss, rx, [&](int t) { return rx.second(t, 0.5); });

  const LogEntry* bad = find(runner.log(), "alarm", "driver.degraded");
  const LogEntry* degraded = find(runner.log(), "alarm", "navigation.degraded");
  const LogEntry* back = find(runner.log(), "note", "driver.recovered");
  const LogEntry* recovered = find(runner.log(), "note", "navigation.recovered");
  ASSERT_NE(bad, nullptr);
  ASSERT_NE(degraded, nullptr);
  ASSERT_NE(back, nullptr);
  ASSERT_NE(recovered, nullptr);
  std::printf("%llu of the 90 sentences of 30..60 s corrupted\ndriver.degraded at %.2f s %s\nnavigation.degraded at %.2f s %s\n"
              "clean from 60 s: driver.recovered at %.2f s %s, navigation.recovered at %.2f s; end %.1f s\n",
              static_cast<unsigned long long>(rx.corrupted), bad->t_s,
              bad->detail.c_str(), degraded->t_s, degraded->detail.c_str(), back->t_s, back->detail.c_str(),
              recovered->t_s, runner.time_s());
  const json b = json::parse(bad->detail);
  EXPECT_EQ(b["cause"], "checksum_rate");
  const std::string reason = b["reason"];
  EXPECT_EQ(reason.rfind("gnss: ", 0), 0u) << reason;
  EXPECT_NE(reason.find(" % checksum failures over the last 10 s"), std::string::npos) << reason;
  EXPECT_GT(b["checksum_failure_pct"].get<double>(), 20.0);
  EXPECT_GT(bad->t_s, 30.0);
  EXPECT_LT(bad->t_s, 40.0);
  EXPECT_NEAR(degraded->t_s, bad->t_s + 5.0, 0.05);
  EXPECT_EQ(json::parse(degraded->detail)["position_source_ok"], false);
  // The σ never went bad: half the fixes still arrive. It is the drivers' health that holds.
  EXPECT_LT(json::parse(degraded->detail)["position_sigma_m"].get<double>(), l.vehicle.max_position_sigma_m);
  // Clean from 60 s: under 10 % over the window once 8 of its 10 seconds are clean.
  EXPECT_GT(back->t_s, 60.0);
  EXPECT_LT(back->t_s, 70.5);
  EXPECT_LT(json::parse(back->detail)["checksum_failure_pct"].get<double>(), 10.0);
  EXPECT_NEAR(recovered->t_s, back->t_s, 0.05);
  EXPECT_EQ(runner.report().outcome, "completed");
  // Status: the counts behind the verdict.
  const auto health = gnss.io->health();
  ASSERT_EQ(health.size(), 1u);
  EXPECT_EQ(health[0].health, "ok");
  ASSERT_TRUE(health[0].nav.has_value());
  EXPECT_EQ(health[0].checksum_failures, rx.corrupted);
  EXPECT_TRUE(health[0].nav->position);
}

TEST(DriverHealth, TheAbortPolicyAppliesToAStaleReceiver) {
  const test::Loaded l = test::load(plan_json("abort").dump());
  ASSERT_TRUE(l.check.verified());
  UdpGnss gnss;
  Receiver rx;
  SimOptions o = test::options_for(l);
  o.io = gnss.io;
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  fly(runner, gnss, rx, [](int) { return std::string(); });
  const LogEntry* degraded = find(runner.log(), "alarm", "navigation.degraded");
  ASSERT_NE(degraded, nullptr);
  EXPECT_NEAR(degraded->t_s, 39.0, 0.05);
  EXPECT_NE(find(runner.log(), "event", "navigation.degraded"), nullptr);
  EXPECT_EQ(runner.report().outcome, "aborted");
}

TEST(DriverHealth, AConfiguredStaleTimeoutWins) {
  const test::Loaded l = test::load(plan_json("hold").dump());
  ASSERT_TRUE(l.check.verified());
  UdpGnss gnss(R"(, "params": {"stale_s": 2.5})");
  Receiver rx;
  SimOptions o = test::options_for(l);
  o.io = gnss.io;
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  fly(runner, gnss, rx, [](int) { return std::string(); });
  const LogEntry* stale = find(runner.log(), "alarm", "driver.degraded");
  ASSERT_NE(stale, nullptr);
  EXPECT_NEAR(stale->t_s, 31.5, 0.05);
  EXPECT_EQ(json::parse(stale->detail)["stale_after_s"], 2.5);
}

// (d) A healthy receiver with the occasional bad sentence (3 %, seeded) for ten minutes: the
// window's rate stays under the limit and nothing is ever raised.
TEST(DriverHealth, OccasionalBadSentencesNeverTripIt) {
  UdpGnss gnss;
  Receiver rx;
  struct NullSink final : NavSink {
    void push(const math::GpsFix&) noexcept override {}
    void push(const math::HeadingSample&) noexcept override {}
    void push(const math::DopplerSample&) noexcept override {}
  } sink;
  double worst = 0;
  for (int t = 0; t < 600; ++t) {
    gnss.set_time(t);
    gnss.send(rx.second(t, 0.03));
    gnss.io->sense(math::time_at(t), sink);
    worst = std::max(worst, gnss.io->health()[0].nav->checksum_fraction);
    DriverHealthChange c;
    EXPECT_FALSE(gnss.io->poll_health_change(c)) << t << " s: " << c.health.message.data();
    EXPECT_TRUE(gnss.io->position_source_ok());
  }
  std::printf("%llu of %llu sentences corrupted; worst 10 s window %.1f %% (limit 20 %%)\n",
              static_cast<unsigned long long>(rx.corrupted), static_cast<unsigned long long>(rx.sentences), 100 * worst);
  EXPECT_GT(rx.corrupted, 30u);
  EXPECT_GT(worst, 0.0);
}

// (d) gpsd's regression logs of real receivers, one epoch (a new GGA/RMC time) per datagram at
// the log's own pace: their occasional bad sentence must never make a driver degraded. The
// gpsfake comment lines ('#') are not receiver output and are left out.
struct Epoch {
  double t_s;
  std::string bytes;
};
std::vector<Epoch> epochs_of(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::string text, line;
  while (std::getline(f, line))
    if (line.empty() || line[0] != '#') text += line + "\n";
  drivers::NmeaDecoder d;
  std::vector<Epoch> out;
  std::optional<drivers::NmeaTimeOfDay> epoch;
  std::size_t from = 0, sentence_start = 0;
  double t = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '$' || text[i] == '!') sentence_start = i;
    if (d.feed(text[i]) != drivers::NmeaFeed::Accepted) continue;
    std::optional<drivers::NmeaTimeOfDay> utc;
    std::visit([&utc](const auto& s) {
      if constexpr (requires { s.utc; }) utc = s.utc;
    }, d.sentence().data);
    if (!utc || utc == epoch) continue;
    if (epoch) {
      const double dt = std::chrono::duration<double>(*utc - *epoch).count();
      out.push_back({t, text.substr(from, sentence_start - from)});
      t += dt > 0 && dt < 5 ? dt : 1.0;
      from = sentence_start;
    }
    epoch = utc;
  }
  out.push_back({t, text.substr(from)});
  return out;
}

TEST(DriverHealth, RealReceiverLogsNeverTripIt) {
  const std::filesystem::path logs = std::filesystem::path(GANNET_SHARED_DIR) / "gpsd-logs";
  if (!std::filesystem::exists(logs)) GTEST_SKIP() << "no " << logs;
  struct NullSink final : NavSink {
    void push(const math::GpsFix&) noexcept override {}
    void push(const math::HeadingSample&) noexcept override {}
    void push(const math::DopplerSample&) noexcept override {}
  } sink;
  int judged = 0, acquiring = 0;
  for (const char* name : {"bu353s4", "furuno_gl_ga", "garmin17n", "gp-320fw-2019-04-06-overflow", "haicom-305N", "mt3339",
                           "neo-m8n", "nmea-rtk", "quectel-L70", "sl869", "st-teseo-liv3f", "telit-he910", "ublox-zed-f9p-nmea"}) {
    const auto epochs = epochs_of(logs / (std::string(name) + ".log"));
    UdpGnss gnss;
    double worst_checksum = 0, worst_garbage = 0;
    for (const Epoch& e : epochs) {
      gnss.set_time(e.t_s);
      gnss.send(e.bytes);
      gnss.io->sense(math::time_at(e.t_s), sink);
      const auto h = gnss.io->health();
      worst_checksum = std::max(worst_checksum, h[0].nav->checksum_fraction);
      worst_garbage = std::max(worst_garbage, h[0].nav->garbage_fraction);
      EXPECT_TRUE(gnss.io->position_source_ok()) << name << " at " << e.t_s << " s: " << h[0].message;
      // Receivers logged while still acquiring (haicom-305N, sl869) talk for a few seconds
      // before their first fix: that shows as no_data (they are not yet a position source),
      // and only until the first fix. Nothing else may ever be raised.
      DriverHealthChange c;
      while (gnss.io->poll_health_change(c)) {
        const auto r = c.health.reason;
        if (r == drivers::NavHealthReason::NoData && gnss.source().status().gps_fixes == 0) {
          ++acquiring;
          std::printf("  %s at %.1f s: %s\n", name, e.t_s, c.health.message.data());
          continue;
        }
        if (r == drivers::NavHealthReason::None && c.health.position) continue;  // its first fix
        ADD_FAILURE() << name << " at " << e.t_s << " s: " << drivers::nav_health_reason_name(r) << " "
                      << c.health.message.data();
      }
    }
    const auto st = gnss.source().status();
    std::printf("%-30s %3zu epochs over %5.1f s, %4llu sentences, %3llu checksum failures, %5llu garbage bytes; "
                "worst window: %4.1f %% checksums, %4.1f %% garbage\n",
                name, epochs.size(), epochs.back().t_s, static_cast<unsigned long long>(st.accepted + st.rejected),
                static_cast<unsigned long long>(st.checksum_failures), static_cast<unsigned long long>(st.garbage_bytes),
                100 * worst_checksum, 100 * worst_garbage);
    judged += st.gps_fixes > 0;
  }
  EXPECT_EQ(judged, 13);
  EXPECT_LE(acquiring, 2);
}

// The counter-case on real bytes: a u-blox receiver speaking its binary protocol at an NMEA
// driver is garbage.
TEST(DriverHealth, ABinaryReceiverOnAnNmeaDriverIsGarbage) {
  const std::filesystem::path log = std::filesystem::path(GANNET_SHARED_DIR) / "gpsd-logs" / "ublox-neo-m8n.log";
  if (!std::filesystem::exists(log)) GTEST_SKIP() << "no " << log;
  std::ifstream f(log, std::ios::binary);
  std::string text, line;
  while (std::getline(f, line))
    if (line.empty() || line[0] != '#') text += line + "\n";
  UdpGnss gnss;
  struct NullSink final : NavSink {
    void push(const math::GpsFix&) noexcept override {}
    void push(const math::HeadingSample&) noexcept override {}
    void push(const math::DopplerSample&) noexcept override {}
  } sink;
  // The log as one second's worth each time, ten times over.
  bool garbage = false;
  std::string message;
  for (int t = 0; t < 10; ++t) {
    gnss.set_time(t);
    gnss.send(text);
    gnss.io->sense(math::time_at(t), sink);
    DriverHealthChange c;
    while (gnss.io->poll_health_change(c))
      if (c.health.reason == drivers::NavHealthReason::Garbage) garbage = true, message = c.health.message.data();
  }
  const auto st = gnss.source().status();
  std::printf("ublox-neo-m8n: %llu bytes, %llu garbage; %s\n", static_cast<unsigned long long>(st.bytes),
              static_cast<unsigned long long>(st.garbage_bytes), message.c_str());
  EXPECT_TRUE(garbage);
  EXPECT_NE(message.find("% of the bytes form no sentence over the last 10 s"), std::string::npos) << message;
}

}  // namespace
}  // namespace gannet::runtime
