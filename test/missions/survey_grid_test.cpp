#include "gannet/missions/survey_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>

#include "gannet/math/random.hpp"

namespace gannet::missions {
namespace {

constexpr double kPi = std::numbers::pi;
// Geometry tolerance: coordinates are O(1 km), rounding is O(1e-13 m); 1 µm is far above it.
constexpr double kTol_m = 1e-6;

using Polygon = std::vector<Point2>;

Point2 rotate(Point2 p, double rad, Point2 offset = {}) {
  return {offset.north_m + p.north_m * std::cos(rad) - p.east_m * std::sin(rad),
          offset.east_m + p.north_m * std::sin(rad) + p.east_m * std::cos(rad)};
}

double dist(Point2 a, Point2 b) { return std::hypot(a.north_m - b.north_m, a.east_m - b.east_m); }

bool inside_or_on(Point2 p, const Polygon& poly) {
  return point_in_polygon(p, poly) || polygon_distance_m(p, poly) <= kTol_m;
}

// Circumradius of three points; infinite when collinear.
double circumradius(Point2 a, Point2 b, Point2 c) {
  const double ab = dist(a, b), bc = dist(b, c), ca = dist(c, a);
  const double twice_area =
      std::abs((b.north_m - a.north_m) * (c.east_m - a.east_m) - (b.east_m - a.east_m) * (c.north_m - a.north_m));
  if (twice_area <= 1e-12 * ab * bc) return std::numeric_limits<double>::infinity();
  return ab * bc * ca / (2.0 * twice_area);
}

SurveyPath plan_ok(const Polygon& poly, const SurveyOptions& options) {
  SurveyResult r = plan_survey(poly, options);
  EXPECT_TRUE(r.errors.empty()) << (r.messages.empty() ? "" : r.messages.front());
  EXPECT_TRUE(r.path.has_value());
  return r.path.value_or(SurveyPath{});
}

// Heading of transect i, radians from north.
double transect_heading(const SurveyPath& p, std::size_t i) {
  const Point2 a = p.waypoints[p.transects[i].first];
  const Point2 b = p.waypoints[p.transects[i].second];
  return std::atan2(b.east_m - a.east_m, b.north_m - a.north_m);
}

double transect_length(const SurveyPath& p, std::size_t i) {
  return dist(p.waypoints[p.transects[i].first], p.waypoints[p.transects[i].second]);
}

// Signed cross-track offset of transect i from the line through the origin along heading.
double transect_offset(const SurveyPath& p, std::size_t i, double heading) {
  const Point2 a = p.waypoints[p.transects[i].first];
  return -a.north_m * std::sin(heading) + a.east_m * std::cos(heading);
}

// Every transect lies inside the polygon: end points on or inside the boundary, and no sample
// along it outside (so it does not cross a notch).
void expect_transects_inside(const SurveyPath& p, const Polygon& poly) {
  for (std::size_t i = 0; i < p.transects.size(); ++i) {
    const Point2 a = p.waypoints[p.transects[i].first];
    const Point2 b = p.waypoints[p.transects[i].second];
    for (int k = 0; k <= 200; ++k) {
      const double t = k / 200.0;
      const Point2 q{a.north_m + t * (b.north_m - a.north_m), a.east_m + t * (b.east_m - a.east_m)};
      ASSERT_TRUE(inside_or_on(q, poly)) << "transect " << i << " leaves the polygon at t = " << t;
    }
  }
}

// Every waypoint triple of the joins (turns and transits, including the transect ends they
// attach to) lies on a circle of radius ≥ min_turn_radius: the path never curves tighter.
void expect_turns_flyable(const SurveyPath& p, double radius_m, double step_m) {
  std::size_t checked = 0;
  for (std::size_t t = 0; t + 1 < p.transects.size(); ++t) {
    const std::size_t first = p.transects[t].first;
    const std::size_t last = p.transects[t + 1].second;
    for (std::size_t i = first; i + 2 <= last; ++i) {
      ASSERT_GE(circumradius(p.waypoints[i], p.waypoints[i + 1], p.waypoints[i + 2]), radius_m * (1.0 - 1e-9))
          << "waypoints " << i << ".." << i + 2;
      ++checked;
    }
    // Arc chords are at most one step long; straight pieces of the turns may be longer.
    for (std::size_t i = p.transects[t].second; i < p.transects[t + 1].first; ++i) {
      const double chord = dist(p.waypoints[i], p.waypoints[i + 1]);
      const double r = (i + 2 <= last) ? circumradius(p.waypoints[i], p.waypoints[i + 1], p.waypoints[i + 2])
                                        : std::numeric_limits<double>::infinity();
      if (std::abs(r - radius_m) < 1e-6) {
        EXPECT_LE(chord, step_m + kTol_m);
      }
    }
  }
  EXPECT_GT(checked, 0U);
}

Polygon rectangle(double north_m, double east_m) { return {{0, 0}, {north_m, 0}, {north_m, east_m}, {0, east_m}}; }

// L: 60 × 60 with the north-east 30 × 30 quadrant cut out.
Polygon l_shape() { return {{0, 0}, {60, 0}, {60, 30}, {30, 30}, {30, 60}, {0, 60}}; }

// U open to the north: 60 m wide (east), 50 m tall, a 20 m wide notch from north 20 up.
Polygon u_shape() { return {{0, 0}, {50, 0}, {50, 20}, {20, 20}, {20, 40}, {50, 40}, {50, 60}, {0, 60}}; }

// Points of a grid inside the polygon at least `margin` from its boundary.
std::vector<Point2> interior_samples(const Polygon& poly, double margin, double step) {
  double n0 = 1e18, n1 = -1e18, e0 = 1e18, e1 = -1e18;
  for (const Point2 p : poly) {
    n0 = std::min(n0, p.north_m), n1 = std::max(n1, p.north_m);
    e0 = std::min(e0, p.east_m), e1 = std::max(e1, p.east_m);
  }
  std::vector<Point2> out;
  for (double n = n0; n <= n1; n += step) {
    for (double e = e0; e <= e1; e += step) {
      const Point2 q{n, e};
      if (point_in_polygon(q, poly) && polygon_distance_m(q, poly) >= margin) out.push_back(q);
    }
  }
  return out;
}

double distance_to_transects(Point2 q, const SurveyPath& p) {
  double best = 1e18;
  for (const auto& [i, j] : p.transects) {
    const Point2 a = p.waypoints[i], b = p.waypoints[j];
    const double dn = b.north_m - a.north_m, de = b.east_m - a.east_m;
    const double len2 = dn * dn + de * de;
    const double t = std::clamp(((q.north_m - a.north_m) * dn + (q.east_m - a.east_m) * de) / len2, 0.0, 1.0);
    best = std::min(best, dist(q, {a.north_m + t * dn, a.east_m + t * de}));
  }
  return best;
}

// Coverage: a point at least one spacing inside the polygon is within spacing/2 of a transect
// (its nearest sweep line is within spacing/2 across, and meets the polygon there).
void expect_covered(const SurveyPath& p, const Polygon& poly, double spacing, double sample_step = 0) {
  const auto samples = interior_samples(poly, spacing, sample_step > 0 ? sample_step : spacing / 3.0);
  if (sample_step == 0) {
    ASSERT_FALSE(samples.empty());  // the fixed shapes have an interior; a random sliver may not
  }
  for (const Point2 q : samples) {
    ASSERT_LE(distance_to_transects(q, p), spacing / 2.0 + kTol_m) << "uncovered at " << q.north_m << ", " << q.east_m;
  }
}

TEST(SurveyGrid, AlignedRectangleHasCeilWidthOverSpacingTransectsOfFullLength) {
  const Polygon poly = rectangle(100, 40);
  const SurveyPath p = plan_ok(poly, {.spacing_m = 10});
  ASSERT_EQ(p.transects.size(), 4U);  // ceil(40 / 10)
  EXPECT_EQ(p.cell_count, 1U);
  EXPECT_NEAR(p.heading_rad, 0.0, 1e-12);  // longest edge runs north
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(transect_length(p, i), 100.0, kTol_m);
    EXPECT_NEAR(p.waypoints[p.transects[i].first].east_m, 5.0 + 10.0 * static_cast<double>(i), kTol_m);
  }
  EXPECT_NEAR(p.covered_area_m2, polygon_area_m2(poly), 1e-6);
}

double distance(Point2 a, Point2 b) { return std::hypot(a.north_m - b.north_m, a.east_m - b.east_m); }

// A narrow area slanting across the lines: consecutive lines do not overlap, so each is a cell
// of its own (thousands: the order is then searched through a grid of the corners). The order is
// still greedy nearest-next: every transit ends at the nearest end of a line not yet flown.
TEST(SurveyGrid, ASlantedSliverOfThousandsOfCellsIsOrderedNearestNext) {
  const Polygon poly = {{0, 0}, {0, 200}, {200, 30000}};
  const SurveyPath p = plan_ok(poly, {.spacing_m = 25, .heading_rad = 120.0 * std::numbers::pi / 180.0});
  ASSERT_GE(p.cell_count, 256U);
  ASSERT_EQ(p.cell_count, p.transects.size());  // a line per cell
  ASSERT_EQ(p.transits.size(), p.transects.size() - 1);
  std::vector<bool> flown(p.transects.size(), false);
  for (std::size_t t = 0; t + 1 < p.transects.size(); ++t) {
    flown[t] = true;
    const Point2 from = p.waypoints[p.transects[t].second];
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t u = 0; u < p.transects.size(); ++u) {
      if (flown[u]) continue;
      nearest = std::min({nearest, distance(from, p.waypoints[p.transects[u].first]),
                          distance(from, p.waypoints[p.transects[u].second])});
    }
    ASSERT_NEAR(distance(from, p.waypoints[p.transects[t + 1].first]), nearest, 1e-6) << "transit " << t;
  }
}

