#pragma once
// Counts global operator new calls, to prove a real-time path allocates nothing (the technique
// of Eigen's nomalloc test). Linking gannet_test_support replaces the global operator new and
// delete of the test executable with counting versions that forward to malloc/free.
//
//   gannet::test::AllocationCounter counter;   // starts counting at zero
//   filter.update(now, dt);
//   EXPECT_EQ(counter.count(), 0u);
//
// Counting is per thread (gtest's own threads do not disturb it).

#include <cstdint>

namespace gannet::test {

/// Number of operator new calls made by this thread since it started.
std::uint64_t allocations_on_this_thread() noexcept;

/// Scoped counter: allocations made by this thread since construction.
class AllocationCounter {
 public:
  AllocationCounter() noexcept : start_(allocations_on_this_thread()) {}
  std::uint64_t count() const noexcept { return allocations_on_this_thread() - start_; }
  void reset() noexcept { start_ = allocations_on_this_thread(); }

 private:
  std::uint64_t start_;
};

}  // namespace gannet::test
