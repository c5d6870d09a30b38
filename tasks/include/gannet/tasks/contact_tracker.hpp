#pragma once
// The vehicle's picture of other vessels: one constant-velocity track per contact, fed by AIS
// (gpsd), the API (a mothership's own GNSS, a shore radar) or the simulator's scripted vessels.

#include <array>
#include <cstdint>
#include <limits>
#include <string_view>

#include "gannet/math/signals.hpp"
#include "gannet/math/static_ring.hpp"
#include "gannet/math/types.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// A contact's name, fixed size (AIS names are at most 20 characters); NUL-terminated.
using ContactName = std::array<char, 24>;

/// Copies `text` into a ContactName (truncated, trailing blanks and AIS '@' padding removed).
ContactName contact_name(std::string_view text) noexcept;

/// One report about a vessel, in the local NED frame. A dynamic report (AIS 1/2/3, 18/19, the
/// API, the simulator) has a position; a static one (AIS 5, 24) has only a name and/or
/// dimensions. Course and speed are over the ground; NaN when not available (AIS 360°,
/// 102.3 kn). `id` is the MMSI, or a number the source assigns (never 0).
struct ContactReport {
  std::uint32_t id = 0;
  math::Time stamp{};
  bool has_position = false;
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  double cog_rad = std::numeric_limits<double>::quiet_NaN();
  double sog_mps = std::numeric_limits<double>::quiet_NaN();
  ContactName name{};  ///< empty: unchanged
  double length_m = std::numeric_limits<double>::quiet_NaN();  ///< NaN: unchanged
};

/// One tracked vessel: the filter's estimate at the tracker's last update, and the closest
/// point of approach to the own ship (both moving at their current velocities over the ground).
struct ContactTrack {
  std::uint32_t id = 0;
  ContactName name{};
  double length_m = std::numeric_limits<double>::quiet_NaN();
  bool has_state = false;  ///< a position has been reported (a static report alone: false)
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  math::Vec2 vel_ned_mps = math::Vec2::Zero();
  math::Mat4 covariance = math::Mat4::Identity();  ///< of [n, e, vn, ve]
  math::Time last_report{};  ///< stamp of the last position report
  std::uint32_t reports = 0;
  /// Centre-to-centre distance at the closest point of approach, m; from now on (a contact
  /// already past its CPA has cpa_m = its range and tcpa_s < 0, the time since it).
  double cpa_m = std::numeric_limits<double>::infinity();
  double tcpa_s = 0.0;
  double range_m = std::numeric_limits<double>::infinity();
  [[nodiscard]] double cog_rad() const noexcept;
  [[nodiscard]] double sog_mps() const noexcept { return vel_ned_mps.norm(); }
};

/// System task "track.contacts": a track per vessel (up to kMaxContacts), each a 4-state
/// constant-velocity Kalman filter x = [n, e, vn, ve] (discrete white-noise acceleration,
/// q²[T³/3, T²/2; T²/2, T] per axis) updated with the reported position (σ position_sigma_m)
/// and the velocity from COG/SOG (σ speed_sigma_mps along the course, sog·course_sigma_rad
/// across it), position only when COG/SOG are unknown. A track with no position report for
/// stale_timeout_s is dropped. CPA/TCPA to the own ship (set_own) are computed every update.
///
/// push() queues a report (up to kQueue between updates; more are counted in dropped());
/// update(now) applies them in order, predicts every track to now and drops the stale ones.
/// Reports older than a track's last one are ignored (counted in rejected()). When every slot
/// is taken, a new vessel replaces the track reported longest ago.
/// push(), update() and the accessors are noexcept and allocation-free after configure().
class ContactTracker final : public SystemTask {
 public:
  static constexpr std::size_t kMaxContacts = 32;
  static constexpr std::size_t kQueue = 64;

  std::string_view name() const noexcept override { return "track.contacts"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();
  TaskTiming timing() const noexcept override { return {std::chrono::milliseconds(100), std::chrono::microseconds(50)}; }

  bool push(const ContactReport& r) noexcept;
  /// The own ship's navigation (position and velocity over the ground) for CPA/TCPA.
  void set_own(const math::NavState& nav) noexcept { own_ = nav; }

  /// The track slots; a slot is in use when `used(i)`.
  [[nodiscard]] const std::array<ContactTrack, kMaxContacts>& tracks() const noexcept { return tracks_; }
  [[nodiscard]] bool used(std::size_t i) const noexcept { return used_[i]; }
  /// Tracks in use with a state.
  [[nodiscard]] std::size_t count() const noexcept;
  /// The track of vessel `id`, or null.
  [[nodiscard]] const ContactTrack* find(std::uint32_t id) const noexcept;
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }
  [[nodiscard]] double stale_timeout_s() const noexcept { return stale_s_; }
  /// The time every track's state is at (the last update).
  [[nodiscard]] math::Time time() const noexcept { return time_; }

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  std::size_t slot_for(std::uint32_t id, math::Time now) noexcept;
  void predict(ContactTrack& t, double dt_s) const noexcept;
  void apply(ContactTrack& t, const ContactReport& r) noexcept;
  void closest_approach(ContactTrack& t) const noexcept;
  /// Every track (its filter's state and covariance, name, length, last report) and the
  /// counters; the queue of reports not yet applied is not kept.
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  double sigma_pos_ = 10.0;
  double sigma_cog_ = 0.05;
  double sigma_sog_ = 0.2;
  double q_ = 0.05;
  double stale_s_ = 120.0;
  math::NavState own_{};
  math::StaticRing<ContactReport, kQueue> queue_;
  std::array<ContactTrack, kMaxContacts> tracks_{};
  std::array<bool, kMaxContacts> used_{};
  std::array<math::Time, kMaxContacts> track_time_{};  ///< time each track's state is at
  std::uint64_t dropped_ = 0, rejected_ = 0;
  math::Time time_{};
};

/// CPA of two vessels moving straight: relative position `d` (other − own) and velocity `w`.
/// tcpa_s < 0 when the closest point is behind (then cpa_m is the current range).
void closest_point_of_approach(const math::Vec2& d, const math::Vec2& w, double& cpa_m, double& tcpa_s) noexcept;

}  // namespace gannet::tasks