TEST(SurveyGrid, TransectsAlternateDirection) {
  const SurveyPath p = plan_ok(rectangle(100, 40), {.spacing_m = 10});
  for (std::size_t i = 0; i + 1 < p.transects.size(); ++i) {
    EXPECT_NEAR(std::abs(std::remainder(transect_heading(p, i) - transect_heading(p, i + 1), 2 * kPi)), kPi, 1e-9);
  }
}

TEST(SurveyGrid, PathStartsAtTheCornerNearestTheFirstVertexAndEndsOnALastTransect) {
  const Polygon poly = rectangle(100, 40);
  const SurveyPath p = plan_ok(poly, {.spacing_m = 10});
  ASSERT_FALSE(p.waypoints.empty());
  EXPECT_EQ(p.transects.front().first, 0U);
  EXPECT_EQ(p.transects.back().second, p.waypoints.size() - 1);
  // The first transect starts spacing/2 from vertex 0 along the edge across the transects.
  EXPECT_NEAR(dist(p.waypoints.front(), poly[0]), 5.0, kTol_m);
}

TEST(SurveyGrid, StartNearPicksTheNearestCorner) {
  const Polygon poly = rectangle(100, 40);
  SurveyOptions o{.spacing_m = 10};
  o.start_near = Point2{110, 45};
  const SurveyPath p = plan_ok(poly, o);
  EXPECT_NEAR(p.waypoints.front().north_m, 100.0, kTol_m);
  EXPECT_NEAR(p.waypoints.front().east_m, 35.0, kTol_m);
}

