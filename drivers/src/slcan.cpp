#include "gannet/drivers/slcan.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>

#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>

#include "driver_io_impl.hpp"
#include "queued_can_bus.hpp"

namespace gannet::drivers {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";

int hex_digit(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

bool hex_field(const char* p, std::size_t n, std::uint32_t& out) noexcept {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int d = hex_digit(p[i]);
    if (d < 0) return false;
    v = (v << 4) | static_cast<std::uint32_t>(d);
  }
  out = v;
  return true;
}

}  // namespace

std::size_t slcan_encode(const CanFrame& f, std::span<char, kSlcanMaxLine> out) noexcept {
  if (!f.valid()) return 0;
  std::size_t n = 0;
  out[n++] = f.remote ? (f.extended ? 'R' : 'r') : (f.extended ? 'T' : 't');
  const int id_digits = f.extended ? 8 : 3;
  for (int i = id_digits - 1; i >= 0; --i) out[n++] = kHex[(f.id >> (4 * i)) & 0xF];
  out[n++] = static_cast<char>('0' + f.dlc);
  if (!f.remote) {
    for (std::size_t i = 0; i < f.dlc; ++i) {
      out[n++] = kHex[f.data[i] >> 4];
      out[n++] = kHex[f.data[i] & 0xF];
    }
  }
  out[n++] = '\r';
  return n;
}

std::optional<char> slcan_bitrate_code(std::uint32_t bitrate) noexcept {
  switch (bitrate) {
    case 10000: return '0';
    case 20000: return '1';
    case 50000: return '2';
    case 100000: return '3';
    case 125000: return '4';
    case 250000: return '5';
    case 500000: return '6';
    case 800000: return '7';
    case 1000000: return '8';
    default: return std::nullopt;
  }
}

SlcanDecoder::Result SlcanDecoder::feed(char c) noexcept {
  if (c == '\a') {  // BEL: the adapter refused the previous command
    len_ = 0;
    overlong_ = false;
    return Result::Error;
  }
  if (c == '\r' || c == '\n') {
    const Result r = finish();
    len_ = 0;
    overlong_ = false;
    return r;
  }
  if (len_ == kMaxLine) {
    overlong_ = true;
    return Result::Pending;
  }
  line_[len_++] = c;
  return Result::Pending;
}

SlcanDecoder::Result SlcanDecoder::finish() noexcept {
  if (overlong_) return Result::Garbage;
  if (len_ == 0) return Result::Ack;  // bare '\r' = OK (or the LF of a CR LF pair)
  const char cmd = line_[0];
  if ((cmd == 'z' || cmd == 'Z') && len_ == 1) return Result::Ack;
  const bool ext = cmd == 'T' || cmd == 'R';
  const bool remote = cmd == 'r' || cmd == 'R';
  if (cmd != 't' && cmd != 'T' && cmd != 'r' && cmd != 'R') {
    // The other side's setup commands ("S6", "O", "C", "V", "M00000000", ...) or noise.
    const bool command = std::string_view("SsOCLVvNFWMmZUQXE").find(cmd) != std::string_view::npos &&
                         len_ <= 9;
    return command ? Result::Command : Result::Garbage;
  }
  const std::size_t id_digits = ext ? 8 : 3;
  if (len_ < 1 + id_digits + 1) return Result::Garbage;
  std::uint32_t id = 0;
  if (!hex_field(&line_[1], id_digits, id)) return Result::Garbage;
  if (id > (ext ? 0x1FFFFFFFu : 0x7FFu)) return Result::Garbage;
  const char l = line_[1 + id_digits];
  if (l < '0' || l > '8') return Result::Garbage;
  const auto dlc = static_cast<std::uint8_t>(l - '0');
  const std::size_t data_start = 2 + id_digits;
  const std::size_t data_len = remote ? 0 : 2u * dlc;
  const std::size_t rest = len_ - data_start;
  if (rest != data_len && rest != data_len + 4) return Result::Garbage;
  CanFrame f;
  f.id = id;
  f.extended = ext;
  f.remote = remote;
  f.dlc = dlc;
  for (std::size_t i = 0; i < data_len / 2; ++i) {
    std::uint32_t b = 0;
    if (!hex_field(&line_[data_start + 2 * i], 2, b)) return Result::Garbage;
    f.data[i] = static_cast<std::uint8_t>(b);
  }
  timestamp_.reset();
  if (rest == data_len + 4) {
    std::uint32_t ts = 0;
    if (!hex_field(&line_[data_start + data_len], 4, ts)) return Result::Garbage;
    timestamp_ = static_cast<std::uint16_t>(ts);
  }
  frame_ = f;
  return Result::Frame;
}

namespace {

namespace asio = boost::asio;

/// slcan over a serial device (or an adopted descriptor), on the DriverIo thread.
class SlcanCore final : public CanCore {
 public:
  SlcanCore(DriverIo& io, std::string path, int fd, std::uint32_t bitrate)
      : io_(io), path_(std::move(path)), adopted_fd_(fd), bitrate_(bitrate),
        stream_(io.impl().context), timer_(io.impl().context) {}

  void begin() {
    asio::post(stream_.get_executor(), [self = shared()] { self->open(); });
  }
  void shutdown() noexcept override {
    closing_ = true;
    asio::post(stream_.get_executor(), [self = shared()] {
      boost::system::error_code ignored;
      self->timer_.cancel();
      self->stream_.close(ignored);
    });
  }

