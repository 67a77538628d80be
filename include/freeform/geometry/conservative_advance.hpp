#pragma once
// Continuous collision detection for contact between moving deformable surfaces: how far along a
// step two convex primitives (a point and a triangle, or two segments) whose vertices move in
// straight lines can go while their distance stays above a floor.
#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <limits>
#include <tuple>

namespace freeform::geometry {

/// The vertices of one primitive at the start of the step and their moves over the whole step.
template <int N>
struct MovingHull {
  std::array<Eigen::Vector3d, N> at;
  std::array<Eigen::Vector3d, N> move;
  Eigen::Vector3d vertex(int i, double s) const { return at[size_t(i)] + s * move[size_t(i)]; }
};

/// The first s in [0, 1] at which the distance |r.(e1 x e2)| / |e1 x e2| may fall to
/// `floor_gap`, for r = r0 + s r1, e1 = a0 + s a1 and e2 = b0 + s b1: the distance of a point from a
/// triangle's plane (r from a vertex to the point, e1 and e2 two edges) or between two edges'
/// lines (r between their first vertices, e1 and e2 the edges). Either is a lower bound of the
/// distance between the primitives that a turning triangle or edge barely changes near the
/// contact, where a bound from the vertices' moves alone falls at the far vertex's rate. The
/// triple product N(s) is cubic and |e1 x e2| at most |n0| + s |n1| + s^2 |n2|, so the distance
/// stays above the floor while the cubic sign(N(0)) N(s) - floor (|n0| + s |n1| + s^2 |n2|)
/// stays positive: its first possible root is found by subdividing its Bernstein form (positive
/// coefficients on an interval: positive there) to 1e-4. 1 when it has none.
inline double plane_advance(const Eigen::Vector3d& r0, const Eigen::Vector3d& r1, const Eigen::Vector3d& a0,
                            const Eigen::Vector3d& a1, const Eigen::Vector3d& b0, const Eigen::Vector3d& b1, double floor_gap) {
  const Eigen::Vector3d n0 = a0.cross(b0), n1 = a1.cross(b0) + a0.cross(b1), n2 = a1.cross(b1);
  // (nearly) parallel edges or a sliver triangle: the plane is not defined to rounding
  if (!(n0.norm() > 1e-8 * a0.norm() * b0.norm())) return 0;
  const double N0 = r0.dot(n0), sign = N0 < 0 ? -1 : 1;
  std::array<double, 4> c = {sign * N0 - floor_gap * n0.norm(), sign * (r1.dot(n0) + r0.dot(n1)) - floor_gap * n1.norm(),
                             sign * (r1.dot(n1) + r0.dot(n2)) - floor_gap * n2.norm(), sign * r1.dot(n2)};
  if (!(c[0] > 0)) return 0;
  using Bernstein = std::array<double, 4>;
  const Bernstein whole = {c[0], c[0] + c[1] / 3, c[0] + (2 * c[1] + c[2]) / 3, c[0] + c[1] + c[2] + c[3]};
  // depth first, left half first: the left end of the first interval of width 1e-4 (2^-14)
  // where the cubic may not be positive
  struct Piece { Bernstein b; double lo, width; };
  std::array<Piece, 16> stack;
  int top = 0;
  stack[size_t(top++)] = {whole, 0, 1};
  while (top > 0) {
    const Piece p = stack[size_t(--top)];
    if (*std::min_element(p.b.begin(), p.b.end()) > 0) continue;
    if (!(p.b[0] > 0) || p.width < 1e-4) return p.lo;
    // de Casteljau at the midpoint
    const double l1 = 0.5 * (p.b[0] + p.b[1]), m = 0.5 * (p.b[1] + p.b[2]), r2 = 0.5 * (p.b[2] + p.b[3]);
    const double l2 = 0.5 * (l1 + m), r1h = 0.5 * (m + r2), mid = 0.5 * (l2 + r1h);
    stack[size_t(top++)] = {{mid, r1h, r2, p.b[3]}, p.lo + 0.5 * p.width, 0.5 * p.width};
    stack[size_t(top++)] = {{p.b[0], l1, l2, mid}, p.lo, 0.5 * p.width};
  }
  return 1;
}

/// Conservative advancement of hull A against hull B along s in [0, 1]: the largest s reached
/// with their distance kept above `floor_gap`. `closest(s)` gives the closest points (on A, on
/// B) at s; `safe_until()` a caller's bound (plane_advance) up to which the distance stays above
/// the floor, asked only when the step may come near. Each round advances by the larger of two
/// steps that both keep the distance above the floor over the whole advance:
///  - additive CCD (Li et al. 2021): the distance falls at most at the largest relative move of a
///    vertex pair, so 0.9 (d - floor) / that rate is safe;
///  - a separating plane: with n the unit vector between the closest points, every point of A
///    and B lies on its side of the plane, so d(s) >= min_i n.a_i(s) - max_j n.b_j(s), which is
///    piecewise linear in s and is solved exactly; only the moves along n count, so a point
///    sliding along a surface at a small gap (which ACCD alone advances by a step of about the
///    gap over the slide, thousands of rounds) advances in one or two.
template <int NA, int NB, class Closest, class SafeUntil>
double conservative_advance(const MovingHull<NA>& a, const MovingHull<NB>& b, Closest&& closest, double floor_gap,
                            SafeUntil&& safe_until) {
  double rate = 0;
  for (int i = 0; i < NA; ++i)
    for (int j = 0; j < NB; ++j) rate = std::max(rate, (a.move[size_t(i)] - b.move[size_t(j)]).norm());
  if (rate == 0) return 1;
  auto [on_a, on_b] = closest(0.0);
  if ((on_a - on_b).norm() - rate > floor_gap) return 1;
  double s = safe_until();
  for (int round = 0; round < 200 && s < 1; ++round) {
    if (round > 0 || s > 0) std::tie(on_a, on_b) = closest(s);
    const Eigen::Vector3d gap = on_a - on_b;
    const double d = gap.norm();
    if (d <= floor_gap) return s;
    const Eigen::Vector3d n = gap / d;
    double along_plane = std::numeric_limits<double>::infinity();
    for (int i = 0; i < NA; ++i)
      for (int j = 0; j < NB; ++j) {
        // n.(a_i - b_j) >= d at s (the closest points' optimality); it falls at this rate
        const double approach = -n.dot(a.move[size_t(i)] - b.move[size_t(j)]);
        if (approach > 0) along_plane = std::min(along_plane, (n.dot(a.vertex(i, s) - b.vertex(j, s)) - floor_gap) / approach);
      }
    const double ds = 0.9 * std::max((d - floor_gap) / rate, along_plane);
    s = std::min(1.0, s + ds);
    if (ds < 1e-9) break;
  }
  return s;
}

}  // namespace freeform::geometry