TEST(SurveyGrid, WidthNotAMultipleOfSpacingKeepsSpacingExactAndCentresTheGrid) {
  const SurveyPath p = plan_ok(rectangle(100, 40), {.spacing_m = 12});
  ASSERT_EQ(p.transects.size(), 4U);  // ceil(40 / 12)
  std::vector<double> east;
  for (const auto& t : p.transects) east.push_back(p.waypoints[t.first].east_m);
  std::sort(east.begin(), east.end());
  EXPECT_NEAR(east.front(), 2.0, kTol_m);  // margin (40 − 3·12) / 2 ≤ spacing / 2
  EXPECT_NEAR(40.0 - east.back(), 2.0, kTol_m);
  for (std::size_t i = 1; i < east.size(); ++i) EXPECT_NEAR(east[i] - east[i - 1], 12.0, kTol_m);
  // Coverage ratio n·s / W: honest over-coverage of at most one spacing across the width.
  EXPECT_NEAR(p.covered_area_m2 / 4000.0, 48.0 / 40.0, 1e-9);
}

TEST(SurveyGrid, RotatedRectangleGivesTheSameGridRotated) {
  const double rot = 0.5236;  // ~30°
  const Point2 offset{-350, 1200};
  Polygon poly;
  for (const Point2 q : rectangle(100, 40)) poly.push_back(rotate(q, rot, offset));
  const SurveyPath p = plan_ok(poly, {.spacing_m = 10});
  ASSERT_EQ(p.transects.size(), 4U);
  EXPECT_NEAR(std::remainder(p.heading_rad - rot, kPi), 0.0, 1e-9);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(transect_length(p, i), 100.0, kTol_m);
    EXPECT_NEAR(std::remainder(transect_heading(p, i) - rot, kPi), 0.0, 1e-9);
  }
  EXPECT_NEAR(dist(p.waypoints.front(), poly[0]), 5.0, kTol_m);
  EXPECT_NEAR(p.covered_area_m2, polygon_area_m2(poly), 1e-6);
  expect_transects_inside(p, poly);
}

