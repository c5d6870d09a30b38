#pragma once
// A fixed-capacity FIFO with no heap allocation: sensor delay lines, task input queues,
// event queues and innovation windows on the real-time path.

#include <array>
#include <cstddef>

namespace gannet::math {

/// FIFO of at most N elements stored inline. Every operation is O(1), noexcept, and never
/// allocates. `push` on a full ring refuses the new element and returns false (the caller
/// decides whether that is an overrun to report); `push_overwrite` drops the oldest instead.
template <class T, std::size_t N>
class StaticRing {
  static_assert(N > 0);

 public:
  bool push(const T& value) noexcept {
    if (size_ == N) return false;
    data_[(head_ + size_) % N] = value;
    ++size_;
    return true;
  }
  void push_overwrite(const T& value) noexcept {
    if (size_ == N) pop();
    push(value);
  }
  /// Removes the oldest element; no effect when empty.
  void pop() noexcept {
    if (size_ == 0) return;
    head_ = (head_ + 1) % N;
    --size_;
  }
  /// Oldest element. Precondition: !empty().
  const T& front() const noexcept { return data_[head_]; }
  /// i-th oldest element. Precondition: i < size().
  const T& operator[](std::size_t i) const noexcept { return data_[(head_ + i) % N]; }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  bool full() const noexcept { return size_ == N; }
  static constexpr std::size_t capacity() noexcept { return N; }
  void clear() noexcept { head_ = size_ = 0; }

 private:
  std::array<T, N> data_{};
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace gannet::math
