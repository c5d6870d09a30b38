#pragma once
// Lock-free hand-over between a driver's I/O thread and the control loop (STYLE.md, "The
// real-time loop"): a bounded single-producer single-consumer queue for samples that must all
// be processed, and a latest-value mailbox for states where only the newest matters.
// Both are wait-free, noexcept and never allocate.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace gannet::drivers {

/// Bounded SPSC FIFO of N - 1 elements (N a power of two). push() on a full queue refuses the
/// new element and counts an overrun: the consumer fell behind, and the oldest samples are the
/// ones the filters still need in order. Exactly one producer thread and one consumer thread.
template <class T, std::size_t N>
class SpscQueue {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "N must be a power of two");

 public:
  bool push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t next = (head + 1) & (N - 1);
    if (next == tail_.load(std::memory_order_acquire)) {
      overruns_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    buf_[head] = value;
    head_.store(next, std::memory_order_release);
    return true;
  }
  bool pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = buf_[tail];
    tail_.store((tail + 1) & (N - 1), std::memory_order_release);
    return true;
  }
  bool empty() const noexcept {
    return tail_.load(std::memory_order_acquire) == head_.load(std::memory_order_acquire);
  }
  std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }
  static constexpr std::size_t capacity() noexcept { return N - 1; }

 private:
  std::array<T, N> buf_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::atomic<std::uint64_t> overruns_{0};
};

/// Latest-value mailbox (triple buffer): one writer, one reader; the reader always gets the
/// newest complete value and never waits for the writer.
template <class T>
class LatestValue {
 public:
  void write(const T& value) noexcept {
    slots_[back_] = value;
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh),
                                               std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }
  /// Copies the newest value into `out` if one was written since the last read; false otherwise.
  bool read(T& out) noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    out = slots_[front_];
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;    // writer's slot
  std::uint8_t front_ = 1;   // reader's slot
  std::atomic<std::uint8_t> middle_{2};
};

}  // namespace gannet::drivers