TEST(SurveyGrid, DefaultHeadingFollowsTheLongestEdge) {
  // Triangle whose longest edge is vertex 1 → 2: 80 m south, 50 m east.
  const Polygon poly{{0, 0}, {30, 10}, {-50, 60}};
  const SurveyPath p = plan_ok(poly, {.spacing_m = 3});
  const double expected = std::atan2(50.0, -80.0);
  EXPECT_NEAR(p.heading_rad, expected, 1e-12);
  for (std::size_t i = 0; i < p.transects.size(); ++i) {
    EXPECT_NEAR(std::remainder(transect_heading(p, i) - expected, kPi), 0.0, 1e-9);
  }
  expect_transects_inside(p, poly);
}

TEST(SurveyGrid, ExplicitHeadingOverridesTheLongestEdge) {
  SurveyOptions o{.spacing_m = 10};
  o.heading_rad = kPi / 2;  // transects run east
  const SurveyPath p = plan_ok(rectangle(100, 40), o);
  ASSERT_EQ(p.transects.size(), 10U);  // ceil(100 / 10)
  for (std::size_t i = 0; i < p.transects.size(); ++i) EXPECT_NEAR(transect_length(p, i), 40.0, kTol_m);
}

TEST(SurveyGrid, LShapeTransectsStayInsideAndCoverEveryCell) {
  const Polygon poly = l_shape();
  // Headings in [0, π/2] sweep the L monotonically (one cell); in (π/2, π) the inner corner is a
  // split, giving cells on either side of the notch.
  for (const auto& [heading, cells] : {std::pair{0.0, 1U}, {kPi / 2, 1U}, {0.3, 1U}, {2.0, 3U}, {2.6, 3U}}) {
    SurveyOptions o{.spacing_m = 4};
    o.heading_rad = heading;
    const SurveyPath p = plan_ok(poly, o);
    EXPECT_EQ(p.cell_count, cells) << heading;
    expect_transects_inside(p, poly);
    expect_covered(p, poly, 4);
    EXPECT_EQ(p.transits.size(), p.cell_count - 1);
  }
}

TEST(SurveyGrid, SweepLineThroughTheNotchEdgeStillStaysInside) {
  // Spacing 10 from a 60 m width: lines at 5, 15, 25, 35, ... never at 30; spacing 12 puts a
  // line exactly on the inner edge at east 30 (margin 0, then 6, 18, 30, ...).
  for (const double spacing : {10.0, 12.0}) {
    SurveyOptions o{.spacing_m = spacing};
    o.heading_rad = 0.0;
    const SurveyPath p = plan_ok(l_shape(), o);
    expect_transects_inside(p, l_shape());
    expect_covered(p, l_shape(), spacing);
  }
}

TEST(SurveyGrid, UShapeTransectsStayInsideAndNoneCrossesTheNotch) {
  const Polygon poly = u_shape();
  SurveyOptions o{.spacing_m = 4};
  o.heading_rad = 0.0;  // transects run north, into the arms: a monotone sweep, one cell
  const SurveyPath p = plan_ok(poly, o);
  EXPECT_EQ(p.cell_count, 1U);
  // East across the 60 m width: 15 transects, the ones at east 22..38 stop at the notch's floor.
  ASSERT_EQ(p.transects.size(), 15U);
  expect_transects_inside(p, poly);
  expect_covered(p, poly, 4);
  for (std::size_t i = 0; i < p.transects.size(); ++i) {
    const Point2 a = p.waypoints[p.transects[i].first];
    if (a.east_m > 20 && a.east_m < 40) {
      EXPECT_NEAR(transect_length(p, i), 20.0, kTol_m);
    }
  }
  // Transects running east cut each arm separately: 2 intervals per line above north 20, so
  // base and arms are 3 cells.
  o.heading_rad = kPi / 2;
  const SurveyPath q = plan_ok(poly, o);
  EXPECT_EQ(q.cell_count, 3U);
  expect_transects_inside(q, poly);
  expect_covered(q, poly, 4);
  EXPECT_EQ(q.transits.size(), 2U);
}

