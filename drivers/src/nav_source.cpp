#include "gannet/drivers/nav_source.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ip/udp.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <nlohmann/json.hpp>

#include "driver_io_impl.hpp"
#include "gannet/drivers/device_uri.hpp"
#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/drivers/nmea_samples.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::drivers {

std::string_view link_state_name(LinkState s) noexcept {
  switch (s) {
    case LinkState::Connecting: return "connecting";
    case LinkState::Connected: return "connected";
    case LinkState::Backoff: return "backoff";
    case LinkState::Finished: return "finished";
    case LinkState::Failed: return "failed";
  }
  return "?";
}

namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using asio::ip::udp;

std::optional<speed_t> baud_constant(std::uint64_t baud) {
  switch (baud) {
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return std::nullopt;
  }
}

/// Common to every source: channels, status, back-off, the shared_ptr lifetime of handlers.
class SourceCore : public std::enable_shared_from_this<SourceCore> {
 public:
  SourceCore(DriverIo& io, std::shared_ptr<NavSensorChannels> ch)
      : io_(io), channels_(std::move(ch)), timer_(io.impl().context) {}
  virtual ~SourceCore() = default;
  void begin() { asio::post(timer_.get_executor(), [self = shared_from_this()] { self->open(); }); }
  void shutdown() {
    closing_ = true;
    asio::post(timer_.get_executor(), [self = shared_from_this()] {
      self->timer_.cancel();
      self->close();
    });
  }

 protected:
  virtual void open() = 0;
  virtual void close() = 0;

  void connected() {
    backoff_.reset();
    channels_->update_status([](NavSensorStatus& s) { s.state = LinkState::Connected; });
  }
  void fail(const std::string& what, bool retry = true) {
    close();
    channels_->update_status([&](NavSensorStatus& s) {
      s.last_error = what;
      s.state = retry && !closing_ ? LinkState::Backoff : LinkState::Failed;
      if (retry) ++s.reconnects;
    });
    if (!retry || closing_) return;
    timer_.expires_after(backoff_.next());
    timer_.async_wait([self = shared_from_this()](auto ec) {
      if (!ec && !self->closing_) self->open();
    });
  }

  DriverIo& io_;
  std::shared_ptr<NavSensorChannels> channels_;
  asio::steady_timer timer_;
  Backoff backoff_;
  std::atomic<bool> closing_{false};
};

/// NMEA bytes from any transport -> decoder -> assembler -> channels.
class NmeaCore : public SourceCore {
 public:
  NmeaCore(DriverIo& io, std::shared_ptr<NavSensorChannels> ch, const math::LocalTangentPlane& plane)
      : SourceCore(io, std::move(ch)), assembler_(plane) {}

 protected:
  /// Feeds bytes and hands every accepted sentence on. With `hold_new_epoch`, stops at the
  /// first accepted sentence whose UTC time differs from epoch_ and keeps it in pending_
  /// (not yet delivered); returns the bytes consumed.
  std::size_t feed(const char* data, std::size_t n, bool hold_new_epoch = false) {
    const math::Time now = io_.now();
    Tally tally;
    std::size_t i = 0;
    while (i < n) {
      const char c = data[i++];
      const std::uint64_t garbage_before = decoder_.stats().garbage_bytes;
      const NmeaFeed f = decoder_.feed(c);
      // Line ends between sentences are how NMEA is framed, not garbage.
      if (decoder_.stats().garbage_bytes != garbage_before && c != '\r' && c != '\n') ++tally.garbage_bytes;
      if (f == NmeaFeed::Rejected) {
        ++tally.rejected;
        const NmeaReject why = decoder_.last_reject();
        if (why == NmeaReject::BadChecksum || why == NmeaReject::NoChecksum) ++tally.checksum_failures;
      }
      if (f != NmeaFeed::Accepted) continue;
      ++tally.accepted;
      if (decoder_.sentence().warning != NmeaReject::None) ++tally.warnings;
      if (hold_new_epoch) {
        std::optional<NmeaTimeOfDay> t;
        std::visit([&t](const auto& d) {
          if constexpr (requires { d.utc; }) t = d.utc;
        }, decoder_.sentence().data);
        if (t && t != epoch_) {
          pending_ = decoder_.sentence();
          pending_utc_ = t;
          break;
        }
      }
      deliver(decoder_.sentence(), now, tally);
    }
    tally.bytes = i;
    publish(tally, now);
    return i;
  }

