#include "gannet/math/energy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gannet::math {

double thruster_power_w(const BatterySpec& b, double thrust_n, double surge_mps) noexcept {
  const double t = std::abs(thrust_n);
  if (!(t > 0.0) || !(b.efficiency > 0.0) || !(b.propeller_diameter_m > 0.0)) return 0.0;
  const double area = 0.25 * 3.14159265358979323846 * b.propeller_diameter_m * b.propeller_diameter_m;
  const double va = thrust_n > 0.0 ? std::max(0.0, surge_mps) : 0.0;
  const double induced = -0.5 * va + std::sqrt(0.25 * va * va + t / (2.0 * kSeaWaterDensity_kgpm3 * area));
  return t * (va + induced) / b.efficiency;
}

double cruise_power_w(const BatterySpec& b, const HullCoefficients& h, double surge_mps) noexcept {
  const double u = std::max(0.0, surge_mps);
  const double drag = axis_damping(h.du, h.du2, h.du3, u);
  return b.hotel_w + 2.0 * thruster_power_w(b, 0.5 * drag, u);
}

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
/// Below this speed made good the way counts as impossible.
constexpr double kMinMadeGood_mps = 0.05;
}  // namespace

TransitEstimate transit_at(const BatterySpec& b, const HullCoefficients& h, double speed_mps, double distance_m,
                           double current_along_mps, double current_across_mps) noexcept {
  const double d = std::max(0.0, distance_m);
  if (d == 0.0) return {0.0, speed_mps, 0.0};
  const double across = std::abs(current_across_mps);
  const double made_good = current_along_mps + std::sqrt(std::max(0.0, speed_mps * speed_mps - across * across));
  if (!(speed_mps >= across) || made_good < kMinMadeGood_mps) return {kInf, speed_mps, kInf};
  const double t = d / made_good;
  return {cruise_power_w(b, h, speed_mps) * t, speed_mps, t};
}

TransitEstimate cheapest_transit(const BatterySpec& b, const HullCoefficients& h, double max_speed_mps,
                                 double distance_m, double current_along_mps, double current_across_mps) noexcept {
  if (!(distance_m > 0.0)) return {0.0, 0.0, 0.0};
  TransitEstimate best{kInf, 0.0, kInf};
  // Energy per metre is unimodal in u (the hotel load favours speed, drag slowness): a scan of
  // 64 speeds from the least that holds the line across the current to the top speed.
  constexpr int kSpeeds = 64;
  const double lo = std::max(0.05, std::abs(current_across_mps)), hi = max_speed_mps;
  if (!(hi > lo)) return best;
  for (int k = 0; k <= kSpeeds; ++k) {
    const TransitEstimate e =
        transit_at(b, h, lo + (hi - lo) * k / kSpeeds, distance_m, current_along_mps, current_across_mps);
    if (e.energy_j < best.energy_j) best = e;
  }
  return best;
}

TransitEstimate way_home(const BatterySpec& b, const HullCoefficients& h, double max_speed_mps, double return_speed_mps,
                         double distance_m, double current_along_mps, double current_across_mps) noexcept {
  return return_speed_mps > 0.0
             ? transit_at(b, h, std::min(return_speed_mps, max_speed_mps), distance_m, current_along_mps, current_across_mps)
             : cheapest_transit(b, h, max_speed_mps, distance_m, current_along_mps, current_across_mps);
}

}  // namespace gannet::math