TEST(SurveyGrid, UShapeOrderAvoidsCrossingTheNotchWhenItCan) {
  // Arm, base, arm: the transits run inside the base, never across the 20 m notch (which
  // would put the path 10 m from the polygon). With U-turns (spacing ≥ 2R) nothing else is more
  // than R outside.
  SurveyOptions o{.spacing_m = 10};
  o.heading_rad = kPi / 2;
  const SurveyPath p = plan_ok(u_shape(), o);
  EXPECT_EQ(p.cell_count, 3U);
  EXPECT_EQ(p.transits.size(), 2U);
  EXPECT_LE(p.max_outside_m, 5.0 + kTol_m);
}

TEST(SurveyGrid, CombWithManyCellsIsCoveredToothByTooth) {
  // Four 20 m teeth pointing north, 20 m gaps; transects running east cut one cell per tooth.
  Polygon comb{{0, 0}};
  for (int k = 0; k < 4; ++k) {
    const double e = 40.0 * k;
    comb.insert(comb.end(), {{80, e}, {80, e + 20}, {20, e + 20}, {20, e + 40}});
  }
  comb.back() = {0, 140};
  ASSERT_FALSE(polygon_self_intersects(comb));
  SurveyOptions o{.spacing_m = 4, .min_turn_radius_m = 2};
  o.heading_rad = kPi / 2;
  const SurveyPath p = plan_ok(comb, o);
  EXPECT_EQ(p.cell_count, 5U);  // base + 4 teeth
  expect_transects_inside(p, comb);
  expect_covered(p, comb, 4);
  expect_turns_flyable(p, 2, 2);
  // Transits are routed inside the comb; only U-turns (R = 2 beyond the teeth) leave it.
  EXPECT_LE(p.max_outside_m, 2.0 + kTol_m);
}

TEST(SurveyGrid, CoverageRatioOfConcaveShapesIsCloseToOne) {
  // Σ length × spacing estimates the area by the midpoint rule per strip: exact for edges along
  // or across the transects, off by O(spacing²) per boundary crossing otherwise.
  for (const Polygon& poly : {l_shape(), u_shape()}) {
    for (const double heading : {0.0, 0.4, 1.1}) {
      SurveyOptions o{.spacing_m = 2};
      o.heading_rad = heading;
      const SurveyPath p = plan_ok(poly, o);
      const double ratio = p.covered_area_m2 / polygon_area_m2(poly);
      EXPECT_GT(ratio, 0.95) << heading;
      EXPECT_LT(ratio, 1.05) << heading;
    }
  }
}

TEST(SurveyGrid, WideSpacingUsesUTurnsOfMinimumRadius) {
  // spacing ≥ 2R: quarter arc, straight, quarter arc: length πR + s − 2R (chords slightly less).
  SurveyOptions o{.spacing_m = 14, .min_turn_radius_m = 5, .turn_step_m = 1};
  const SurveyPath p = plan_ok(rectangle(100, 56), o);
  expect_turns_flyable(p, 5, 1);
  for (std::size_t t = 0; t + 1 < p.transects.size(); ++t) {
    double len = 0;
    for (std::size_t i = p.transects[t].second; i < p.transects[t + 1].first; ++i)
      len += dist(p.waypoints[i], p.waypoints[i + 1]);
    const double exact = kPi * 5 + 14 - 10;
    EXPECT_LE(len, exact + kTol_m);
    EXPECT_GT(len, exact * 0.995);  // chord/arc for 0.2 rad steps = 1 − 0.2²/24
  }
  // The U-turn bulges R beyond the rectangle's end.
  EXPECT_NEAR(p.max_outside_m, 5.0, 0.02);
}

TEST(SurveyGrid, TightSpacingUsesOmegaTurnsThatNeverCurveTighterThanTheRadius) {
  SurveyOptions o{.spacing_m = 4, .min_turn_radius_m = 5, .turn_step_m = 2};
  const SurveyPath p = plan_ok(rectangle(100, 40), o);
  expect_turns_flyable(p, 5, 2);
  // Ω apex: centre circle at x = √(4R² − (s/2 + R)²) beyond the end, plus R.
  const double apex = std::sqrt(100.0 - 49.0) + 5.0;
  EXPECT_LE(p.max_outside_m, apex + kTol_m);
  EXPECT_GT(p.max_outside_m, apex - 0.5);
}

