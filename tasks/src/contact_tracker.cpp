#include "gannet/tasks/contact_tracker.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace gannet::tasks {

ContactName contact_name(std::string_view text) noexcept {
  ContactName out{};
  std::size_t n = std::min(text.size(), out.size() - 1);
  // AIS pads names with '@' (sixbit 0) and blanks.
  while (n > 0 && (text[n - 1] == ' ' || text[n - 1] == '@')) --n;
  for (std::size_t i = 0; i < n; ++i) out[i] = text[i];
  return out;
}

double ContactTrack::cog_rad() const noexcept { return std::atan2(vel_ned_mps.y(), vel_ned_mps.x()); }

void closest_point_of_approach(const math::Vec2& d, const math::Vec2& w, double& cpa_m, double& tcpa_s) noexcept {
  const double w2 = w.squaredNorm();
  tcpa_s = w2 > 1e-9 ? -d.dot(w) / w2 : 0.0;
  cpa_m = (d + std::max(0.0, tcpa_s) * w).norm();
}

const ParamSchema& ContactTracker::static_schema() {
  static const ParamSchema schema{
      {"position_sigma_m", ParamType::Real, "m", 10.0, 0.1, 1e4, "1-sigma of a reported position (AIS: the vessel's GNSS)"},
      {"course_sigma_rad", ParamType::Real, "rad", 0.05, 1e-4, 3.2, "1-sigma of a reported course over ground"},
      {"speed_sigma_mps", ParamType::Real, "m/s", 0.2, 1e-3, 50.0, "1-sigma of a reported speed over ground"},
      {"process_intensity", ParamType::Real, "m/s^1.5", 0.05, 1e-5, 100.0, "q of the constant-velocity model (a ship's manoeuvres)"},
      {"stale_timeout_s", ParamType::Real, "s", 120.0, 1.0, 86400.0, "a track with no position report for this long is dropped"},
  };
  return schema;
}

void ContactTracker::do_configure(const ParamSet& p) {
  sigma_pos_ = param_real(p, "position_sigma_m", sigma_pos_);
  sigma_cog_ = param_real(p, "course_sigma_rad", sigma_cog_);
  sigma_sog_ = param_real(p, "speed_sigma_mps", sigma_sog_);
  q_ = param_real(p, "process_intensity", q_);
  stale_s_ = param_real(p, "stale_timeout_s", stale_s_);
}

void ContactTracker::do_start(math::Time now) noexcept {
  time_ = now;
  queue_.clear();
  used_.fill(false);
  dropped_ = rejected_ = 0;
}

bool ContactTracker::push(const ContactReport& r) noexcept {
  if (r.id == 0 || !queue_.push(r)) {
    ++dropped_;
    return false;
  }
  return true;
}

std::size_t ContactTracker::count() const noexcept {
  std::size_t n = 0;
  for (std::size_t i = 0; i < kMaxContacts; ++i) n += used_[i] && tracks_[i].has_state ? 1u : 0u;
  return n;
}

const ContactTrack* ContactTracker::find(std::uint32_t id) const noexcept {
  for (std::size_t i = 0; i < kMaxContacts; ++i)
    if (used_[i] && tracks_[i].id == id) return &tracks_[i];
  return nullptr;
}

std::size_t ContactTracker::slot_for(std::uint32_t id, math::Time now) noexcept {
  std::size_t free = kMaxContacts, oldest = 0;
  for (std::size_t i = 0; i < kMaxContacts; ++i) {
    if (used_[i] && tracks_[i].id == id) return i;
    if (!used_[i] && free == kMaxContacts) free = i;
    if (used_[i] && tracks_[i].last_report < tracks_[oldest].last_report) oldest = i;
  }
  const std::size_t i = free != kMaxContacts ? free : oldest;
  if (free == kMaxContacts) ++dropped_;
  tracks_[i] = ContactTrack{};
  tracks_[i].id = id;
  tracks_[i].last_report = now;
  track_time_[i] = now;
  used_[i] = true;
  return i;
}

