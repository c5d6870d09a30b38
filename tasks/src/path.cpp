#include "gannet/tasks/path.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

Path::Path(std::vector<PathPoint> points) { assign(points); }

void Path::reserve(std::size_t points) {
  points_.reserve(points);
  length_.reserve(points);
  angle_.reserve(points);
  cumulative_.reserve(points);
  curvature_.reserve(points);
}

void Path::assign(std::span<const PathPoint> points) {
  points_.clear();
  for (const PathPoint& p : points) {
    if (!points_.empty() && (p.pos_ned_m - points_.back().pos_ned_m).norm() < 1e-3) continue;
    points_.push_back(p);
  }
  const std::size_t n = segments();
  length_.resize(n);
  angle_.resize(n);
  curvature_.assign(n, 0.0);
  cumulative_.assign(points_.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const math::Vec2 d = points_[i + 1].pos_ned_m - points_[i].pos_ned_m;
    length_[i] = d.norm();
    angle_[i] = math::bearing_of(d);
    cumulative_[i + 1] = cumulative_[i] + length_[i];
  }
  // Curvature from the turn between neighbouring segments, spread over their mean length.
  constexpr double kMaxSampledTurn = math::deg_to_rad(20.0);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double turn = math::angle_difference(angle_[i + 1], angle_[i]);
    if (std::abs(turn) <= kMaxSampledTurn) curvature_[i] = turn / (0.5 * (length_[i] + length_[i + 1]));
  }
}

math::Diagnostics Path::validate() const {
  math::Diagnostics d;
  if (segments() == 0) d.push_back({"path.too_short", "", "a path needs at least two distinct points", {}});
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const PathPoint& p = points_[i];
    if (!std::isfinite(p.pos_ned_m.x()) || !std::isfinite(p.pos_ned_m.y()) || !std::isfinite(p.speed_mps)) {
      d.push_back({"path.not_finite", "/points/" + std::to_string(i), "point has a non-finite value", {}});
    }
  }
  return d;
}

Path make_survey_path(const SurveySpec& s) {
  std::vector<PathPoint> pts;
  const math::Vec2 along{std::cos(s.line_heading_rad), std::sin(s.line_heading_rad)};
  const double side0 = s.first_turn_to_port ? -1.0 : 1.0;  // lateral direction of the next line
  const math::Vec2 right{-along.y(), along.x()};           // starboard of the first line
  const int per_line = std::max(1, static_cast<int>(std::ceil(s.line_length_m / s.point_spacing_m)));
  const double radius = 0.5 * s.line_spacing_m;
  const int per_turn = std::max(2, static_cast<int>(std::ceil(math::kPi * radius / s.point_spacing_m)));
  for (int line = 0; line < s.lines; ++line) {
    const double dir = line % 2 == 0 ? 1.0 : -1.0;
    const math::Vec2 lateral = side0 * static_cast<double>(line) * s.line_spacing_m * right;
    const math::Vec2 a = s.start_ned_m + lateral + (dir > 0 ? 0.0 : s.line_length_m) * along;
    for (int k = 0; k <= per_line; ++k) {
      const double t = s.line_length_m * static_cast<double>(k) / static_cast<double>(per_line);
      pts.push_back({a + dir * t * along, s.line_speed_mps, false});
    }
    if (line + 1 == s.lines) break;
    // Semicircle from the end of this line to the start of the next, centred between them.
    const math::Vec2 end = pts.back().pos_ned_m;
    const math::Vec2 centre = end + side0 * radius * right;
    pts.back().turn = true;
    for (int k = 1; k < per_turn; ++k) {
      const double phi = math::kPi * static_cast<double>(k) / static_cast<double>(per_turn);
      const math::Vec2 from_centre = -side0 * radius * right;  // centre → line end
      // Rotate from the line end around the centre, moving first along `dir * along`.
      const math::Vec2 fwd = dir * radius * along;
      pts.push_back({centre + std::cos(phi) * from_centre + std::sin(phi) * fwd, s.turn_speed_mps, true});
    }
  }
  return Path(std::move(pts));
}

PathProgress PathTracker::update(const Path& path, const math::Vec2& pos, double switch_distance_m,
                                 double arrival_radius_m) noexcept {
  PathProgress pr;
  const std::size_t n = path.segments();
  if (n == 0) {
    pr.finished = true;
    return pr;
  }
  if (segment_ >= n) segment_ = n - 1;
  auto project = [&](std::size_t i, double& along, double& cross) {
    const math::Vec2 d = pos - path.point(i).pos_ned_m;
    const double c = std::cos(path.segment_angle(i));
    const double s = std::sin(path.segment_angle(i));
    along = c * d.x() + s * d.y();
    cross = -s * d.x() + c * d.y();
  };
  double along = 0.0;
  double cross = 0.0;
  project(segment_, along, cross);
  // Bounded so one update is O(1) amortised; a vehicle far ahead catches up over a few periods.
  for (int guard = 0; guard < 64 && segment_ + 1 < n && along >= path.segment_length(segment_) - switch_distance_m;
       ++guard) {
    ++segment_;
    project(segment_, along, cross);
  }
  const std::size_t i = segment_;
  const double len = path.segment_length(i);
  pr.segment = i;
  pr.along_segment_m = along;
  pr.along_path_m = path.distance_at(i) + along;
  pr.cross_track_m = cross;
  pr.path_angle_rad = path.segment_angle(i);
  pr.curvature_1pm = path.curvature(i);
  const double f = std::clamp(along / len, 0.0, 1.0);
  pr.speed_ref_mps = path.point(i).speed_mps + f * (path.point(i + 1).speed_mps - path.point(i).speed_mps);
  pr.on_turn = path.point(i).turn;
  const bool last = i + 1 == n;
  pr.finished = last && (along >= len || (pos - path.point(i + 1).pos_ned_m).norm() <= arrival_radius_m);
  return pr;
}

}  // namespace gannet::tasks
