#pragma once
// Private: the queues, filters and counters shared by the CAN backends (CanCore), and the thin
// CanBus that owns one through a shared_ptr so that pending Asio handlers, which hold their own
// reference, never outlive what they touch. The owner thread calls send/receive; the I/O side
// calls deliver()/next_tx()/report(). Filters and last_error are guarded by a mutex that the
// owner never takes on the send/receive path.

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "gannet/drivers/can_bus.hpp"
#include "gannet/drivers/mailbox.hpp"

namespace gannet::drivers {

class CanCore : public std::enable_shared_from_this<CanCore> {
 public:
  virtual ~CanCore() = default;

  /// Owner thread: queue for the I/O side and wake it. Loopback overrides to deliver directly.
  virtual bool send(const CanFrame& f) noexcept {
    if (!enqueue_tx(f)) return false;
    wake_tx();
    return true;
  }
  /// Owner thread, from ~CanBus: close the device; pending handlers finish on the I/O thread.
  virtual void shutdown() noexcept {}
  virtual void on_filters_changed(const std::vector<CanFilter>& /*filters*/) {}

  bool receive(CanFrame& out) noexcept { return rx_.pop(out); }
  bool poll_event(CanEvent& out) noexcept { return events_.pop(out); }
  void set_filters(std::span<const CanFilter> filters) {
    std::lock_guard lock(mutex_);
    filters_.assign(filters.begin(), filters.end());
    on_filters_changed(filters_);
  }
  CanBusStatus status() const {
    CanBusStatus s;
    s.state = state();
    s.rx_frames = rx_frames_.load();
    s.tx_frames = tx_frames_.load();
    s.rx_dropped = rx_dropped_.load();
    s.tx_dropped = tx_dropped_.load();
    s.error_frames = error_frames_.load();
    s.garbage = garbage_.load();
    s.reconnects = reconnects_.load();
    std::lock_guard lock(mutex_);
    s.last_error = last_error_;
    return s;
  }

  /// I/O side: a frame came in; filtered (software filters), then queued for the owner.
  void deliver(const CanFrame& f) noexcept {
    {
      std::lock_guard lock(mutex_);
      if (!filters_.empty()) {
        bool pass = false;
        for (const auto& flt : filters_) pass = pass || flt.matches(f);
        if (!pass) {
          rx_dropped_.fetch_add(1, std::memory_order_relaxed);
          return;
        }
      }
    }
    if (!rx_.push(f)) {
      rx_dropped_.fetch_add(1, std::memory_order_relaxed);
      report({CanEventKind::RxOverrun, state(), 0, f.stamp});
      return;
    }
    rx_frames_.fetch_add(1, std::memory_order_relaxed);
  }
  bool next_tx(CanFrame& f) noexcept { return tx_.pop(f); }
  void report(const CanEvent& e) noexcept { (void)events_.push(e); }
  void set_state(CanBusState s, math::Time now) noexcept {
    if (state_.exchange(s) != s) report({CanEventKind::StateChanged, s, 0, now});
  }
  CanBusState state() const noexcept { return state_.load(); }
  void set_error(std::string text) {
    std::lock_guard lock(mutex_);
    last_error_ = std::move(text);
  }
  void count_tx() noexcept { tx_frames_.fetch_add(1, std::memory_order_relaxed); }
  void count_tx_dropped() noexcept { tx_dropped_.fetch_add(1, std::memory_order_relaxed); }
  void count_error_frame() noexcept { error_frames_.fetch_add(1, std::memory_order_relaxed); }
  void count_garbage() noexcept { garbage_.fetch_add(1, std::memory_order_relaxed); }
  void count_reconnect() noexcept { reconnects_.fetch_add(1, std::memory_order_relaxed); }

 protected:
  bool enqueue_tx(const CanFrame& f) noexcept {
    const CanBusState s = state();
    if (s == CanBusState::Down || s == CanBusState::BusOff || !tx_.push(f)) {
      count_tx_dropped();
      return false;
    }
    return true;
  }
  /// Owner thread: frames were queued; the backend schedules its writer.
  virtual void wake_tx() noexcept {}

 private:
  SpscQueue<CanFrame, CanBus::kQueueSize> rx_;
  SpscQueue<CanFrame, CanBus::kQueueSize> tx_;
  SpscQueue<CanEvent, 64> events_;
  mutable std::mutex mutex_;
  std::vector<CanFilter> filters_;
  std::string last_error_;
  std::atomic<CanBusState> state_{CanBusState::Down};
  std::atomic<std::uint64_t> rx_frames_{0}, tx_frames_{0}, rx_dropped_{0}, tx_dropped_{0},
      error_frames_{0}, garbage_{0}, reconnects_{0};
};

class CoreCanBus final : public CanBus {
 public:
  CoreCanBus(std::string uri, std::shared_ptr<CanCore> core)
      : CanBus(std::move(uri)), core_(std::move(core)) {}
  ~CoreCanBus() override { core_->shutdown(); }

 private:
  bool do_send(const CanFrame& f) noexcept override { return core_->send(f); }
  bool do_receive(CanFrame& out) noexcept override { return core_->receive(out); }
  bool do_poll_event(CanEvent& out) noexcept override { return core_->poll_event(out); }
  void do_set_filters(std::span<const CanFilter> filters) override { core_->set_filters(filters); }
  CanBusStatus do_status() const override { return core_->status(); }

  std::shared_ptr<CanCore> core_;
};

}  // namespace gannet::drivers