void ContactTracker::predict(ContactTrack& t, double dt) const noexcept {
  if (dt == 0.0 || !t.has_state) return;
  t.pos_ned_m += dt * t.vel_ned_mps;
  math::Mat4 f = math::Mat4::Identity();
  f(0, 2) = f(1, 3) = dt;
  const double a = std::abs(dt), q2 = q_ * q_;
  math::Mat4 q = math::Mat4::Zero();
  for (int i = 0; i < 2; ++i) {
    q(i, i) = q2 * a * a * a / 3.0;
    q(i, i + 2) = q(i + 2, i) = q2 * a * a / 2.0;
    q(i + 2, i + 2) = q2 * a;
  }
  t.covariance = f * t.covariance * f.transpose() + q;
}

void ContactTracker::apply(ContactTrack& t, const ContactReport& r) noexcept {
  if (r.name[0] != '\0') t.name = r.name;
  if (std::isfinite(r.length_m)) t.length_m = r.length_m;
  if (!r.has_position) return;
  const bool has_velocity = std::isfinite(r.cog_rad) && std::isfinite(r.sog_mps);
  math::Vec2 v = math::Vec2::Zero();
  math::Mat2 rv = math::Mat2::Identity();
  if (has_velocity) {
    // Speed error along the course, course error across it.
    const double c = std::cos(r.cog_rad), s = std::sin(r.cog_rad);
    v = {r.sog_mps * c, r.sog_mps * s};
    math::Mat2 rot;
    rot << c, -s, s, c;
    const double across = std::max(r.sog_mps * sigma_cog_, 0.05);
    rv = rot * math::Vec2(sigma_sog_ * sigma_sog_, across * across).asDiagonal() * rot.transpose();
  }
  const double rp = sigma_pos_ * sigma_pos_;
  if (!t.has_state) {
    t.pos_ned_m = r.pos_ned_m;
    t.vel_ned_mps = v;
    t.covariance = math::Mat4::Zero();
    t.covariance.topLeftCorner<2, 2>() = rp * math::Mat2::Identity();
    // Without a course the velocity is unknown: a ship's speed, not a bound (10 m/s σ).
    t.covariance.bottomRightCorner<2, 2>() = has_velocity ? rv : math::Mat2(100.0 * math::Mat2::Identity());
    t.has_state = true;
  } else if (has_velocity) {
    math::Vec4 z;
    z << r.pos_ned_m, v;
    math::Mat4 rk = math::Mat4::Zero();
    rk.topLeftCorner<2, 2>() = rp * math::Mat2::Identity();
    rk.bottomRightCorner<2, 2>() = rv;
    math::Vec4 x;
    x << t.pos_ned_m, t.vel_ned_mps;
    const math::Mat4 k = t.covariance * (t.covariance + rk).inverse();
    x += k * (z - x);
    const math::Mat4 ikh = math::Mat4::Identity() - k;
    t.covariance = ikh * t.covariance * ikh.transpose() + k * rk * k.transpose();
    t.pos_ned_m = x.head<2>();
    t.vel_ned_mps = x.tail<2>();
  } else {
    const math::Mat2 rk = rp * math::Mat2::Identity();
    math::Vec4 x;
    x << t.pos_ned_m, t.vel_ned_mps;
    const math::Mat<4, 2> k = t.covariance.leftCols<2>() * (t.covariance.topLeftCorner<2, 2>() + rk).inverse();
    x += k * (r.pos_ned_m - x.head<2>());
    math::Mat4 ikh = math::Mat4::Identity();
    ikh.leftCols<2>() -= k;
    t.covariance = ikh * t.covariance * ikh.transpose() + k * rk * k.transpose();
    t.pos_ned_m = x.head<2>();
    t.vel_ned_mps = x.tail<2>();
  }
  t.last_report = r.stamp;
  ++t.reports;
}

void ContactTracker::closest_approach(ContactTrack& t) const noexcept {
  if (!t.has_state || !own_.valid) {
    t.cpa_m = t.range_m = std::numeric_limits<double>::infinity();
    t.tcpa_s = 0.0;
    return;
  }
  const math::Vec2 d = t.pos_ned_m - own_.pos_ned_m;
  t.range_m = d.norm();
  closest_point_of_approach(d, t.vel_ned_mps - own_.vel_ned_mps, t.cpa_m, t.tcpa_s);
}

