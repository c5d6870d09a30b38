#pragma once
// Survey-grid geometry for the `survey_grid` plan step (issue 5): a lawn-mower path that covers
// a polygon with parallel transects joined by turns the vehicle can fly.
//
// Frames and units (REFERENCE.md conventions): local NED plane, x = north, y = east, metres;
// headings in radians from north, clockwise positive. Degrees are converted at the JSON edge.
// Nothing here throws on bad input; every problem is reported as a SurveyError value.
// Functions allocate (they return vectors): call them at plan time, never from the control loop.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace gannet::missions {

/// A point of the local NED horizontal plane, metres.
struct Point2 {
  double north_m = 0;
  double east_m = 0;
};

/// Parameters of one survey. Only `spacing_m` has no default.
struct SurveyOptions {
  /// Distance between adjacent transects, metres; must be > 0 and not larger than the polygon's
  /// width across the transects.
  double spacing_m = 0;
  /// Direction of the transects, radians from north (only the line matters: θ and θ + π give the
  /// same grid). Default: the direction of the polygon's longest edge.
  std::optional<double> heading_rad{};
  /// Tightest turn the vehicle can fly, metres; every arc of the path has exactly this radius.
  double min_turn_radius_m = 5.0;
  /// Maximum distance between consecutive waypoints along turn arcs, metres.
  double turn_step_m = 2.0;
  /// Where the vehicle will come from (e.g. its position or the previous step's end point). The
  /// cell order minimises the distance from here to the first waypoint plus the transits between
  /// cells. Default: none; transits alone are minimised and ties go to the start nearest the
  /// polygon's first vertex.
  std::optional<Point2> start_near{};
};

/// The generated path.
///
/// `waypoints` is one polyline: straight transects (two waypoints each), turns between
/// consecutive transects of a cell, and transits between cells, all sampled every
/// `turn_step_m` or less along arcs of radius `min_turn_radius_m` (shortest Dubins paths: arcs
/// and straights, tangent-continuous, never curving tighter than the minimum radius R).
///
/// How far the path leaves the polygon (s = spacing; beyond the farther end of the two
/// transects, along them):
/// - s ≥ 2R: U-turn (quarter arc, straight s − 2R, quarter arc), at most R outside.
/// - s < 2R: Ω (bulb) turn, swinging away first: up to R + √(4R² − (s/2 + R)²) ≤ (1 + √3) R
///   outside, and R − s/2 sideways beyond the outer transect of a cell.
/// - Ends of consecutive transects offset along the heading (slanted edges) turn as the shortest
///   Dubins path between the two ends, which may cut inside or swing out a little further.
/// - Transits follow the shortest route inside the polygon (through its vertices), flown as
///   Dubins legs that pass each vertex along the bisector: corners are rounded by about R.
/// `max_outside_m` gives the actual figure for this path.
struct SurveyPath {
  /// The full path; the first point is the start of the first transect, the last point the end
  /// of the last transect.
  std::vector<Point2> waypoints;
  /// [first, last] waypoint index of each straight transect, in flying order. Transects lie
  /// inside the polygon (end points on its boundary).
  std::vector<std::pair<std::size_t, std::size_t>> transects;
  /// [first, last] waypoint index of each transit between cells (a subset of the joins between
  /// consecutive transects; the others are turns). Transits may cross outside a concave polygon.
  std::vector<std::pair<std::size_t, std::size_t>> transits;
  /// Total length of the waypoint polyline, metres (arcs counted as chords: within 0.7 % of the
  /// arc length for turn_step_m ≤ min_turn_radius_m).
  double length_m = 0;
  /// Σ transect length × spacing, m²; divide by the polygon area for a coverage ratio (≥ 1 for
  /// rectangles, close to 1 otherwise; the grid is centred so every point of the polygon lies
  /// within spacing/2 across the transects of a sweep line).
  double covered_area_m2 = 0;
  /// The transect direction used, radians from north in [-π, π]; the first transect flies along it
  /// or against it.
  double heading_rad = 0;
  /// Number of boustrophedon cells the polygon was cut into (1 for a convex polygon whose
  /// consecutive lines overlap).
  std::size_t cell_count = 0;
  /// Largest distance of the path (turns and transits, sampled every turn_step_m) from the
  /// polygon, metres; 0 when the path never leaves it. Check it against the geofence.
  double max_outside_m = 0;
};

