#include "gannet/drivers/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

#include "driver_io_impl.hpp"
#include "queued_can_bus.hpp"

namespace gannet::drivers {

static_assert(sizeof(can_frame) == kSocketCanFrameSize);

void socketcan_pack(const CanFrame& f, std::span<std::uint8_t, kSocketCanFrameSize> out) noexcept {
  can_frame k{};
  k.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
  if (f.remote) k.can_id |= CAN_RTR_FLAG;
  k.can_dlc = f.dlc > 8 ? 8 : f.dlc;
  if (!f.remote) std::memcpy(k.data, f.data.data(), k.can_dlc);
  std::memcpy(out.data(), &k, sizeof k);
}

SocketCanKind socketcan_unpack(std::span<const std::uint8_t, kSocketCanFrameSize> in, CanFrame& f,
                               std::uint32_t& error_class, CanBusState& state) noexcept {
  can_frame k{};
  std::memcpy(&k, in.data(), sizeof k);
  if (k.can_id & CAN_ERR_FLAG) {
    error_class = k.can_id & CAN_ERR_MASK;
    state = CanBusState::Active;
    if (error_class & CAN_ERR_BUSOFF) {
      state = CanBusState::BusOff;
    } else if (error_class & CAN_ERR_CRTL) {
      const std::uint8_t c = k.data[1];
      if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
        state = CanBusState::ErrorPassive;
      } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
        state = CanBusState::ErrorWarning;
      }
    }
    return SocketCanKind::Error;
  }
  if (k.can_dlc > 8) return SocketCanKind::Invalid;
  CanFrame out;
  out.extended = (k.can_id & CAN_EFF_FLAG) != 0;
  out.remote = (k.can_id & CAN_RTR_FLAG) != 0;
  out.id = out.extended ? (k.can_id & CAN_EFF_MASK) : (k.can_id & CAN_SFF_MASK);
  out.dlc = k.can_dlc;
  if (!out.remote) std::memcpy(out.data.data(), k.data, k.can_dlc);
  f = out;
  return SocketCanKind::Data;
}

std::vector<std::array<std::uint32_t, 2>> socketcan_filters(std::span<const CanFilter> filters) {
  std::vector<std::array<std::uint32_t, 2>> out;
  for (const CanFilter& flt : filters) {
    const std::uint32_t id_mask = flt.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    std::uint32_t id = flt.id & flt.mask & id_mask;
    if (flt.extended) id |= CAN_EFF_FLAG;
    // Matching CAN_EFF_FLAG keeps standard and extended ids apart; RTR is not in the mask, so
    // remote frames pass like data frames.
    out.push_back({id, (flt.mask & id_mask) | CAN_EFF_FLAG});
  }
  return out;
}

std::uint32_t socketcan_error_mask() noexcept {
  return CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED | CAN_ERR_PROT | CAN_ERR_TX_TIMEOUT;
}

namespace {

namespace asio = boost::asio;

class SocketCanCore final : public CanCore {
 public:
  SocketCanCore(DriverIo& io, std::string ifname)
      : io_(io), ifname_(std::move(ifname)), stream_(io.impl().context), timer_(io.impl().context) {}

  void begin() { asio::post(stream_.get_executor(), [self = shared()] { self->open(); }); }
  void shutdown() noexcept override {
    closing_ = true;
    asio::post(stream_.get_executor(), [self = shared()] {
      boost::system::error_code ignored;
      self->timer_.cancel();
      self->stream_.close(ignored);
    });
  }
  void on_filters_changed(const std::vector<CanFilter>& filters) override {
    auto copy = filters;
    asio::post(stream_.get_executor(), [self = shared(), copy] {
      self->filters_ = copy;
      self->apply_filters();
    });
  }

 private:
  std::shared_ptr<SocketCanCore> shared() {
    return std::static_pointer_cast<SocketCanCore>(shared_from_this());
  }

