#include "gannet/drivers/can_bus.hpp"

#include <algorithm>
#include <map>
#include <mutex>

#include "gannet/drivers/device_uri.hpp"
#include "gannet/drivers/slcan.hpp"
#include "queued_can_bus.hpp"

namespace gannet::drivers {

// Defined in socketcan.cpp and slcan.cpp.
std::unique_ptr<CanBus> open_socketcan_bus(const std::string& uri, const std::string& ifname, DriverIo& io);
std::unique_ptr<CanBus> open_slcan_path(const std::string& uri, const std::string& path,
                                        std::uint32_t bitrate, DriverIo& io);

std::string_view can_bus_state_name(CanBusState s) noexcept {
  switch (s) {
    case CanBusState::Down: return "down";
    case CanBusState::Active: return "active";
    case CanBusState::ErrorWarning: return "error_warning";
    case CanBusState::ErrorPassive: return "error_passive";
    case CanBusState::BusOff: return "bus_off";
  }
  return "?";
}

namespace {

class LoopbackCore;

/// The in-process buses, by name. Delivery runs on the sender's thread under the registry
/// mutex, so each endpoint's RX queue has one producer at a time. Frames keep the sender's stamp.
struct LoopbackRegistry {
  std::mutex mutex;
  std::map<std::string, std::vector<LoopbackCore*>, std::less<>> buses;
  static LoopbackRegistry& get() {
    static LoopbackRegistry r;
    return r;
  }
};

class LoopbackCore final : public CanCore {
 public:
  explicit LoopbackCore(std::string name) : name_(std::move(name)) {
    auto& r = LoopbackRegistry::get();
    std::lock_guard lock(r.mutex);
    r.buses[name_].push_back(this);
    set_state(CanBusState::Active, math::Time{});
  }
  ~LoopbackCore() override { shutdown(); }
  void shutdown() noexcept override {
    auto& r = LoopbackRegistry::get();
    std::lock_guard lock(r.mutex);
    auto& v = r.buses[name_];
    v.erase(std::remove(v.begin(), v.end(), this), v.end());
  }
  bool send(const CanFrame& f) noexcept override {
    auto& r = LoopbackRegistry::get();
    std::lock_guard lock(r.mutex);
    const auto it = r.buses.find(name_);
    if (it == r.buses.end()) return false;
    for (LoopbackCore* e : it->second)
      if (e != this) e->deliver(f);
    count_tx();
    return true;
  }

 private:
  std::string name_;
};

}  // namespace

std::unique_ptr<CanBus> open_loopback_bus(std::string_view name, DriverIo* /*io*/) {
  return std::make_unique<CoreCanBus>("loopback://" + std::string(name),
                                      std::make_shared<LoopbackCore>(std::string(name)));
}

std::unique_ptr<CanBus> open_can_bus(std::string_view uri, DriverIo& io, std::error_code& ec) {
  ec.clear();
  const auto u = parse_device_uri(uri);
  if (!u) {
    ec = std::make_error_code(std::errc::invalid_argument);
    return nullptr;
  }
  if (u->scheme == "loopback" && !u->authority.empty() && u->path.empty())
    return open_loopback_bus(u->authority, &io);
  if (u->scheme == "socketcan" && !u->authority.empty() && u->path.empty() && u->query.empty())
    return open_socketcan_bus(std::string(uri), u->authority, io);
  if (u->scheme == "slcan" && u->authority.empty() && !u->path.empty()) {
    const auto bitrate = u->query_uint("bitrate", 500000);
    if (!bitrate || !slcan_bitrate_code(static_cast<std::uint32_t>(*bitrate))) {
      ec = std::make_error_code(std::errc::invalid_argument);
      return nullptr;
    }
    return open_slcan_path(std::string(uri), u->path, static_cast<std::uint32_t>(*bitrate), io);
  }
  ec = std::make_error_code(std::errc::invalid_argument);
  return nullptr;
}

}  // namespace gannet::drivers