  struct Tally {
    std::uint64_t bytes = 0, accepted = 0, rejected = 0, warnings = 0, fixes = 0, headings = 0, dopplers = 0, imus = 0, depths = 0;
    std::uint64_t checksum_failures = 0, garbage_bytes = 0;
    std::optional<double> lat_deg, lon_deg, heading_deg;
    std::optional<math::DepthSample> depth;
  };

  void deliver(const NmeaSentence& sentence, math::Time now, Tally& tally) {
    const NmeaSamples s = assembler_.on_sentence(sentence, now);
    if (s.gps) {
      channels_->push(*s.gps);
      ++tally.fixes;
      tally.lat_deg = math::rad_to_deg(s.lat_rad);
      tally.lon_deg = math::rad_to_deg(s.lon_rad);
    }
    if (s.heading) {
      channels_->push(*s.heading);
      ++tally.headings;
      tally.heading_deg = math::rad_to_deg(s.heading->heading_rad);
    }
    if (s.doppler) {
      channels_->push(*s.doppler);
      ++tally.dopplers;
    }
    if (s.imu) {
      channels_->push(*s.imu);
      ++tally.imus;
    }
    if (s.depth) {
      ++tally.depths;
      tally.depth = s.depth;
    }
  }

  void publish(const Tally& t, math::Time now) {
    channels_->update_status([&](NavSensorStatus& st) {
      st.bytes += t.bytes;
      st.accepted += t.accepted;
      st.rejected += t.rejected;
      st.warnings += t.warnings;
      st.checksum_failures += t.checksum_failures;
      st.garbage_bytes += t.garbage_bytes;
      st.gps_fixes += t.fixes;
      st.headings += t.headings;
      st.dopplers += t.dopplers;
      st.imus += t.imus;
      if (t.fixes + t.headings + t.dopplers + t.imus + t.depths > 0) st.last_sample = now;
      if (t.fixes > 0) st.last_fix = now;
      if (t.lat_deg) {
        st.last_lat_deg = *t.lat_deg;
        st.last_lon_deg = *t.lon_deg;
      }
      if (t.heading_deg) st.last_heading_deg = *t.heading_deg;
      st.depths += t.depths;
      if (t.depth) st.last_depth_m = t.depth->depth_m, st.last_depth_offset_m = t.depth->offset_m;
    });
  }

  std::optional<NmeaTimeOfDay> epoch_;
  std::optional<NmeaSentence> pending_;
  std::optional<NmeaTimeOfDay> pending_utc_;
  NmeaDecoder decoder_;
  NmeaSampleAssembler assembler_;
  std::array<char, 4096> buf_{};
};

/// serial:// and tcp:// : a byte stream.
template <class Stream>
class NmeaStreamCore final : public NmeaCore {
 public:
  NmeaStreamCore(DriverIo& io, std::shared_ptr<NavSensorChannels> ch, const math::LocalTangentPlane& plane,
                 DeviceUri uri)
      : NmeaCore(io, std::move(ch), plane), uri_(std::move(uri)), stream_(io.impl().context) {}

