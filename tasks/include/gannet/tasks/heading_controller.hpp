#pragma once
// Heading controller of a differential-thrust craft.

#include <array>

#include "gannet/math/maneuvering_model.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// System task "control.heading": a heading loop gain-scheduled on surge speed, designed by
/// LQR on the vehicle's own sway–yaw model with its thrusters' lag and command rate, plus a
/// rate-limited reference model and the model's steady-turn feedforward.
///
/// Design (configure time, tasks/dlqr.hpp; see docs/validation.md "Heading loop at speed"): at each of
/// kScheduleSize surge speeds u from 0 to the model's top speed (full thrust, steady surge) the
/// linearised model of REFERENCE.md §2.1 at (u, v = 0, r = 0),
///   v̇ = −(dv/m22) v − (m11 u/m22) r,  ṙ = ((m11 − m22) u/m33) v − (dr/m33) r + N/m33,
/// is augmented with ψ̇ = r, the integral of the heading error, the thrusters' first-order lag
/// Ṅ = (N_c − N)/τ and the command itself, whose rate Ṅ_c is the design input. It is
/// discretised (zero-order hold) at the task period and solved with Bryson's weights: each
/// state divided by its acceptable excursion (`heading_error_scale_rad`, `yaw_rate_scale_rps`,
/// `sway_scale_mps`, the integral as the heading scale over `integral_time_s`, the command as
/// the full yaw moment) and the input by the moment rate the thrusters allow (max_rate · B;
/// with no declared rate, full moment per thruster time constant). The output is therefore
/// the integral of a bounded rate: it never steps, and it is within the vehicle file's rate.
///
/// A reference model turns the setpoint into ψ_r: it moves at the command's yaw-rate
/// feedforward plus reference_bandwidth × wrap(ψ_d − ψ_r), limited to ±min(the nominal limit
/// (`low_speed_turn_rate_rps` at rest, down to `max_turn_rate_rps` at `low_speed_mps`), the
/// sustainable turn rate at u), and starts from the measured heading (bumpless). The
/// sustainable rate is the fastest steady turn whose moment (yaw damping less the Munk moment
/// of the turn's steady sway) is at most `turn_moment_fraction` of the full yaw moment: a hull
/// with m22 > m11 is directionally unstable at speed and needs a counter-moment to hold a turn,
/// which grows like u²; beyond the moment available, the hull cannot stop the turn.
/// The controller tracks (v_ss(r_r), r_r, ψ_r, N_ff) with N_ff that steady moment.
/// |N| ≤ max yaw moment; the integrator holds while the output is saturated in the direction
/// of the error or |e| ≥ integral_zone_rad, and its moment is at most integral_limit_nm.
///
/// Inputs (call before update): set_nav() (heading, yaw rate, water-relative surge and sway)
/// and set_command(); output: wrench().yaw_nm. Commands other than Setpoint, or an invalid
/// NavState, give N = 0 and reset the loop's states. update() is noexcept and allocation-free.
class HeadingController final : public SystemTask {
 public:
  HeadingController(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept;

  std::string_view name() const noexcept override { return "control.heading"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  void set_command(const GuidanceCommand& cmd) noexcept { cmd_ = cmd; }
  /// Output of the last update: yaw moment (surge_n is always 0).
  const WrenchCommand& wrench() const noexcept { return out_; }
  /// True if the last output was held at the yaw-moment limit.
  bool saturated() const noexcept { return saturated_; }
  /// The reference heading of the last update.
  double reference_heading_rad() const noexcept { return ref_heading_; }

  /// State-feedback gains at surge speed u: Ṅ_c = −(k_sway ṽ + k_yaw_rate r̃ + k_heading ẽ +
  /// k_integral ∫ẽ + k_moment Ñ + k_command Ñ_c), ẽ = ψ − ψ_r, units N·m/s per state unit.
  struct Gains {
    double k_sway = 0.0;
    double k_yaw_rate = 0.0;
    double k_heading = 0.0;
    double k_integral = 0.0;
    double k_moment = 0.0;
    double k_command = 0.0;
  };
  /// Gains at surge speed u (interpolated in the schedule; exposed for tests).
  Gains gains_at(double surge_mps) const noexcept;
  /// The reference's turn-rate limit at surge speed u, rad/s (the nominal limit bounded by the
  /// sustainable rate).
  double max_turn_rate_at(double surge_mps) const noexcept;
  /// The nominal limit at surge speed u: `low_speed_turn_rate_rps` at rest, linearly to
  /// `max_turn_rate_rps` at `low_speed_mps` and above.
  double nominal_turn_rate(double surge_mps) const noexcept;
  /// Closed-loop spectral radius of the design at schedule point i (< 1: stable; for tests).
  double design_spectral_radius(std::size_t i) const noexcept { return schedule_[i].spectral_radius; }
  /// Speed of schedule point i, m/s.
  double schedule_speed_mps(std::size_t i) const noexcept { return static_cast<double>(i) * speed_step_; }
  double max_yaw_moment_nm() const noexcept { return max_yaw_nm_; }
  /// The moment rate of the design's input weight and output limit, N·m/s.
  double max_moment_rate_nmps() const noexcept { return max_rate_nmps_; }

  static constexpr std::size_t kScheduleSize = 41;

 private:
  struct Point {
    Gains gains;
    double max_turn_rate_rps = 0.0;
    double spectral_radius = 0.0;
  };

  void do_configure(const ParamSet& p) override;
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  void reset_loop() noexcept;
  Point design_at(double surge_mps, double period_s) const noexcept;
  double steady_sway_mps(double surge_mps, double yaw_rate_rps) const noexcept;
  double steady_turn_moment_nm(double surge_mps, double yaw_rate_rps) const noexcept;
  double steady_turn_moment_nm(double surge_mps, double yaw_rate_rps, double sway_mps) const noexcept;
  std::uint32_t do_state_version() const noexcept override { return 3; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  double heading_scale_ = 0.1;
  double rate_scale_ = 0.02;
  double sway_scale_ = 0.2;
  double turn_fraction_ = 0.5;
  double ti_s_ = 30.0;
  double max_rate_ = 0.15;
  double low_rate_ = 0.3;
  double low_speed_ = 0.5;
  double ref_bw_ = 0.25;
  double int_limit_nm_ = 100.0;
  double zone_rad_ = 0.1;
  double max_yaw_nm_ = 0.0;
  double max_rate_nmps_ = 0.0;
  bool rate_limited_ = false;  // the vehicle declares a command rate: the output keeps it
  double speed_step_ = 0.1;
  std::array<Point, kScheduleSize> schedule_{};

  math::NavState nav_{};
  GuidanceCommand cmd_{};
  WrenchCommand out_{};
  double ref_heading_ = 0.0;
  bool ref_valid_ = false;
  int turn_dir_ = 0;  // the way a large reference turn has begun (+1 starboard, −1 port, 0 none)
  double integral_ = 0.0;   // ∫(ψ − ψ_r) dt, rad·s
  double command_nm_ = 0.0;  // N_c, the output
  double moment_nm_ = 0.0;   // N, the thrusters' lagged response to N_c (the design's model)
  bool saturated_ = false;
};

}  // namespace gannet::tasks
