#pragma once
// Energy: a battery and the electrical power of propulsion. One model, shared by the onboard
// battery supervisor (tasks/battery_monitor.hpp) and the plan checker's energy estimate, so
// that what the checker promises is what the supervisor measures against.
//
// Thruster power from actuator-disc (momentum) theory: a propeller of disc area A giving thrust
// T at advance speed Va accelerates the water through its disc by the induced velocity
//   v_i = −Va/2 + sqrt(Va²/4 + T / (2ρA)),
// and the ideal power it gives the water is T (Va + v_i) (Va = 0: the bollard case,
// T^{3/2} / sqrt(2ρA)). The electrical power drawn is that over an overall efficiency η
// (motor, controller and the propeller's losses against the ideal disc):
//   P = T (Va + v_i) / η.
// The hotel load (computers, sensors, radios) is drawn whatever the thrusters do.

#include "gannet/math/maneuvering_model.hpp"

namespace gannet::math {

inline constexpr double kSeaWaterDensity_kgpm3 = 1025.0;
inline constexpr double kJoulesPerWattHour = 3600.0;

/// A vehicle's battery and propulsion efficiency (the vehicle file's "battery").
struct BatterySpec {
  double capacity_j = 0.0;           ///< usable energy when full; 0: no battery modelled
  double hotel_w = 0.0;              ///< electrical load besides the thrusters
  double reserve_fraction = 0.1;     ///< of the capacity, never planned to be spent
  double propeller_diameter_m = 0.3;
  double efficiency = 0.5;           ///< electrical power → ideal actuator-disc power
  [[nodiscard]] bool present() const noexcept { return capacity_j > 0.0; }
  [[nodiscard]] double reserve_j() const noexcept { return reserve_fraction * capacity_j; }
};

/// Electrical power of one thruster giving `thrust_n` (either sign; astern counts as at rest)
/// while the hull moves ahead through the water at `surge_mps`.
[[nodiscard]] double thruster_power_w(const BatterySpec& b, double thrust_n, double surge_mps) noexcept;

/// Electrical power (both thrusters and the hotel load) holding surge speed `surge_mps`
/// through the water on a straight line: each thruster gives half the hull's surge damping.
[[nodiscard]] double cruise_power_w(const BatterySpec& b, const HullCoefficients& h, double surge_mps) noexcept;

/// Going `distance_m` over ground with a current whose component along the way is
/// `current_along_mps` (+: helping) and across it `current_across_mps`, at the speed through
/// the water, up to `max_speed_mps`, that needs the least energy. Holding the line across the
/// current takes a crab angle: at speed u through the water the speed made good is
/// along + sqrt(u² − across²). Minimises cruise_power(u) · distance / made_good(u).
struct TransitEstimate {
  double energy_j = 0.0;   ///< +inf when the vehicle cannot make way against the current
  double speed_mps = 0.0;  ///< through the water
  double time_s = 0.0;
};
/// The same at one speed `speed_mps` through the water.
[[nodiscard]] TransitEstimate transit_at(const BatterySpec& b, const HullCoefficients& h, double speed_mps,
                                         double distance_m, double current_along_mps = 0.0,
                                         double current_across_mps = 0.0) noexcept;
[[nodiscard]] TransitEstimate cheapest_transit(const BatterySpec& b, const HullCoefficients& h, double max_speed_mps,
                                               double distance_m, double current_along_mps = 0.0,
                                               double current_across_mps = 0.0) noexcept;

/// The way home the battery keeps energy for (the supervisor and the plan checker alike): at
/// `return_speed_mps` (capped at `max_speed_mps`) when it is > 0, else the cheapest transit.
[[nodiscard]] TransitEstimate way_home(const BatterySpec& b, const HullCoefficients& h, double max_speed_mps,
                                       double return_speed_mps, double distance_m, double current_along_mps = 0.0,
                                       double current_across_mps = 0.0) noexcept;

}  // namespace gannet::math