 private:
  void open() override {
    if constexpr (std::is_same_v<Stream, tcp::socket>) {
      const auto hp = uri_.host_port();
      boost::system::error_code ec;
      const auto addr = asio::ip::make_address(hp->first == "localhost" ? "127.0.0.1" : hp->first, ec);
      if (ec) return fail("address " + hp->first + ": " + ec.message(), false);
      stream_.async_connect(tcp::endpoint(addr, hp->second), [self = me()](auto cec) {
        if (cec) return self->fail("connect " + self->uri_.authority + ": " + cec.message());
        self->connected();
        self->read();
      });
    } else {
      const int fd = ::open(uri_.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
      if (fd < 0) return fail("open " + uri_.path + ": " + std::strerror(errno));
      termios t{};
      if (::tcgetattr(fd, &t) == 0) {
        ::cfmakeraw(&t);
        const speed_t sp = *baud_constant(*uri_.query_uint("baud", 4800));
        ::cfsetispeed(&t, sp);
        ::cfsetospeed(&t, sp);
        t.c_cflag |= CLOCAL | CREAD;
        ::tcsetattr(fd, TCSANOW, &t);
      }
      boost::system::error_code ec;
      stream_.assign(fd, ec);
      if (ec) return fail("assign: " + ec.message());
      connected();
      read();
    }
  }
  void close() override {
    boost::system::error_code ignored;
    stream_.close(ignored);
  }
  void read() {
    stream_.async_read_some(asio::buffer(buf_), [self = me()](auto ec, std::size_t n) {
      if (ec) return self->fail("read: " + ec.message());
      self->feed(self->buf_.data(), n);
      self->read();
    });
  }
  std::shared_ptr<NmeaStreamCore> me() { return std::static_pointer_cast<NmeaStreamCore>(shared_from_this()); }

  DeviceUri uri_;
  Stream stream_;
};

/// udp:// : datagrams, each one or more sentences.
class NmeaUdpCore final : public NmeaCore {
 public:
  NmeaUdpCore(DriverIo& io, std::shared_ptr<NavSensorChannels> ch, const math::LocalTangentPlane& plane,
              DeviceUri uri)
      : NmeaCore(io, std::move(ch), plane), uri_(std::move(uri)), socket_(io.impl().context) {}

 private:
  void open() override {
    const auto hp = uri_.host_port();
    boost::system::error_code ec;
    const auto addr = asio::ip::make_address(hp->first, ec);
    if (ec) return fail("address " + hp->first + ": " + ec.message(), false);
    const udp::endpoint ep(addr, hp->second);
    socket_.open(ep.protocol(), ec);
    if (!ec) socket_.set_option(udp::socket::reuse_address(true), ec);
    if (!ec) socket_.bind(ep, ec);
    if (ec) return fail("bind " + uri_.authority + ": " + ec.message());
    connected();
    read();
  }
  void close() override {
    boost::system::error_code ignored;
    socket_.close(ignored);
  }
  void read() {
    socket_.async_receive(asio::buffer(buf_), [self = me()](auto ec, std::size_t n) {
      if (ec) return self->fail("receive: " + ec.message());
      self->feed(self->buf_.data(), n);
      self->feed("\r\n", 2);  // a datagram ends any sentence it holds
      self->read();
    });
  }
  std::shared_ptr<NmeaUdpCore> me() { return std::static_pointer_cast<NmeaUdpCore>(shared_from_this()); }
  DeviceUri uri_;
  udp::socket socket_;
};

/// file:// : a log replayed at the pace of its sentences' UTC times.
class NmeaFileCore final : public NmeaCore {
 public:
  NmeaFileCore(DriverIo& io, std::shared_ptr<NavSensorChannels> ch, const math::LocalTangentPlane& plane,
               DeviceUri uri, double speed, bool loop)
      : NmeaCore(io, std::move(ch), plane), uri_(std::move(uri)), speed_(speed), loop_(loop) {}

 private:
  void open() override {
    std::ifstream f(uri_.path, std::ios::binary);
    if (!f) return fail("open " + uri_.path + ": " + std::strerror(errno), false);
    std::ostringstream s;
    s << f.rdbuf();
    data_ = s.str();
    pos_ = 0;
    epoch_.reset();
    connected();
    step();
  }
  void close() override {}
  void step() {
    // The sentence that opened this epoch was held back until its time came: deliver it now.
    if (pending_) {
      Tally tally;
      const math::Time now = io_.now();
      deliver(*pending_, now, tally);
      publish(tally, now);
      pending_.reset();
    }
    while (!closing_) {
      if (pos_ >= data_.size()) {
        if (!loop_) {
          channels_->update_status([](NavSensorStatus& st) { st.state = LinkState::Finished; });
          return;
        }
        pos_ = 0;
        epoch_.reset();
      }
      pos_ += feed(data_.data() + pos_, data_.size() - pos_, speed_ > 0.0);
      if (!pending_) continue;
      auto delta = epoch_ ? *pending_utc_ - *epoch_ : NmeaTimeOfDay{0};
      epoch_ = pending_utc_;
      if (delta <= NmeaTimeOfDay{0}) {  // the first epoch, a midnight wrap or disorder: no wait
        step();
        return;
      }
      delta = std::min(delta, NmeaTimeOfDay{5000});
      timer_.expires_after(std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::duration<double, std::milli>(static_cast<double>(delta.count()) / speed_)));
      timer_.async_wait([self = me()](auto ec) {
        if (!ec) self->step();
      });
      return;
    }
  }
  std::shared_ptr<NmeaFileCore> me() { return std::static_pointer_cast<NmeaFileCore>(shared_from_this()); }
  DeviceUri uri_;
  double speed_;
  bool loop_;
  std::string data_;
  std::size_t pos_ = 0;
};

