#include "gannet/drivers/nmea_samples.hpp"

#include <cmath>

#include "gannet/math/angles.hpp"

namespace gannet::drivers {

NmeaSamples NmeaSampleAssembler::on_sentence(const NmeaSentence& s, math::Time received) noexcept {
  NmeaSamples out;
  auto fix = [&](const std::optional<NmeaTimeOfDay>& utc, double lat, double lon) {
    if (std::isnan(lat) || std::isnan(lon)) return;
    if (utc && last_fix_utc_ && *utc == *last_fix_utc_) return;  // same epoch as the last fix
    last_fix_utc_ = utc;
    math::GpsFix f;
    f.stamp = received;
    f.pos_ned_m = plane_.to_ned_horizontal(lat, lon);
    // Most receivers send GST after GGA, so the latest GST is usually the previous epoch's:
    // close enough for a 1-σ figure if it is at most 1.5 s older.
    if (gst_ && utc && gst_->utc && std::chrono::abs(*utc - *gst_->utc) <= std::chrono::milliseconds(1500) &&
        !std::isnan(gst_->sigma_lat_m) && !std::isnan(gst_->sigma_lon_m))
      f.sigma_m = std::max(gst_->sigma_lat_m, gst_->sigma_lon_m);
    out.gps = f;
    out.lat_rad = lat;
    out.lon_rad = lon;
  };
  if (const auto* g = std::get_if<NmeaGga>(&s.data)) {
    if (g->quality > 0) fix(g->utc, g->lat_rad, g->lon_rad);
  } else if (const auto* r = std::get_if<NmeaRmc>(&s.data)) {
    if (r->status_valid && r->mode != 'N') fix(r->utc, r->lat_rad, r->lon_rad);
  } else if (const auto* gll = std::get_if<NmeaGll>(&s.data)) {
    if (gll->status_valid && gll->mode != 'N') fix(gll->utc, gll->lat_rad, gll->lon_rad);
  } else if (const auto* gns = std::get_if<NmeaGns>(&s.data)) {
    if (gns->has_fix()) fix(gns->utc, gns->lat_rad, gns->lon_rad);
  } else if (const auto* dbt = std::get_if<NmeaDbt>(&s.data)) {
    if (!std::isnan(dbt->depth_m)) out.depth = math::DepthSample{.stamp = received, .depth_m = dbt->depth_m};
  } else if (const auto* dpt = std::get_if<NmeaDpt>(&s.data)) {
    if (!std::isnan(dpt->depth_m))
      out.depth = math::DepthSample{.stamp = received, .depth_m = dpt->depth_m, .offset_m = dpt->offset_m};
  } else if (const auto* gst = std::get_if<NmeaGst>(&s.data)) {
    gst_ = *gst;
  } else if (const auto* rot = std::get_if<NmeaRot>(&s.data)) {
    if (rot->valid && !std::isnan(rot->rate_rps)) {
      rot_ = *rot;
      rot_time_ = received;
    }
  } else if (const auto* hdt = std::get_if<NmeaHdt>(&s.data)) {
    if (!std::isnan(hdt->heading_rad)) {
      have_hdt_ = true;
      math::HeadingSample h;
      h.stamp = received;
      h.heading_rad = hdt->heading_rad;
      h.yaw_rate_valid = rot_ && received - rot_time_ <= std::chrono::seconds(1);
      h.yaw_rate_rps = h.yaw_rate_valid ? rot_->rate_rps : 0.0;
      out.heading = h;
    }
  } else if (const auto* hdg = std::get_if<NmeaHdg>(&s.data)) {
    if (!have_hdt_ && !std::isnan(hdg->heading_magnetic_rad)) {
      math::HeadingSample h;
      h.stamp = received;
      h.heading_rad = math::wrap_two_pi(hdg->heading_magnetic_rad +
                                        (std::isnan(hdg->deviation_rad) ? 0.0 : hdg->deviation_rad) +
                                        (std::isnan(hdg->variation_rad) ? 0.0 : hdg->variation_rad));
      h.yaw_rate_valid = false;
      out.heading = h;
    }
  } else if (const auto* m = std::get_if<NmeaImu>(&s.data)) {
    if (!std::isnan(m->yaw_rate_rps) && !std::isnan(m->accel_forward_mps2) && !std::isnan(m->accel_starboard_mps2)) {
      math::ImuSample i;
      i.stamp = received;
      i.yaw_rate_rps = m->yaw_rate_rps;
      i.accel_body_mps2 = math::Vec2(m->accel_forward_mps2, m->accel_starboard_mps2);
      out.imu = i;
    }
  } else if (const auto* v = std::get_if<NmeaVbw>(&s.data)) {
    if (v->water_valid && !std::isnan(v->water_long_mps) && !std::isnan(v->water_trans_mps)) {
      math::DopplerSample d;
      d.stamp = received;
      d.vel_water_body_mps = math::Vec2(v->water_long_mps, v->water_trans_mps);
      out.doppler = d;
    }
  }
  return out;
}

}  // namespace gannet::drivers
