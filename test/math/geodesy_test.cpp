#include "gannet/math/geodesy.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "gannet/math/angles.hpp"

namespace gannet::math {
namespace {

// WGS-84 defining constants, to compute reference values in closed form independently of
// GeographicLib.
constexpr double kA = 6378137.0;
constexpr double kF = 1.0 / 298.257223563;
constexpr double kE2 = kF * (2.0 - kF);

TEST(Geodesy, PointOnTheEquatorMatchesTheClosedForm) {
  const LocalTangentPlane plane({0.0, 0.0, 0.0});
  const double lon = 0.01;  // ~64 km east
  const Vec3 ned = plane.to_ned({0.0, lon, 0.0});
  EXPECT_NEAR(ned.x(), 0.0, 1e-9);
  EXPECT_NEAR(ned.y(), kA * std::sin(lon), 1e-6);
  EXPECT_NEAR(ned.z(), kA - kA * std::cos(lon), 1e-6);
}

TEST(Geodesy, PointOnTheMeridianMatchesTheClosedForm) {
  const LocalTangentPlane plane({0.0, 0.0, 0.0});
  const double lat = 0.005;  // ~32 km north
  const double n = kA / std::sqrt(1.0 - kE2 * std::sin(lat) * std::sin(lat));
  const Vec3 ned = plane.to_ned({lat, 0.0, 0.0});
  EXPECT_NEAR(ned.x(), n * (1.0 - kE2) * std::sin(lat), 1e-6);
  EXPECT_NEAR(ned.y(), 0.0, 1e-9);
  EXPECT_NEAR(ned.z(), kA - n * std::cos(lat), 1e-6);
}

TEST(Geodesy, HeightIsMinusDownAtTheOrigin) {
  const GeodeticPosition o{deg_to_rad(38.7436), deg_to_rad(-9.1544), 51.9};
  const LocalTangentPlane plane(o);
  const Vec3 ned = plane.to_ned({o.lat_rad, o.lon_rad, o.height_m + 12.5});
  EXPECT_NEAR(ned.x(), 0.0, 1e-9);
  EXPECT_NEAR(ned.y(), 0.0, 1e-9);
  EXPECT_NEAR(ned.z(), -12.5, 1e-9);
}

TEST(Geodesy, RoundTripIsExactWithinFiftyKilometres) {
  const GeodeticPosition o{deg_to_rad(59.9565), deg_to_rad(10.7264), 39.4};
  const LocalTangentPlane plane(o);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> d(-50000.0, 50000.0);
  std::uniform_real_distribution<double> h(-100.0, 100.0);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 ned(d(rng), d(rng), h(rng));
    const Vec3 back = plane.to_ned(plane.to_geodetic(ned));
    EXPECT_LT((back - ned).norm(), 1e-6) << ned.transpose();
  }
}

// The tangent plane's horizontal distance of a point on the ellipsoid at geodesic distance s is
// R sin(s/R) ≈ s − s³/(6R²) (R the Gaussian radius at the origin). Holding this to 1 cm out to
// 50 km is the "centimetres over tens of kilometres" requirement, checked against
// GeographicLib's geodesic solution.
TEST(Geodesy, HorizontalDistanceAgreesWithTheGeodesicToACentimetre) {
  const GeodeticPosition o{deg_to_rad(38.7436), deg_to_rad(-9.1544), 0.0};
  const LocalTangentPlane plane(o);
  const double s2 = std::sin(o.lat_rad) * std::sin(o.lat_rad);
  const double m = kA * (1.0 - kE2) / std::pow(1.0 - kE2 * s2, 1.5);
  const double n = kA / std::sqrt(1.0 - kE2 * s2);
  const double r = std::sqrt(m * n);
  for (double km : {1.0, 5.0, 10.0, 20.0, 35.0, 50.0}) {
    for (double az_deg : {0.0, 45.0, 90.0, 135.0, 200.0, 300.0}) {
      const double s = km * 1000.0;
      // A point ~s away along azimuth az, found by walking in the plane then measuring exactly.
      const Vec3 guess(s * std::cos(deg_to_rad(az_deg)), s * std::sin(deg_to_rad(az_deg)), 0.0);
      GeodeticPosition p = plane.to_geodetic(guess);
      p.height_m = 0.0;
      const double geodesic = geodesic_distance_m(o, p);
      const double horizontal = plane.to_ned(p).head<2>().norm();
      const double predicted = r * std::sin(geodesic / r);
      EXPECT_NEAR(horizontal, predicted, 0.01) << km << " km at " << az_deg << " deg";
    }
  }
}

TEST(Geodesy, GeodesicDistanceMatchesTheGeographicLibDocumentation) {
  // GeographicLib Geodesic documentation example: JFK (40.6, -73.8) to LHR (51.6, -0.5).
  const double s = geodesic_distance_m({deg_to_rad(40.6), deg_to_rad(-73.8), 0.0},
                                       {deg_to_rad(51.6), deg_to_rad(-0.5), 0.0});
  EXPECT_NEAR(s, 5551759.4, 1.0);
}

TEST(Geodesy, OneArcMinuteOfLatitudeIsAboutANauticalMile) {
  // At 45° the meridian arc of one minute is 1852.2 m (the nautical mile was defined from it).
  const GeodeticPosition o{deg_to_rad(45.0), 0.0, 0.0};
  const LocalTangentPlane plane(o);
  const Vec2 ne = plane.to_ned_horizontal(deg_to_rad(45.0 + 1.0 / 60.0), 0.0);
  EXPECT_NEAR(ne.x(), 1852.2, 0.5);
  EXPECT_NEAR(ne.y(), 0.0, 1e-9);
}

}  // namespace
}  // namespace gannet::math