/// gpsd://host:port : ?WATCH then newline-delimited JSON reports.
class GpsdCore final : public SourceCore {
 public:
  GpsdCore(DriverIo& io, std::shared_ptr<NavSensorChannels> ch, const math::LocalTangentPlane& plane, DeviceUri uri)
      : SourceCore(io, std::move(ch)), plane_(plane), uri_(std::move(uri)), socket_(io.impl().context) {}

 private:
  void open() override {
    const auto hp = uri_.host_port();
    boost::system::error_code ec;
    const auto addr = asio::ip::make_address(hp->first == "localhost" ? "127.0.0.1" : hp->first, ec);
    if (ec) return fail("address " + hp->first + ": " + ec.message(), false);
    socket_.async_connect(tcp::endpoint(addr, hp->second), [self = me()](auto cec) {
      if (cec) return self->fail("connect " + self->uri_.authority + ": " + cec.message());
      self->connected();
      self->input_.consume(self->input_.size());
      asio::async_write(self->socket_, asio::buffer(kWatch), [self](auto wec, std::size_t) {
        if (wec) return self->fail("write: " + wec.message());
        self->read();
      });
    });
  }
  void close() override {
    boost::system::error_code ignored;
    socket_.close(ignored);
  }
  void read() {
    asio::async_read_until(socket_, input_, '\n', [self = me()](auto ec, std::size_t n) {
      if (ec) return self->fail("read: " + ec.message());
      std::string line(asio::buffers_begin(self->input_.data()), asio::buffers_begin(self->input_.data()) +
                                                                     static_cast<std::ptrdiff_t>(n));
      self->input_.consume(n);
      self->handle(line);
      self->read();
    });
  }
  void handle(const std::string& line) {
    const math::Time now = io_.now();
    const GpsdReport r = parse_gpsd_report(line);
    bool fix = false, heading = false, ais = false;
    if (r.kind == GpsdReport::Kind::Tpv && r.mode >= 2 && r.has_position) {
      math::GpsFix f;
      f.stamp = now;
      f.pos_ned_m = plane_.to_ned_horizontal(r.lat_rad, r.lon_rad);
      f.sigma_m = r.sigma_m;
      channels_->push(f);
      fix = true;
    } else if (r.kind == GpsdReport::Kind::Ais && r.mmsi != 0 && (r.has_position || !r.shipname.empty() || !std::isnan(r.length_m))) {
      tasks::ContactReport c;
      c.id = r.mmsi;
      c.stamp = now;
      c.has_position = r.has_position;
      if (r.has_position) c.pos_ned_m = plane_.to_ned_horizontal(r.lat_rad, r.lon_rad);
      c.cog_rad = r.course_rad;
      c.sog_mps = r.speed_mps;
      c.name = tasks::contact_name(r.shipname);
      c.length_m = r.length_m;
      channels_->push(c);
      ais = true;
    } else if (r.kind == GpsdReport::Kind::Att && !std::isnan(r.heading_rad)) {
      math::HeadingSample h;
      h.stamp = now;
      h.heading_rad = r.heading_rad;
      h.yaw_rate_valid = !std::isnan(r.rot_rps);
      h.yaw_rate_rps = h.yaw_rate_valid ? r.rot_rps : 0.0;
      channels_->push(h);
      heading = true;
    }
    channels_->update_status([&](NavSensorStatus& s) {
      s.bytes += line.size();
      if (r.kind == GpsdReport::Kind::None) {
        ++s.rejected;
      } else {
        ++s.accepted;
      }
      if (r.kind == GpsdReport::Kind::Error) s.last_error = "gpsd: " + r.message;
      if (fix) {
        ++s.gps_fixes;
        s.last_lat_deg = math::rad_to_deg(r.lat_rad);
        s.last_lon_deg = math::rad_to_deg(r.lon_rad);
        s.last_sample = now;
        s.last_fix = now;
      }
      if (ais) ++s.ais_reports;
      if (r.kind == GpsdReport::Kind::Tpv && !std::isnan(r.depth_m)) {
        ++s.depths;
        s.last_depth_m = r.depth_m;
        s.last_sample = now;
      }
      if (heading) {
        ++s.headings;
        s.last_heading_deg = math::rad_to_deg(r.heading_rad);
        s.last_sample = now;
      }
    });
  }
  std::shared_ptr<GpsdCore> me() { return std::static_pointer_cast<GpsdCore>(shared_from_this()); }