  void open() {
    if (closing_) return;
    const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) return fail(std::string("socket(PF_CAN): ") + std::strerror(errno));
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, ifname_.c_str(), IFNAMSIZ - 1);
    if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
      const int e = errno;
      ::close(fd);
      return fail("interface " + ifname_ + ": " + std::strerror(e));
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
      const int e = errno;
      ::close(fd);
      return fail("bind " + ifname_ + ": " + std::strerror(e));
    }
    const can_err_mask_t err_mask = socketcan_error_mask();
    ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask);
    const int on = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on);
    boost::system::error_code ec;
    stream_.assign(fd, ec);
    if (ec) return fail("assign: " + ec.message());
    apply_filters();
    backoff_.reset();
    set_state(CanBusState::Active, io_.now());
    report({CanEventKind::Opened, CanBusState::Active, 0, io_.now()});
    wait_read();
    flush();
  }

  void apply_filters() {
    if (!stream_.is_open()) return;
    const auto pairs = socketcan_filters(filters_);
    std::vector<can_filter> k(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i) k[i] = {pairs[i][0], pairs[i][1]};
    ::setsockopt(stream_.native_handle(), SOL_CAN_RAW, CAN_RAW_FILTER, k.empty() ? nullptr : k.data(),
                 static_cast<socklen_t>(k.size() * sizeof(can_filter)));
  }

  void wait_read() {
    stream_.async_wait(asio::posix::stream_descriptor::wait_read, [self = shared()](auto ec) {
      if (ec) return self->fail("wait: " + ec.message());
      self->drain();
      self->wait_read();
    });
  }

  void drain() {
    for (;;) {
      std::array<std::uint8_t, kSocketCanFrameSize> buf{};
      iovec iov{buf.data(), buf.size()};
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval))];
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof control;
      const ssize_t n = ::recvmsg(stream_.native_handle(), &msg, MSG_DONTWAIT);
      if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK) fail(std::string("recvmsg: ") + std::strerror(errno));
        return;
      }
      if (static_cast<std::size_t>(n) != kSocketCanFrameSize) continue;  // CAN FD frames: ignored
      math::Time stamp = io_.now();
      for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP) {
          timeval tv{};
          std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
          // Kernel stamps are CLOCK_REALTIME: carry the frame's age over to mission time.
          timeval now{};
          ::gettimeofday(&now, nullptr);
          const auto age = std::chrono::seconds(now.tv_sec - tv.tv_sec) +
                           std::chrono::microseconds(now.tv_usec - tv.tv_usec);
          if (age >= std::chrono::microseconds(0)) stamp -= std::chrono::duration_cast<math::Duration>(age);
        }
      }
      CanFrame f;
      std::uint32_t error_class = 0;
      CanBusState st = state();
      switch (socketcan_unpack(buf, f, error_class, st)) {
        case SocketCanKind::Data:
          f.stamp = stamp;
          deliver(f);
          break;
        case SocketCanKind::Error:
          count_error_frame();
          report({CanEventKind::ErrorFrame, st, error_class, stamp});
          if (error_class & CAN_ERR_RESTARTED) st = CanBusState::Active;
          set_state(st, stamp);
          break;
        case SocketCanKind::Invalid: count_garbage(); break;
      }
    }
  }

  void wake_tx() noexcept override {
    if (!write_pending_.exchange(true))
      asio::post(stream_.get_executor(), [self = shared()] { self->flush(); });
  }

  void flush() {
    write_pending_ = false;
    if (!stream_.is_open()) return;
    CanFrame f;
    while (next_tx(f)) {
      std::array<std::uint8_t, kSocketCanFrameSize> buf{};
      socketcan_pack(f, buf);
      const ssize_t n = ::write(stream_.native_handle(), buf.data(), buf.size());
      if (n == static_cast<ssize_t>(buf.size())) {
        count_tx();
      } else {
        // ENOBUFS: the interface queue is full (bus-off or nobody acknowledging); drop.
        count_tx_dropped();
        if (n < 0 && errno != ENOBUFS && errno != EAGAIN) return fail(std::string("write: ") + std::strerror(errno));
      }
    }
  }

  void fail(const std::string& what) {
    set_error(what);
    boost::system::error_code ignored;
    stream_.close(ignored);
    const bool was_up = state() != CanBusState::Down;
    set_state(CanBusState::Down, io_.now());
    if (was_up) report({CanEventKind::Closed, CanBusState::Down, 0, io_.now()});
    if (closing_) return;
    count_reconnect();
    timer_.expires_after(backoff_.next());
    timer_.async_wait([self = shared()](auto ec) {
      if (!ec) self->open();
    });
  }

  DriverIo& io_;
  std::string ifname_;
  asio::posix::stream_descriptor stream_;
  asio::steady_timer timer_;
  Backoff backoff_;
  std::vector<CanFilter> filters_;
  std::atomic<bool> write_pending_{false};
  std::atomic<bool> closing_{false};
};

}  // namespace

std::unique_ptr<CanBus> open_socketcan_bus(const std::string& uri, const std::string& ifname, DriverIo& io) {
  auto core = std::make_shared<SocketCanCore>(io, ifname);
  core->begin();
  return std::make_unique<CoreCanBus>(uri, core);
}

}  // namespace gannet::drivers