TEST(SurveyGrid, TurnsAreFlyableOnConcaveAndSlantedShapes) {
  for (const double spacing : {3.0, 7.0, 12.0}) {
    for (const double heading : {0.0, 0.7, 2.0}) {
      SurveyOptions o{.spacing_m = spacing};
      o.heading_rad = heading;
      expect_turns_flyable(plan_ok(u_shape(), o), 5.0, 2.0);
      expect_turns_flyable(plan_ok(l_shape(), o), 5.0, 2.0);
    }
  }
}

TEST(SurveyGrid, LengthIsTheWaypointPolylineLength) {
  const SurveyPath p = plan_ok(l_shape(), {.spacing_m = 5});
  double len = 0;
  for (std::size_t i = 1; i < p.waypoints.size(); ++i) len += dist(p.waypoints[i - 1], p.waypoints[i]);
  EXPECT_NEAR(p.length_m, len, 1e-6);
  double transects = 0;
  for (std::size_t i = 0; i < p.transects.size(); ++i) transects += transect_length(p, i);
  EXPECT_NEAR(p.covered_area_m2, transects * 5, 1e-6);
}

TEST(SurveyGrid, ClosedRingAndRepeatedVerticesAreAccepted) {
  Polygon poly = rectangle(100, 40);
  poly.insert(poly.begin() + 2, poly[2]);
  poly.push_back(poly.front());
  const SurveyPath p = plan_ok(poly, {.spacing_m = 10});
  EXPECT_EQ(p.transects.size(), 4U);
}

