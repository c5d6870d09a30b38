#pragma once
// Base of the navigation-filter system tasks: sensor samples and thruster commands are pushed
// in by the loop as they arrive (any order across sensors, each sensor in time order), queued
// without allocation, and processed in measurement-time order at the next update().

#include "gannet/math/signals.hpp"
#include "gannet/math/static_ring.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// A system task that turns sensor samples into a NavState.
/// push() may be called in any task state; samples pushed while not Running are discarded
/// at the next start(). Each queue holds kInputCapacity samples; push returns false (and the
/// sample is lost, counted in input_overruns()) when a queue is full.
class NavigationFilter : public SystemTask {
 public:
  static constexpr std::size_t kInputCapacity = 64;

  bool push(const math::GpsFix& s) noexcept { return count(gps_.push(s)); }
  bool push(const math::HeadingSample& s) noexcept { return count(heading_.push(s)); }
  bool push(const math::ImuSample& s) noexcept { return count(imu_.push(s)); }
  bool push(const math::DopplerSample& s) noexcept { return count(doppler_.push(s)); }
  bool push(const math::ThrusterCommand& s) noexcept { return count(thrust_.push(s)); }

  /// Latest estimate (valid == false until the filter has initialised).
  const math::NavState& nav_state() const noexcept { return nav_; }
  std::uint64_t input_overruns() const noexcept { return overruns_; }

 protected:
  NavigationFilter() = default;
  math::NavState nav_;

 private:
  virtual void on_gps(const math::GpsFix&) noexcept {}
  virtual void on_heading(const math::HeadingSample&) noexcept {}
  virtual void on_imu(const math::ImuSample&) noexcept {}
  virtual void on_doppler(const math::DopplerSample&) noexcept {}
  virtual void on_thrust(const math::ThrusterCommand&) noexcept {}
  /// Called after the queued samples: bring the estimate to `now` and refresh nav_.
  virtual void on_advance(math::Time now) noexcept = 0;
  virtual void on_start(math::Time now) noexcept = 0;

  void do_start(math::Time now) noexcept final;
  void do_update(math::Time now, math::Duration dt) noexcept final;
  bool count(bool ok) noexcept {
    if (!ok) ++overruns_;
    return ok;
  }

  math::StaticRing<math::GpsFix, kInputCapacity> gps_;
  math::StaticRing<math::HeadingSample, kInputCapacity> heading_;
  math::StaticRing<math::ImuSample, kInputCapacity> imu_;
  math::StaticRing<math::DopplerSample, kInputCapacity> doppler_;
  math::StaticRing<math::ThrusterCommand, kInputCapacity> thrust_;
  std::uint64_t overruns_ = 0;
};

}  // namespace gannet::tasks