/// Why a survey could not be generated. Stable codes for the plan checker.
enum class SurveyError {
  TooFewVertices,         ///< fewer than 3 distinct vertices
  SelfIntersecting,       ///< two edges cross or touch (other than neighbours at their vertex)
  ZeroArea,               ///< all vertices (nearly) collinear
  NonPositiveSpacing,     ///< spacing_m ≤ 0 or not finite
  SpacingLargerThanArea,  ///< spacing_m larger than the polygon's width across the transects
  NonFiniteVertex,        ///< a coordinate is NaN or infinite
  InvalidOptions,         ///< heading not finite, or turn radius / turn step ≤ 0 or not finite
  TooManyTransects,       ///< more than 100 000 sweep lines (a unit mistake in spacing_m)
};

/// Outcome of plan_survey: a path, or every error found (with one human message per error,
/// same order). `path` is set exactly when `errors` is empty.
struct SurveyResult {
  std::optional<SurveyPath> path;
  std::vector<SurveyError> errors;
  std::vector<std::string> messages;
};

/// Plans a lawn-mower survey of `polygon` (vertices in order, either orientation, not closed:
/// a last vertex equal to the first is ignored, as are repeated consecutive vertices).
///
/// Sweep lines run along the heading, `spacing_m` apart and centred across the polygon (the
/// first and last are spacing/2 inside its extent when the width is a multiple of the spacing,
/// at most spacing/2 otherwise), giving ceil(width / spacing) lines. Each line is clipped to the
/// polygon; a concave polygon is cut into boustrophedon cells (intervals of consecutive lines
/// that overlap, without a split or merge between them), each covered back and forth, and cells
/// are joined by transits. The cell order is greedy nearest-next over routed distances, tried
/// from every cell corner (up to 40 cells), keeping the one with the shortest transits. A narrow
/// area slanting across its lines, convex or not, is a cell per line wherever consecutive lines
/// do not overlap. Vertex and edge indices in messages are 0-based positions in `polygon`; edge
/// i runs from vertex i to the next one. Cost: O(lines × edges) for the sweep, plus
/// O((edges + 4·cells)³) for routing when that is at most 240 nodes (else transits go
/// straight, and from 256 cells the nearest next cell comes from a grid of the corners,
/// math::PointGrid, instead of a scan of every cell); a 1 km square at 5 m spacing takes under
/// 1 ms, a 300 km sliver of 6,000 cells 20 ms.
SurveyResult plan_survey(std::span<const Point2> polygon, const SurveyOptions& options);

/// Signed area, m² (shoelace in the (north, east) plane): positive when the vertices run
/// clockwise on a north-up map, i.e. turning from north towards east.
double polygon_signed_area_m2(std::span<const Point2> polygon);

/// Absolute area, m² (shoelace formula; meaningful for simple polygons).
double polygon_area_m2(std::span<const Point2> polygon);

/// Pairs (i, j), i < j, of edges that cross or touch, other than neighbours meeting at their
/// shared vertex; neighbours folding back over each other count. Edge i runs from vertex i to
/// vertex i + 1 (mod n). O(n²).
std::vector<std::pair<std::size_t, std::size_t>> polygon_crossings(std::span<const Point2> polygon);

/// True when polygon_crossings is not empty.
bool polygon_self_intersects(std::span<const Point2> polygon);

/// Even-odd point-in-polygon test. Points exactly on the boundary may go either way; compare
/// against polygon_distance_m with a tolerance when that matters.
bool point_in_polygon(Point2 p, std::span<const Point2> polygon);

/// Distance from `p` to the polygon's boundary, metres (not signed).
double polygon_distance_m(Point2 p, std::span<const Point2> polygon);

}  // namespace gannet::missions
