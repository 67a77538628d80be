// The continuous collision detection of contact between moving surfaces
// (geometry/conservative_advance.hpp): the step it allows keeps the distance above the floor
// (checked by dense sampling of the exact distance), it is exact where the answer is analytic,
// and it reaches the end of a step that slides or turns along a surface at a small gap in a few
// rounds, where additive CCD alone crawls.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <random>

#include "freeform/geometry/conservative_advance.hpp"
#include "freeform/geometry/triangle_distance.hpp"

namespace {

using freeform::geometry::MovingHull;
using V = Eigen::Vector3d;

struct PointTriangle {
  MovingHull<1> point;
  MovingHull<3> triangle;
  std::pair<V, V> closest(double s) const {
    const V q = point.vertex(0, s);
    return {q, freeform::geometry::closest_on_triangle(q, triangle.vertex(0, s), triangle.vertex(1, s), triangle.vertex(2, s)).point};
  }
  double distance(double s) const {
    const auto [a, b] = closest(s);
    return (a - b).norm();
  }
  double plane(double floor_gap) const {
    const auto& [v, dv] = triangle;
    return freeform::geometry::plane_advance(point.at[0] - v[0], point.move[0] - dv[0], v[1] - v[0], dv[1] - dv[0], v[2] - v[0],
                                             dv[2] - dv[0], floor_gap);
  }
  double advance(double floor_gap, bool with_plane = true) const {
    return freeform::geometry::conservative_advance(
        point, triangle, [this](double s) { return closest(s); }, floor_gap, [&] { return with_plane ? plane(floor_gap) : 0.0; });
  }
};

struct EdgeEdge {
  MovingHull<2> a, b;
  std::pair<V, V> closest(double s) const {
    const V a0 = a.vertex(0, s), a1 = a.vertex(1, s), b0 = b.vertex(0, s), b1 = b.vertex(1, s);
    const Eigen::Vector2d st = freeform::geometry::closest_between_segments(a0, a1, b0, b1);
    return {a0 + st(0) * (a1 - a0), b0 + st(1) * (b1 - b0)};
  }
  double distance(double s) const {
    const auto [p, q] = closest(s);
    return (p - q).norm();
  }
  double advance(double floor_gap) const {
    return freeform::geometry::conservative_advance(a, b, [this](double s) { return closest(s); }, floor_gap, [&] {
      return freeform::geometry::plane_advance(b.at[0] - a.at[0], b.move[0] - a.move[0], a.at[1] - a.at[0], a.move[1] - a.move[0],
                                               b.at[1] - b.at[0], b.move[1] - b.move[0], floor_gap);
    });
  }
};

/// The smallest distance on [0, s] by dense sampling.
template <class Pair>
double lowest_on(const Pair& pair, double s) {
  double lowest = pair.distance(0);
  for (int k = 1; k <= 4000; ++k) lowest = std::min(lowest, pair.distance(s * k / 4000.0));
  return lowest;
}

}  // namespace

TEST(ConservativeAdvance, RandomMovesNeverGoBelowTheFloor) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto random_vector = [&](double scale) -> V { return V(u(rng), u(rng), u(rng)) * scale; };
  int stopped_short = 0;
  for (int trial = 0; trial < 400; ++trial) {
    PointTriangle pt;
    for (int c = 0; c < 3; ++c) pt.triangle.at[size_t(c)] = random_vector(1), pt.triangle.move[size_t(c)] = random_vector(0.3);
    // half the points start near the triangle's plane over it and move through it
    const auto& v = pt.triangle.at;
    const V normal = (v[1] - v[0]).cross(v[2] - v[0]).normalized();
    const double height = 0.2 * u(rng);
    pt.point.at[0] = trial % 2 ? random_vector(1) : V((v[0] + v[1] + v[2]) / 3 + height * normal);
    pt.point.move[0] = trial % 2 ? random_vector(1.5) : V(-2 * height * normal + random_vector(0.2));
    const double d0 = pt.distance(0), floor_gap = 0.1 * d0;
    const double s = pt.advance(floor_gap);
    ASSERT_GE(s, 0);
    ASSERT_LE(s, 1);
    EXPECT_GE(lowest_on(pt, s), floor_gap * (1 - 1e-9)) << "point-triangle trial " << trial;
    if (s < 1) ++stopped_short;

    EdgeEdge ee;
    for (int c = 0; c < 2; ++c) {
      ee.a.at[size_t(c)] = random_vector(1), ee.a.move[size_t(c)] = random_vector(0.6);
      ee.b.at[size_t(c)] = random_vector(1), ee.b.move[size_t(c)] = random_vector(0.6);
    }
    if (trial % 2 == 0) {  // b starts across a's middle, a little off it, and moves through it
      const V middle = 0.5 * (ee.a.at[0] + ee.a.at[1]), across = (ee.a.at[1] - ee.a.at[0]).cross(ee.b.at[1] - ee.b.at[0]).normalized();
      const V shift = middle + 0.1 * u(rng) * across - 0.5 * (ee.b.at[0] + ee.b.at[1]);
      for (int c = 0; c < 2; ++c) ee.b.at[size_t(c)] += shift, ee.b.move[size_t(c)] = -20 * shift.dot(across) * across * 0.1;
    }
    const double e0 = ee.distance(0), edge_floor = 0.1 * e0;
    const double t = ee.advance(edge_floor);
    EXPECT_GE(lowest_on(ee, t), edge_floor * (1 - 1e-9)) << "edge-edge trial " << trial;
    if (t < 1) ++stopped_short;
  }
  EXPECT_GT(stopped_short, 40);  // the moves are large enough that many steps must be cut
}

