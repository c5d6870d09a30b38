#pragma once
// A task's dynamic state as numbers (TaskSnapshot) and the two sides that write and read it:
// SystemTask::snapshot()/restore() and the filters the tasks own (NavEkf, the complementary
// and fading filters) use them, so that a run restored after a crash continues its filters,
// integrators, guidance stages and latches where they were.

#include <cmath>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "gannet/math/time.hpp"
#include "gannet/math/types.hpp"

namespace gannet::tasks {

/// A running task's dynamic state (filter state and covariance, integrators, a guidance
/// stage, latches) as a flat list of numbers, for a checkpoint: what a process restarted after
/// a crash feeds back through SystemTask::restore() so the task continues where it was.
/// Parameters are not in it (configure() sets them again). Integers are stored exactly (they
/// stay below 2^53), booleans as 0/1, times as nanoseconds of the loop's clock, NaN as NaN
/// (a JSON encoding must carry it, e.g. as null).
struct TaskSnapshot {
  std::uint32_t version = 0;  ///< the task's state layout; 0: stateless (no values)
  std::vector<double> values;
  friend bool operator==(const TaskSnapshot&, const TaskSnapshot&) = default;
};

/// Why restore() refused a snapshot (the task is then unchanged).
enum class RestoreResult : std::uint8_t {
  Ok,
  NotRunning,    ///< restore only a started task
  WrongVersion,  ///< the snapshot is of another layout (another build, or another task)
  WrongSize,     ///< too few or too many values for its layout
  BadValue,      ///< a value out of its range (a negative variance, a stage that does not exist)
};
/// "ok", "task.not_running", "task.state_version", "task.state_size", "task.state_value".
std::string_view restore_result_name(RestoreResult r) noexcept;

/// Appends a task's state to a TaskSnapshot (the do_snapshot hook's side). Allocates.
class StateWriter {
 public:
  explicit StateWriter(std::vector<double>& out) noexcept : out_(out) {}
  void put(double v) { out_.push_back(v); }
  void put(bool v) { out_.push_back(v ? 1.0 : 0.0); }
  void put(int v) { out_.push_back(static_cast<double>(v)); }
  void put(std::int64_t v) { out_.push_back(static_cast<double>(v)); }
  void put(std::uint64_t v) { out_.push_back(static_cast<double>(v)); }
  void put(std::uint32_t v) { out_.push_back(static_cast<double>(v)); }
  void put(math::Time t) { out_.push_back(static_cast<double>(t.time_since_epoch().count())); }
  template <class Derived>
  void put_matrix(const Derived& m) {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) out_.push_back(m(r, c));
  }

 private:
  std::vector<double>& out_;
};

/// Reads a TaskSnapshot's values back in the order they were written (the do_restore hook's
/// side). Bounded: reading past the end sets failed() and yields zeros, so a hook reads
/// everything into locals, then checks ok() and only then assigns. noexcept, no allocation.
class StateReader {
 public:
  explicit StateReader(std::span<const double> in) noexcept : in_(in) {}
  double real() noexcept { return pos_ < in_.size() ? in_[pos_++] : (failed_ = true, 0.0); }
  bool flag() noexcept {
    const double v = real();
    if (v != 0.0 && v != 1.0) bad_ = true;
    return v == 1.0;
  }
  /// An integer in [lo, hi]; anything else marks the snapshot bad.
  std::int64_t integer(std::int64_t lo, std::int64_t hi) noexcept {
    const double v = real();
    if (!(v >= static_cast<double>(lo) && v <= static_cast<double>(hi)) || v != static_cast<double>(static_cast<std::int64_t>(v))) {
      bad_ = true;
      return lo;
    }
    return static_cast<std::int64_t>(v);
  }
  /// A time written by put(Time); Time::max() and Time::min() (a "never" some tasks keep)
  /// come back as themselves.
  math::Time time() noexcept {
    const double v = real();
    constexpr double kEdge = 9.2e18;  // |Time::max()| is 9.22e18 ns
    if (std::isnan(v)) bad_ = true;
    if (bad_ || failed_) return math::Time{};
    if (v >= kEdge) return math::Time::max();
    if (v <= -kEdge) return math::Time::min();
    return math::Time{math::Duration{static_cast<math::Duration::rep>(v)}};
  }
  template <class Derived>
  void matrix(Eigen::MatrixBase<Derived>& m) noexcept {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) m(r, c) = real();
  }
  /// Marks the snapshot bad (a hook's own range check).
  void reject() noexcept { bad_ = true; }
  /// Every value read, none missing, none out of range.
  [[nodiscard]] bool ok() const noexcept { return !failed_ && !bad_ && pos_ == in_.size(); }
  [[nodiscard]] RestoreResult result() const noexcept {
    if (failed_ || pos_ != in_.size()) return RestoreResult::WrongSize;
    return bad_ ? RestoreResult::BadValue : RestoreResult::Ok;
  }

 private:
  std::span<const double> in_;
  std::size_t pos_ = 0;
  bool failed_ = false, bad_ = false;
};

}  // namespace gannet::tasks
