#pragma once
// Reference paths for the path-following laws: polylines of points carrying a speed profile,
// the survey generator (straight lines joined by U-turns, REFERENCE.md §2.3), and the tracker
// that follows the vehicle's progress along a path.

#include <cstddef>
#include <span>
#include <vector>

#include "gannet/math/diagnostic.hpp"
#include "gannet/math/types.hpp"

namespace gannet::tasks {

/// One path point: NED position, the desired speed from this point on (the profile is
/// interpolated linearly along each segment), and whether the segment starting here belongs to
/// a turn (reporting only: survey metrics separate lines from turns).
struct PathPoint {
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  double speed_mps = 1.0;
  bool turn = false;
};

/// A polyline with precomputed segment lengths, directions and curvature. Built at
/// configuration time (allocates), or refilled in place by assign() within what reserve()
/// reserved (no allocation); every accessor is noexcept and O(1).
class Path {
 public:
  Path() = default;
  /// Consecutive duplicate points (closer than 1 mm) are dropped.
  explicit Path(std::vector<PathPoint> points);

  /// Reserves room for `points` points: assign() of at most that many allocates nothing.
  void reserve(std::size_t points);
  /// Replaces the points (as the constructor does), reusing the storage.
  void assign(std::span<const PathPoint> points);

  std::size_t size() const noexcept { return points_.size(); }
  std::size_t segments() const noexcept { return points_.size() < 2 ? 0 : points_.size() - 1; }
  const PathPoint& point(std::size_t i) const noexcept { return points_[i]; }
  const std::vector<PathPoint>& points() const noexcept { return points_; }
  /// Length of segment i (from point i to point i + 1).
  double segment_length(std::size_t i) const noexcept { return length_[i]; }
  /// Direction of segment i, a heading (from north, clockwise).
  double segment_angle(std::size_t i) const noexcept { return angle_[i]; }
  /// Path length up to point i.
  double distance_at(std::size_t i) const noexcept { return cumulative_[i]; }
  double length() const noexcept { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
  /// Signed curvature of the path around segment i (1/m, positive turning to starboard);
  /// 0 at corners sharper than 20° (a waypoint corner, not a sampled curve) and at the ends.
  double curvature(std::size_t i) const noexcept { return curvature_[i]; }

  /// Problems that make a path unusable: fewer than two distinct points, non-finite values.
  math::Diagnostics validate() const;

 private:
  std::vector<PathPoint> points_;
  std::vector<double> length_;
  std::vector<double> angle_;
  std::vector<double> cumulative_;
  std::vector<double> curvature_;
};

/// A lawn-mowing survey: `lines` parallel lines of `line_length_m`, `line_spacing_m` apart,
/// the first starting at `start_ned_m` along `line_heading_rad`, joined by semicircular
/// U-turns of diameter line_spacing_m; points every `point_spacing_m`.
struct SurveySpec {
  math::Vec2 start_ned_m = math::Vec2::Zero();
  double line_heading_rad = 0.0;
  double line_length_m = 800.0;
  double line_spacing_m = 150.0;
  int lines = 3;
  bool first_turn_to_port = true;
  double line_speed_mps = 1.0;
  double turn_speed_mps = 1.0;
  double point_spacing_m = 2.0;
};

/// The survey path of `spec` (REFERENCE.md §2.3: 800 m lines, 150 m apart, U-turns).
Path make_survey_path(const SurveySpec& spec);

/// Where the vehicle is relative to the path. Cross-track is positive with the vehicle to
/// starboard of the path direction (math/frames.hpp).
struct PathProgress {
  std::size_t segment = 0;
  double along_segment_m = 0.0;  ///< projection onto the segment from its start (may be < 0)
  double along_path_m = 0.0;
  double cross_track_m = 0.0;
  double path_angle_rad = 0.0;
  double curvature_1pm = 0.0;
  double speed_ref_mps = 0.0;    ///< the speed profile at the projection
  bool on_turn = false;
  bool finished = false;         ///< past the end of the last segment or within arrival radius
};

/// Follows the vehicle along a path: the active segment only moves forward, when the
/// projection passes the segment's end less `switch_distance_m` (0 suits densely sampled
/// paths; a few metres smooths waypoint corners). noexcept, allocation-free.
class PathTracker {
 public:
  void reset() noexcept { segment_ = 0; }
  PathProgress update(const Path& path, const math::Vec2& pos_ned_m, double switch_distance_m,
                      double arrival_radius_m) noexcept;
  std::size_t segment() const noexcept { return segment_; }

 private:
  std::size_t segment_ = 0;
};

}  // namespace gannet::tasks