TEST(ConservativeAdvance, HeadOnApproachStopsWhereTheFloorIs) {
  // a point 1e-3 above a triangle moving 2e-3 straight down: the distance is 1e-3 - 2e-3 s, so
  // the floor 1e-4 is reached at s = 0.45
  PointTriangle pt;
  pt.triangle.at = {V(-1, -1, 0), V(1, -1, 0), V(0, 1, 0)};
  pt.triangle.move = {V::Zero(), V::Zero(), V::Zero()};
  pt.point.at[0] = V(0, 0, 1e-3);
  pt.point.move[0] = V(0, 0, -2e-3);
  const double s = pt.advance(1e-4);
  EXPECT_LE(s, 0.45);
  EXPECT_GE(s, 0.45 * 0.99);
}

TEST(ConservativeAdvance, SlidingAtASmallGapReachesTheEndOfTheStep) {
  // a point 1e-7 above a large triangle sliding 0.1 along it (the rise 1e-9 keeps it off):
  // additive CCD alone advances 0.9 (1e-7 - 1e-8) / 0.1, about 1e-6, per round, the separating
  // plane all the way
  PointTriangle pt;
  pt.triangle.at = {V(-1, -1, 0), V(1, -1, 0), V(0, 1, 0)};
  pt.triangle.move = {V::Zero(), V::Zero(), V::Zero()};
  pt.point.at[0] = V(-0.05, -0.2, 1e-7);
  pt.point.move[0] = V(0.1, 0.02, 1e-9);
  EXPECT_EQ(pt.advance(1e-8), 1);
}

TEST(ConservativeAdvance, TurningTriangleAtASmallGapReachesTheEndOfTheStep) {
  // a triangle turning by 1e-3 rad about an axis through the point's foot, the point 1e-7 above
  // it and carried along with the turn: the gap stays 1e-7, but the far vertex rises toward the
  // point's level by about 1e-3 per step, so a bound from the vertices' moves alone stops at
  // about 1e-4 of the step; the triangle's plane does not approach, so plane_advance goes on
  PointTriangle pt;
  pt.triangle.at = {V(-0.3, -0.3, 0), V(1, -0.3, 0), V(-0.3, 1, 0)};
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(1e-3, V(1, -1, 0).normalized()).toRotationMatrix();
  for (int c = 0; c < 3; ++c) pt.triangle.move[size_t(c)] = turn * pt.triangle.at[size_t(c)] - pt.triangle.at[size_t(c)];
  pt.point.at[0] = V(0, 0, 1e-7);
  pt.point.move[0] = turn * pt.point.at[0] - pt.point.at[0];
  EXPECT_GE(lowest_on(pt, 1), 0.99e-7);  // the straight-line moves keep the gap
  EXPECT_EQ(pt.plane(1e-8), 1);
  EXPECT_EQ(pt.advance(1e-8), 1);
  EXPECT_LT(pt.advance(1e-8, false), 0.05);
}

TEST(ConservativeAdvance, EdgesCrossingStopBeforeTheyMeet) {
  // edge b, 1e-2 above edge a and across it, moves down by 2e-2: the distance 1e-2 - 2e-2 s
  // reaches the floor 1e-3 at s = 0.45
  EdgeEdge ee;
  ee.a.at = {V(-1, 0, 0), V(1, 0, 0)};
  ee.a.move = {V::Zero(), V::Zero()};
  ee.b.at = {V(0, -1, 1e-2), V(0, 1, 1e-2)};
  ee.b.move = {V(0.3, 0, -2e-2), V(0.3, 0, -2e-2)};
  const double s = ee.advance(1e-3);
  EXPECT_LE(s, 0.45);
  EXPECT_GE(s, 0.45 * 0.99);
}