  static constexpr std::string_view kWatch = "?WATCH={\"enable\":true,\"json\":true}\n";
  math::LocalTangentPlane plane_;
  DeviceUri uri_;
  tcp::socket socket_;
  asio::streambuf input_{1 << 16};  // bounded: a line longer than 64 KiB is an error
};

class CoreNavSource final : public NavSource {
 public:
  CoreNavSource(std::string uri, std::shared_ptr<NavSensorChannels> ch, std::shared_ptr<SourceCore> core)
      : NavSource(std::move(uri), std::move(ch)), core_(std::move(core)) {
    core_->begin();
  }
  ~CoreNavSource() override { core_->shutdown(); }

 private:
  std::shared_ptr<SourceCore> core_;
};

}  // namespace

std::unique_ptr<NavSource> open_nav_source(std::string_view uri_text, const math::LocalTangentPlane& plane,
                                           DriverIo& io, std::error_code& ec) {
  ec = std::make_error_code(std::errc::invalid_argument);
  const auto uri = parse_device_uri(uri_text);
  if (!uri) return nullptr;
  auto ch = std::make_shared<NavSensorChannels>();
  std::shared_ptr<SourceCore> core;
  const std::string text(uri_text);
  if (uri->scheme == "serial") {
    const auto baud = uri->query_uint("baud", 4800);
    if (uri->path.empty() || !baud || !baud_constant(*baud)) return nullptr;
    core = std::make_shared<NmeaStreamCore<asio::posix::stream_descriptor>>(io, ch, plane, *uri);
  } else if (uri->scheme == "tcp") {
    if (!uri->host_port()) return nullptr;
    core = std::make_shared<NmeaStreamCore<tcp::socket>>(io, ch, plane, *uri);
  } else if (uri->scheme == "udp") {
    if (!uri->host_port()) return nullptr;
    core = std::make_shared<NmeaUdpCore>(io, ch, plane, *uri);
  } else if (uri->scheme == "file") {
    const auto speed = uri->query_double("speed", 1.0);
    const auto loop = uri->query_uint("loop", 0);
    if (uri->path.empty() || !speed || *speed < 0.0 || !loop || *loop > 1) return nullptr;
    core = std::make_shared<NmeaFileCore>(io, ch, plane, *uri, *speed, *loop == 1);
  } else if (uri->scheme == "gpsd") {
    if (!uri->host_port()) return nullptr;
    core = std::make_shared<GpsdCore>(io, ch, plane, *uri);
  } else {
    return nullptr;
  }
  ec.clear();
  return std::make_unique<CoreNavSource>(text, ch, core);
}

