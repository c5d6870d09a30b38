#pragma once
// The EKF of REFERENCE.md §2.2 (with water-current states, nav_ekf.hpp) as a system task:
// GPS + Doppler + compass + IMU + thruster commands in, NavState out (position, heading,
// water and ground velocity, current), health and events for the scheduler.

#include <optional>

#include "gannet/tasks/current_intensity_estimator.hpp"
#include "gannet/tasks/nav_ekf.hpp"
#include "gannet/tasks/navigation_filter.hpp"

namespace gannet::tasks {

/// System task "nav.ekf". Initialises from the first GPS fix and compass sample (velocities
/// zero, wide covariance). Health: Degraded "ekf.position_uncertain" while the position
/// σ exceeds max_position_sigma_m (e.g. a GPS outage), Degraded "ekf.gps_rejected" while the
/// gate keeps rejecting fixes; after gps_reacquire_after consecutive rejections the position is
/// reset to the GPS (the jump was real) and the event code is "ekf.gps_reacquired". With
/// output_smoothing_s > 0 the published position takes up the filter's corrections over that
/// time constant (publish_position). With adaptive_current_noise the current's random-walk
/// intensity is estimated from the filter's own current estimate between
/// q_current_floor_m2_per_s3 and q_current_m2_per_s3 (current_intensity_estimator.hpp); it is
/// not checkpointed: a start or a restore begins again at the ceiling.
class EkfNavigationTask final : public NavigationFilter {
 public:
  EkfNavigationTask(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters);

  std::string_view name() const noexcept override { return "nav.ekf"; }
  const ParamSchema& schema() const noexcept override;
  static const ParamSchema& static_schema();

  /// The filter core (valid after configure()).
  const NavEkf& filter() const noexcept { return *ekf_; }
  std::uint64_t gps_rejections() const noexcept { return gps_rejections_; }
  std::uint64_t gps_reacquisitions() const noexcept { return gps_reacquisitions_; }
  /// The current's random-walk intensity in use, (m/s)²/s.
  double current_intensity() const noexcept { return ekf_->current_intensity(); }

 private:
  void do_configure(const ParamSet& p) override;
  void on_start(math::Time now) noexcept override;
  void on_gps(const math::GpsFix& s) noexcept override;
  void on_heading(const math::HeadingSample& s) noexcept override;
  void on_imu(const math::ImuSample& s) noexcept override;
  void on_doppler(const math::DopplerSample& s) noexcept override;
  void on_thrust(const math::ThrusterCommand& s) noexcept override;
  void on_advance(math::Time now) noexcept override;
  // Version 2: the smoothed output position.
  std::uint32_t do_state_version() const noexcept override { return 2; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;
  void try_initialise() noexcept;
  void publish_position(const math::Vec2& filter_pos) noexcept;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  std::optional<NavEkf> ekf_;
  double max_position_sigma_m_ = 10.0;
  std::int64_t reacquire_after_ = 20;
  bool have_fix_ = false;
  bool have_heading_ = false;
  math::GpsFix first_fix_{};
  math::HeadingSample first_heading_{};
  math::ThrusterCommand last_command_{};
  std::int64_t consecutive_rejections_ = 0;
  int heading_rejections_ = 0;
  static constexpr int kHeadingReacquireAfter = 10;  ///< consecutive rejected headings
  std::uint64_t gps_rejections_ = 0;
  std::uint64_t gps_reacquisitions_ = 0;
  double smoothing_s_ = 0.0;  ///< output_smoothing_s
  bool adaptive_current_ = true;
  CurrentIntensityEstimator current_intensity_;
  static constexpr double kSnapDistance_m = 5.0;
  bool out_valid_ = false;
  math::Time out_stamp_{};
  math::Vec2 out_pos_ = math::Vec2::Zero();
};

}  // namespace gannet::tasks