 private:
  std::shared_ptr<SlcanCore> shared() { return std::static_pointer_cast<SlcanCore>(shared_from_this()); }

  void open() {
    if (closing_) return;
    int fd = -1;
    if (adopted_fd_ >= 0) {
      fd = adopted_fd_;
      adopted_fd_ = -2;  // adopted once; cannot be reopened
    } else if (adopted_fd_ == -2) {
      set_error("descriptor closed; cannot reopen");
      return;
    } else {
      fd = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
      if (fd < 0) return fail(std::string("open ") + path_ + ": " + std::strerror(errno));
    }
    termios tio{};
    if (::tcgetattr(fd, &tio) == 0) {  // a tty: raw 8N1 (USB CDC adapters ignore the speed)
      ::cfmakeraw(&tio);
      ::cfsetspeed(&tio, B115200);
      tio.c_cflag |= CLOCAL | CREAD;
      ::tcsetattr(fd, TCSANOW, &tio);
    }
    boost::system::error_code ec;
    stream_.assign(fd, ec);
    if (ec) return fail("assign: " + ec.message());
    const char code = *slcan_bitrate_code(bitrate_);
    setup_ = std::string("C\rS") + code + "\rO\r";
    asio::async_write(stream_, asio::buffer(setup_), [self = shared()](auto wec, std::size_t) {
      if (wec) return self->fail("setup: " + wec.message());
      self->backoff_.reset();
      self->set_state(CanBusState::Active, self->io_.now());
      self->report({CanEventKind::Opened, CanBusState::Active, 0, self->io_.now()});
      self->read();
      self->flush();
    });
  }

  void read() {
    stream_.async_read_some(asio::buffer(rbuf_), [self = shared()](auto ec, std::size_t n) {
      if (ec) return self->fail("read: " + ec.message());
      const math::Time now = self->io_.now();
      for (std::size_t i = 0; i < n; ++i) {
        switch (self->decoder_.feed(self->rbuf_[i])) {
          case SlcanDecoder::Result::Frame: {
            CanFrame f = self->decoder_.frame();
            f.stamp = now;
            self->deliver(f);
            break;
          }
          case SlcanDecoder::Result::Error: self->count_error_frame(); break;
          case SlcanDecoder::Result::Garbage: self->count_garbage(); break;
          default: break;
        }
      }
      self->read();
    });
  }

  void wake_tx() noexcept override {
    if (!write_pending_.exchange(true))
      asio::post(stream_.get_executor(), [self = shared()] { self->flush(); });
  }

  void flush() {
    if (writing_ || state() == CanBusState::Down) {
      write_pending_ = false;
      return;
    }
    write_pending_ = false;
    wbuf_.clear();
    CanFrame f;
    std::size_t frames = 0;
    std::array<char, kSlcanMaxLine> line{};
    while (frames < 64 && next_tx(f)) {
      wbuf_.append(line.data(), slcan_encode(f, line));
      ++frames;
    }
    if (frames == 0) return;
    writing_ = true;
    asio::async_write(stream_, asio::buffer(wbuf_), [self = shared(), frames](auto ec, std::size_t) {
      self->writing_ = false;
      if (ec) return self->fail("write: " + ec.message());
      for (std::size_t i = 0; i < frames; ++i) self->count_tx();
      self->flush();
    });
  }

  void fail(const std::string& what) {
    set_error(what);
    boost::system::error_code ignored;
    stream_.close(ignored);
    writing_ = false;
    const bool was_up = state() != CanBusState::Down;
    set_state(CanBusState::Down, io_.now());
    if (was_up) report({CanEventKind::Closed, CanBusState::Down, 0, io_.now()});
    if (closing_ || adopted_fd_ == -2) return;
    count_reconnect();
    timer_.expires_after(backoff_.next());
    timer_.async_wait([self = shared()](auto ec) {
      if (!ec) self->open();
    });
  }

  DriverIo& io_;
  std::string path_;
  int adopted_fd_;
  std::uint32_t bitrate_;
  asio::posix::stream_descriptor stream_;
  asio::steady_timer timer_;
  Backoff backoff_;
  SlcanDecoder decoder_;
  std::array<char, 512> rbuf_{};
  std::string wbuf_;
  std::string setup_;
  bool writing_ = false;
  std::atomic<bool> write_pending_{false};
  std::atomic<bool> closing_{false};
};

}  // namespace

std::unique_ptr<CanBus> open_slcan_path(const std::string& uri, const std::string& path,
                                        std::uint32_t bitrate, DriverIo& io) {
  auto core = std::make_shared<SlcanCore>(io, path, -1, bitrate);
  core->begin();
  return std::make_unique<CoreCanBus>(uri, core);
}

std::unique_ptr<CanBus> open_slcan_fd(int fd, std::uint32_t bitrate, DriverIo& io) {
  if (!slcan_bitrate_code(bitrate)) bitrate = 500000;
  auto core = std::make_shared<SlcanCore>(io, std::string(), fd, bitrate);
  core->begin();
  return std::make_unique<CoreCanBus>("slcan://fd/" + std::to_string(fd), core);
}

}  // namespace gannet::drivers