TEST(SurveyGrid, RandomConvexPolygonsHaveInsideTransectsSpacedExactly) {
  math::Rng rng(20240605);
  for (int trial = 0; trial < 200; ++trial) {
    // Convex: vertices on an ellipse at sorted random angles.
    const auto n = static_cast<std::size_t>(3 + rng.uniform() * 9);
    std::vector<double> ang(n);
    for (double& a : ang) a = rng.uniform(0, 2 * kPi);
    std::sort(ang.begin(), ang.end());
    const double ra = rng.uniform(20, 400), rb = rng.uniform(20, 400), tilt = rng.uniform(-kPi, kPi);
    const Point2 centre{rng.uniform(-1000, 1000), rng.uniform(-1000, 1000)};
    Polygon poly;
    for (const double a : ang) poly.push_back(rotate({ra * std::cos(a), rb * std::sin(a)}, tilt, centre));
    if (polygon_area_m2(poly) < 100.0) continue;  // nearly degenerate draw

    SurveyOptions o{.spacing_m = rng.uniform(2, 40)};
    if (rng.bernoulli(0.5)) o.heading_rad = rng.uniform(-kPi, kPi);
    const SurveyResult r = plan_survey(poly, o);
    if (!r.errors.empty()) {
      ASSERT_EQ(r.errors, std::vector{SurveyError::SpacingLargerThanArea}) << r.messages.front();
      continue;
    }
    const SurveyPath& p = *r.path;
    expect_transects_inside(p, poly);
    // Convex: one transect per sweep line, ceil(width / spacing) lines.
    double v0 = 1e18, v1 = -1e18;
    for (const Point2 q : poly) {
      const double v = -q.north_m * std::sin(p.heading_rad) + q.east_m * std::cos(p.heading_rad);
      v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    EXPECT_EQ(p.transects.size(), static_cast<std::size_t>(std::ceil((v1 - v0) / o.spacing_m - 1e-9)));
    std::set<double> offsets;
    for (std::size_t i = 0; i < p.transects.size(); ++i) {
      ASSERT_NEAR(std::remainder(transect_heading(p, i) - p.heading_rad, kPi), 0.0, 1e-9);
      offsets.insert(transect_offset(p, i, p.heading_rad));
    }
    const std::vector<double> v(offsets.begin(), offsets.end());
    for (std::size_t i = 1; i < v.size(); ++i) ASSERT_NEAR(v[i] - v[i - 1], o.spacing_m, 1e-6);
    expect_turns_flyable(p, o.min_turn_radius_m, o.turn_step_m);
  }
}

TEST(SurveyGrid, RandomStarShapedPolygonsAreCoveredInsideWithFlyableTurns) {
  // Star-shaped (random radius at sorted angles): simple, usually concave, many cells.
  math::Rng rng(77);
  for (int trial = 0; trial < 40; ++trial) {
    const auto n = static_cast<std::size_t>(5 + rng.uniform() * 20);
    std::vector<double> ang(n);
    for (double& a : ang) a = rng.uniform(0, 2 * kPi);
    std::sort(ang.begin(), ang.end());
    Polygon poly;
    for (const double a : ang) {
      const double r = rng.uniform(30, 200);
      poly.push_back({r * std::cos(a), r * std::sin(a)});
    }
    if (polygon_self_intersects(poly) || polygon_area_m2(poly) < 1000.0) continue;
    SurveyOptions o{.spacing_m = rng.uniform(3, 15)};
    o.heading_rad = rng.uniform(-kPi, kPi);
    const SurveyPath p = plan_ok(poly, o);
    expect_transects_inside(p, poly);
    expect_covered(p, poly, o.spacing_m, 1.3 * o.spacing_m);  // coarse grid: 40 polygons
    expect_turns_flyable(p, o.min_turn_radius_m, o.turn_step_m);
    EXPECT_EQ(p.transits.size(), p.cell_count - 1);
    const double ratio = p.covered_area_m2 / polygon_area_m2(poly);
    EXPECT_GT(ratio, 0.8);
    EXPECT_LT(ratio, 1.2);
  }
}

TEST(SurveyGridErrors, TooFewVertices) {
  const SurveyResult r = plan_survey(Polygon{{0, 0}, {10, 0}}, {.spacing_m = 1});
  ASSERT_EQ(r.errors, std::vector{SurveyError::TooFewVertices});
  EXPECT_EQ(r.messages[0], "area has 2 vertices, needs at least 3");
  EXPECT_FALSE(r.path);
}

TEST(SurveyGridErrors, TooFewDistinctVertices) {
  const SurveyResult r = plan_survey(Polygon{{0, 0}, {10, 0}, {10, 0}, {0, 0}}, {.spacing_m = 1});
  ASSERT_EQ(r.errors, std::vector{SurveyError::TooFewVertices});
  EXPECT_EQ(r.messages[0], "area has 4 vertices (2 distinct), needs at least 3");
}

TEST(SurveyGridErrors, SelfIntersectingNamesTheCrossingEdges) {
  // Bow tie: edge 0 (v0→v1) crosses edge 2 (v2→v3).
  const SurveyResult r = plan_survey(Polygon{{0, 0}, {10, 10}, {10, 0}, {0, 10}}, {.spacing_m = 1});
  ASSERT_EQ(r.errors, std::vector{SurveyError::SelfIntersecting});
  EXPECT_EQ(r.messages[0], "area is self-intersecting: edges 0 and 2 cross");
}

TEST(SurveyGridErrors, ZeroAreaWhenVerticesAreCollinear) {
  const SurveyResult r = plan_survey(Polygon{{0, 0}, {10, 10}, {20, 20}, {5, 5}}, {.spacing_m = 1});
  ASSERT_EQ(r.errors, std::vector{SurveyError::ZeroArea});
  EXPECT_EQ(r.messages[0], "area is 0 m²: its 4 vertices lie on one line");
}

TEST(SurveyGridErrors, NonPositiveSpacing) {
  for (const double s : {0.0, -3.0, std::nan("")}) {
    const SurveyResult r = plan_survey(rectangle(10, 10), {.spacing_m = s});
    ASSERT_EQ(r.errors, std::vector{SurveyError::NonPositiveSpacing}) << s;
  }
  EXPECT_EQ(plan_survey(rectangle(10, 10), {.spacing_m = -3}).messages[0], "spacing -3 m must be a positive number");
}

TEST(SurveyGridErrors, SpacingLargerThanTheWidthAcrossTheTransects) {
  const SurveyResult r = plan_survey(rectangle(300, 120), {.spacing_m = 500});
  ASSERT_EQ(r.errors, std::vector{SurveyError::SpacingLargerThanArea});
  EXPECT_EQ(r.messages[0], "spacing 500 m is larger than the area's 120 m width across the transects (heading 0°)");
}

TEST(SurveyGridErrors, SpacingEqualToTheWidthGivesOneCentredTransect) {
  const SurveyPath p = plan_ok(rectangle(300, 120), {.spacing_m = 120});
  ASSERT_EQ(p.transects.size(), 1U);
  EXPECT_NEAR(p.waypoints.front().east_m, 60.0, kTol_m);
}

TEST(SurveyGridErrors, NonFiniteVertex) {
  const SurveyResult r = plan_survey(Polygon{{0, 0}, {10, std::nan("")}, {0, 10}}, {.spacing_m = 1});
  ASSERT_EQ(r.errors, std::vector{SurveyError::NonFiniteVertex});
  EXPECT_EQ(r.messages[0], "vertex 1 is not finite (north 10 m, east nan m)");
}

TEST(SurveyGridErrors, InvalidTurnOptions) {
  EXPECT_EQ(plan_survey(rectangle(10, 10), {.spacing_m = 1, .min_turn_radius_m = 0}).errors,
            std::vector{SurveyError::InvalidOptions});
  EXPECT_EQ(plan_survey(rectangle(10, 10), {.spacing_m = 1, .turn_step_m = -1}).errors,
            std::vector{SurveyError::InvalidOptions});
  SurveyOptions o{.spacing_m = 1};
  o.heading_rad = std::numeric_limits<double>::infinity();
  EXPECT_EQ(plan_survey(rectangle(10, 10), o).errors, std::vector{SurveyError::InvalidOptions});
}

TEST(SurveyGridErrors, TooManyTransects) {
  const SurveyResult r = plan_survey(rectangle(1000, 1000), {.spacing_m = 0.001});
  ASSERT_EQ(r.errors, std::vector{SurveyError::TooManyTransects});
  EXPECT_EQ(r.messages[0], "spacing 0.001 m across the area's 1000 m width gives 1e+06 transects, more than 100000");
}

TEST(SurveyGridErrors, EveryProblemIsReportedTogether) {
  const SurveyResult r = plan_survey(Polygon{{0, 0}, {1, 1}}, {.spacing_m = -1, .min_turn_radius_m = -5});
  EXPECT_EQ(r.errors, (std::vector{SurveyError::NonPositiveSpacing, SurveyError::InvalidOptions,
                                   SurveyError::TooFewVertices}));
  EXPECT_EQ(r.messages.size(), 3U);
}

TEST(PolygonGeometry, SignedAreaIsPositiveClockwiseOnTheMap) {
  // north → north-east → east is clockwise on a north-up map.
  EXPECT_DOUBLE_EQ(polygon_signed_area_m2(rectangle(10, 20)), 200.0);
  Polygon ccw = rectangle(10, 20);
  std::reverse(ccw.begin(), ccw.end());
  EXPECT_DOUBLE_EQ(polygon_signed_area_m2(ccw), -200.0);
  EXPECT_DOUBLE_EQ(polygon_area_m2(ccw), 200.0);
  EXPECT_DOUBLE_EQ(polygon_area_m2(l_shape()), 2700.0);
}

TEST(PolygonGeometry, SelfIntersectionFindsCrossingsTouchesAndFoldBacks) {
  EXPECT_FALSE(polygon_self_intersects(l_shape()));
  EXPECT_FALSE(polygon_self_intersects(u_shape()));
  EXPECT_TRUE(polygon_self_intersects(Polygon{{0, 0}, {10, 10}, {10, 0}, {0, 10}}));
  // Vertex 4 touches edge 0 → 1.
  EXPECT_TRUE(polygon_self_intersects(Polygon{{0, 0}, {0, 10}, {10, 10}, {10, 5}, {0, 5}, {-5, 5}, {-5, 0}}));
  // Spike folding back along its neighbour.
  EXPECT_TRUE(polygon_self_intersects(Polygon{{0, 0}, {10, 0}, {5, 0}, {5, 5}}));
  EXPECT_EQ(polygon_crossings(Polygon{{0, 0}, {10, 10}, {10, 0}, {0, 10}}),
            (std::vector<std::pair<std::size_t, std::size_t>>{{0, 2}}));
}

TEST(PolygonGeometry, PointInPolygonHandlesTheNotch) {
  EXPECT_TRUE(point_in_polygon({10, 10}, u_shape()));
  EXPECT_TRUE(point_in_polygon({40, 10}, u_shape()));
  EXPECT_FALSE(point_in_polygon({40, 30}, u_shape()));  // inside the notch
  EXPECT_FALSE(point_in_polygon({-1, 10}, u_shape()));
  EXPECT_NEAR(polygon_distance_m({40, 30}, u_shape()), 10.0, 1e-12);
}

}  // namespace
}  // namespace gannet::missions