GpsdReport parse_gpsd_report(std::string_view line) {
  GpsdReport r;
  const auto j = nlohmann::json::parse(line, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("class") || !j["class"].is_string()) return r;
  auto num = [&j](const char* key) {
    const auto it = j.find(key);
    return it != j.end() && it->is_number() ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
  };
  auto text = [&j](const char* key) {
    const auto it = j.find(key);
    return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
  };
  const std::string cls = j["class"].get<std::string>();
  if (cls == "TPV") {
    r.kind = GpsdReport::Kind::Tpv;
    const double mode = num("mode");
    r.mode = std::isnan(mode) ? 0 : static_cast<int>(mode);
    const double lat = num("lat");
    const double lon = num("lon");
    r.has_position = !std::isnan(lat) && !std::isnan(lon) && std::abs(lat) <= 90.0 && std::abs(lon) <= 180.0;
    if (r.has_position) {
      r.lat_rad = math::deg_to_rad(lat);
      r.lon_rad = math::deg_to_rad(lon);
    }
    r.alt_hae_m = num("altHAE");
    const double epx = num("epx");
    const double epy = num("epy");
    if (!std::isnan(epx) && !std::isnan(epy)) r.sigma_m = std::max(epx, epy);
    r.speed_mps = num("speed");
    if (const double depth = num("depth"); depth >= 0.0) r.depth_m = depth;
    const double track = num("track");
    if (!std::isnan(track)) r.track_rad = math::deg_to_rad(track);
    r.time = text("time");
  } else if (cls == "ATT") {
    r.kind = GpsdReport::Kind::Att;
    const double h = num("heading");
    if (!std::isnan(h)) r.heading_rad = math::deg_to_rad(h);
    const double rot = num("rot");  // degrees per minute, like NMEA ROT
    if (!std::isnan(rot)) r.rot_rps = math::deg_to_rad(rot) / 60.0;
    r.time = text("time");
  } else if (cls == "SKY") {
    r.kind = GpsdReport::Kind::Sky;
    const double used = num("uSat");
    if (!std::isnan(used)) {
      r.satellites_used = static_cast<int>(used);
    } else if (j.contains("satellites") && j["satellites"].is_array()) {
      int n = 0;
      for (const auto& s : j["satellites"])
        if (s.is_object() && s.value("used", false)) ++n;
      r.satellites_used = n;
    }
  } else if (cls == "AIS") {
    r.kind = GpsdReport::Kind::Ais;
    const double type = num("type"), mmsi = num("mmsi");
    r.ais_type = std::isnan(type) ? 0 : static_cast<int>(type);
    r.mmsi = std::isnan(mmsi) || mmsi < 1 || mmsi > 999999999 ? 0u : static_cast<std::uint32_t>(mmsi);
    const bool scaled = j.value("scaled", false);
    constexpr double kKnot = 1852.0 / 3600.0;
    const int t = r.ais_type;
    if (t == 1 || t == 2 || t == 3 || t == 18 || t == 19 || t == 27) {
      // Raw units: 1/10000 minute (type 27: 1/10 minute), 0.1 kn (27: 1 kn), 0.1° (27: 1°).
      const double pos_div = scaled ? 1.0 : t == 27 ? 600.0 : 600000.0;
      const double speed_div = scaled || t == 27 ? 1.0 : 10.0;
      const double course_div = scaled || t == 27 ? 1.0 : 10.0;
      const double lat = num("lat") / pos_div, lon = num("lon") / pos_div;
      r.has_position = std::isfinite(lat) && std::isfinite(lon) && std::abs(lat) <= 90.0 && std::abs(lon) <= 180.0;
      if (r.has_position) r.lat_rad = math::deg_to_rad(lat), r.lon_rad = math::deg_to_rad(lon);
      const double speed = num("speed") / speed_div, course = num("course") / course_div;
      const double speed_na = t == 27 ? 63.0 : 102.3;
      if (std::isfinite(speed) && speed >= 0 && speed < speed_na - 1e-6) r.speed_mps = speed * kKnot;
      if (std::isfinite(course) && course >= 0 && course < 360.0) r.course_rad = math::deg_to_rad(course);
    }
    r.shipname = text("shipname");
    const double bow = num("to_bow"), stern = num("to_stern");
    if (std::isfinite(bow) && std::isfinite(stern) && bow + stern > 0) r.length_m = bow + stern;
  } else if (cls == "VERSION") {
    r.kind = GpsdReport::Kind::Version;
    r.message = text("release");
  } else if (cls == "DEVICES") {
    r.kind = GpsdReport::Kind::Devices;
  } else if (cls == "WATCH") {
    r.kind = GpsdReport::Kind::Watch;
  } else if (cls == "ERROR") {
    r.kind = GpsdReport::Kind::Error;
    r.message = text("message");
  } else {
    // PPS, TOFF, GST, ... : valid gpsd output this driver does not use.
    r.kind = GpsdReport::Kind::None;
  }
  return r;
}

}  // namespace gannet::drivers
