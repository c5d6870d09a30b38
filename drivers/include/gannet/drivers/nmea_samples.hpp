#pragma once
// Turns decoded NMEA sentences into the typed signals the filters consume (math/signals.hpp),
// projected on the mission's local NED plane about the plan origin (math/geodesy.hpp).
//
//   GGA (quality > 0), RMC (status A, mode not N), GLL (status A, mode not N) or GNS (a
//   constellation's mode not N)          -> GpsFix, one per receiver epoch (the UTC time):
//                                           the second of a GGA/RMC/GLL/GNS set is not repeated;
//                                           sigma_m = max(GST σlat, σlon) if a GST
//                                           at most 1.5 s older was seen
//   HDT                                  -> HeadingSample (yaw rate from a ROT within 1 s,
//                                           else yaw_rate_valid = false)
//   HDG (only while no HDT is seen)      -> HeadingSample, magnetic + deviation + variation
//   VBW with water speed valid           -> DopplerSample (longitudinal, transverse)
//   PGANIMU (all fields present)         -> ImuSample
//   DBT or DPT with a depth              -> DepthSample (DPT with the transducer offset)
// Stamps are the arrival time given by the caller (a receiver's latency is the filters'
// business). Pure and allocation-free.

#include <optional>

#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/math/geodesy.hpp"
#include "gannet/math/signals.hpp"

namespace gannet::drivers {

struct NmeaSamples {
  std::optional<math::GpsFix> gps;
  std::optional<math::HeadingSample> heading;
  std::optional<math::DopplerSample> doppler;
  std::optional<math::ImuSample> imu;
  std::optional<math::DepthSample> depth;
  double lat_rad = 0.0;  ///< of `gps`, for display
  double lon_rad = 0.0;
};

class NmeaSampleAssembler {
 public:
  explicit NmeaSampleAssembler(const math::LocalTangentPlane& plane) noexcept : plane_(plane) {}
  NmeaSamples on_sentence(const NmeaSentence& s, math::Time received) noexcept;

 private:
  math::LocalTangentPlane plane_;
  std::optional<NmeaTimeOfDay> last_fix_utc_;
  std::optional<NmeaGst> gst_;
  std::optional<NmeaRot> rot_;
  math::Time rot_time_{};
  bool have_hdt_ = false;
};

}  // namespace gannet::drivers