void ContactTracker::do_update(math::Time now, math::Duration /*dt*/) noexcept {
  while (!queue_.empty()) {
    const ContactReport r = queue_[0];
    queue_.pop();
    const std::size_t i = slot_for(r.id, r.stamp);
    ContactTrack& t = tracks_[i];
    if (r.has_position && t.has_state && r.stamp < t.last_report) {
      ++rejected_;
      continue;
    }
    // The state moves to the report's time (a report a little older than the last update
    // predicts back: the same model, run backwards).
    if (r.has_position) {
      predict(t, math::to_seconds(r.stamp - track_time_[i]));
      track_time_[i] = r.stamp;
    }
    apply(t, r);
  }
  std::size_t live = 0;
  for (std::size_t i = 0; i < kMaxContacts; ++i) {
    if (!used_[i]) continue;
    ContactTrack& t = tracks_[i];
    if (math::to_seconds(now - t.last_report) > stale_s_) {
      used_[i] = false;
      continue;
    }
    predict(t, math::to_seconds(now - track_time_[i]));
    track_time_[i] = now;
    closest_approach(t);
    live += t.has_state ? 1 : 0;
  }
  time_ = now;
  set_health(HealthLevel::Ok, live > 0 ? "" : "contacts.none", now);
}

void ContactTracker::do_snapshot(StateWriter& out) const {
  // The slots in use only (a checkpoint every 0.5 s with drivers: an empty picture costs 4 values).
  std::uint32_t n = 0;
  for (const bool u : used_) n += u ? 1 : 0;
  out.put(n);
  for (std::size_t i = 0; i < kMaxContacts; ++i) {
    if (!used_[i]) continue;
    const ContactTrack& t = tracks_[i];
    out.put(static_cast<std::uint32_t>(i)), out.put(track_time_[i]);
    out.put(t.id);
    for (const char c : t.name) out.put(static_cast<int>(static_cast<unsigned char>(c)));
    out.put(t.length_m), out.put(t.has_state), out.put_matrix(t.pos_ned_m), out.put_matrix(t.vel_ned_mps);
    out.put_matrix(t.covariance), out.put(t.last_report), out.put(t.reports), out.put(t.cpa_m), out.put(t.tcpa_s), out.put(t.range_m);
  }
  out.put(dropped_), out.put(rejected_), out.put(time_);
}

RestoreResult ContactTracker::do_restore(StateReader& in) noexcept {
  std::array<ContactTrack, kMaxContacts> tracks{};
  std::array<bool, kMaxContacts> used{};
  std::array<math::Time, kMaxContacts> track_time{};
  bool fits = true;
  constexpr std::int64_t kMax = std::int64_t{1} << 52;
  const auto n = static_cast<std::size_t>(in.integer(0, kMaxContacts));
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(in.integer(0, kMaxContacts - 1));
    fits = fits && !used[i];
    used[i] = true;
    ContactTrack& t = tracks[i];
    track_time[i] = in.time();
    t.id = static_cast<std::uint32_t>(in.integer(1, 0xffffffffLL));
    for (char& c : t.name) c = static_cast<char>(in.integer(0, 255));
    t.length_m = in.real();
    t.has_state = in.flag();
    in.matrix(t.pos_ned_m), in.matrix(t.vel_ned_mps), in.matrix(t.covariance);
    t.last_report = in.time();
    t.reports = static_cast<std::uint32_t>(in.integer(0, 0xffffffffLL));
    t.cpa_m = in.real(), t.tcpa_s = in.real(), t.range_m = in.real();
    fits = fits && t.pos_ned_m.allFinite() && t.vel_ned_mps.allFinite() && t.covariance.allFinite();
  }
  const auto dropped = static_cast<std::uint64_t>(in.integer(0, kMax));
  const auto rejected = static_cast<std::uint64_t>(in.integer(0, kMax));
  const math::Time time = in.time();
  if (!fits) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  tracks_ = tracks, used_ = used, track_time_ = track_time;
  dropped_ = dropped, rejected_ = rejected, time_ = time;
  queue_.clear();
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
