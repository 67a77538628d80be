// Definitions behind sim/terms/object_contact_term.hpp: world positions of every object's
// contact vertices, grids of the triangles and edges where two objects' boxes overlap (rebuilt
// per evaluation: they move), the nearest triangle of each other object per vertex and the
// close edge pairs, the contact rows that map a world-space gradient and Hessian to the handles
// of the two objects, and the collision detection's broad phase. It is one unit: the energy, the forces, the CCD and the
// start's check read the same positions, patches and rows (Impl), which splitting would pass
// between files.
#include "freeform/sim/terms/object_contact_term.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/geometry/conservative_advance.hpp"
#include "freeform/geometry/triangle_distance.hpp"
#include "freeform/geometry/triangle_grid.hpp"
#include "freeform/sim/terms/contact_barrier.hpp"
#include "freeform/sim/terms/contact_point_pairs.hpp"

namespace freeform::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
using contact::kKeptGap;
using contact::kTouching;
constexpr double kMostBoost = 1024;  // the adaptive stiffness's largest factor
// how far (x dhat) a vertex may move before the contact's candidate pairs are found again
constexpr double kCandidateMargin = 4;

using WorldPoints = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

using ContactRow = contact::PointPair;

/// A contact lagged at the step's start, for friction: its two points (a vertex and a triangle's
/// point, or two edges' points) with their weights fixed, as a row without g and H.
struct Lagged {
  ContactRow at;
  double normal_force = 0, eps = 0;
  Eigen::Matrix<double, 3, 2> tangent = Eigen::Matrix<double, 3, 2>::Zero();
  Eigen::Vector3d x0 = Eigen::Vector3d::Zero(), c0 = Eigen::Vector3d::Zero();
};

struct Nearest {
  long triangle = -1;
  double distance = kInf;
  geometry::ClosestPoint closest;
};
}  // namespace

struct ObjectContactTerm::Impl {
  using EdgeList = Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>;
  std::vector<ContactBody> bodies;
  std::vector<EdgeList> edges;  // per body: each undirected edge of its triangles once
  std::vector<MatrixX> a_transposed;  // per body: vertices.a^T (tall product for positions)
  std::vector<double> friction;  // per pair of objects (pair_index): Coulomb mu
  std::vector<double> boost;  // per pair of objects: its stiffness's factor, raised while a gap is below kKeptGap dhat
  std::vector<Lagged> lagged;
  // the bodies the current solve moves (set_moving): per body its part of the Hessian, -1 when
  // it stands still; empty: every body, body b part b
  std::vector<long> part;
  // every body's positions where set_moving last saw it (standing_at: its handles then), for
  // the bodies standing still; a body's are recomputed only when its handles changed, so the
  // groups of a world step cost their own bodies' positions, not all bodies' per group
  std::vector<WorldPoints> standing;
  std::vector<HandleMatrix> standing_at;

  bool moving(long b) const { return part.empty() || part[size_t(b)] >= 0; }
  long part_of(long b) const { return part.empty() ? b : part[size_t(b)]; }
  /// The pair takes part in the current solve (`all_pairs`: every pair, for the step's start).
  bool counts(long a, long b, bool all_pairs) const { return all_pairs || moving(a) || moving(b); }

  /// Body b's vertex positions (world) at the joint state Z.
  WorldPoints body_positions(size_t b, const HandleMatrix& Z) const {
    const ContactBody& body = bodies[b];
    Points x = body.vertices.rest;
    x += contact::sample_moves(a_transposed[b], Z.middleCols(body.offset, body.vertices.a.rows()));
    return (x * body.placement.linear().transpose()).rowwise() + body.placement.translation().transpose();
  }
  /// Every body's vertex positions (world) at the joint state Z (those standing still kept from
  /// set_moving).
  std::vector<WorldPoints> positions(const HandleMatrix& Z) const {
    std::vector<WorldPoints> out(bodies.size());
    for (size_t b = 0; b < bodies.size(); ++b) out[b] = moving(long(b)) ? body_positions(b, Z) : standing[b];
    return out;
  }
  /// Changes of the vertex positions (world) under a joint change D (none for those standing still).
  std::vector<WorldPoints> moves(const HandleMatrix& D) const {
    std::vector<WorldPoints> out(bodies.size());
    for (size_t b = 0; b < bodies.size(); ++b) {
      const ContactBody& body = bodies[b];
      if (!moving(long(b))) {
        out[b] = WorldPoints::Zero(body.vertices.rest.rows(), 3);
        continue;
      }
      out[b] = contact::sample_moves(a_transposed[b], D.middleCols(body.offset, body.vertices.a.rows())) * body.placement.linear().transpose();
    }
    return out;
  }

  double pair_distance(long a, long b) const { return std::min(bodies[size_t(a)].distance, bodies[size_t(b)].distance); }
  double pair_stiffness(long a, long b) const {
    return std::max(bodies[size_t(a)].stiffness, bodies[size_t(b)].stiffness) * boost[pair_index(a, b)];
  }
  size_t pair_index(long a, long b) const { return size_t(std::min(a, b)) * bodies.size() + size_t(std::max(a, b)); }

  Eigen::Vector3d vertex(const std::vector<WorldPoints>& x, long b, long t, int k) const {
    return x[size_t(b)].row(bodies[size_t(b)].faces(t, k)).transpose();
  }

  /// Body boxes (world) at x, grown by `margin`.
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes(const std::vector<WorldPoints>& x, double margin) const {
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> out(x.size());
    for (size_t b = 0; b < x.size(); ++b)
      out[b] = {x[b].colwise().minCoeff().transpose().array() - margin, x[b].colwise().maxCoeff().transpose().array() + margin};
    return out;
  }
  static bool overlap(const std::pair<Eigen::Vector3d, Eigen::Vector3d>& p, const std::pair<Eigen::Vector3d, Eigen::Vector3d>& q) {
    return !((p.second.array() < q.first.array()).any() || (q.second.array() < p.first.array()).any());
  }

  /// The triangles of body b whose boxes (rows of `boxes`) meet [lo, hi], in a grid of their
  /// own: the contact between two objects is looked up among the triangles where their boxes
  /// overlap, not over their whole surfaces.
  struct Patch {
    geometry::TriangleGrid grid;
    std::vector<int> triangles;  // the grid's triangle k is body b's triangles[k]
  };
  static Patch patch(const geometry::TriangleGrid::Boxes& boxes, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    Patch out;
    for (long t = 0; t < boxes.rows(); ++t)
      if (!((boxes.row(t).tail<3>().transpose().array() < lo.array()).any() ||
            (boxes.row(t).head<3>().transpose().array() > hi.array()).any()))
        out.triangles.push_back(int(t));
    geometry::TriangleGrid::Boxes kept(long(out.triangles.size()), 6);
    for (size_t k = 0; k < out.triangles.size(); ++k) kept.row(long(k)) = boxes.row(out.triangles[k]);
    out.grid = geometry::TriangleGrid(kept);
    return out;
  }

  /// The nearest triangle of body b to point p within `radius` among a patch's.
  Nearest nearest(const std::vector<WorldPoints>& x, long b, const Patch& patch, const Eigen::Vector3d& p, double radius,
                  std::vector<int>& scratch) const {
    Nearest best;
    patch.grid.candidates(p, p, radius, scratch);
    for (int k : scratch) {
      const int t = patch.triangles[size_t(k)];
      const geometry::ClosestPoint c = geometry::closest_on_triangle(p, vertex(x, b, t, 0), vertex(x, b, t, 1), vertex(x, b, t, 2));
      const double d = (p - c.point).norm();
      if (d < best.distance) best = {t, d, c};
    }
    if (best.distance > radius) best = {};
    return best;
  }

  /// Box p grown by `margin`.
  static std::pair<Eigen::Vector3d, Eigen::Vector3d> grown(const std::pair<Eigen::Vector3d, Eigen::Vector3d>& p, double margin) {
    return {p.first.array() - margin, p.second.array() + margin};
  }
  /// Where the boxes of a and b overlap, grown by `margin`.
  static std::pair<Eigen::Vector3d, Eigen::Vector3d> overlap_of(const std::pair<Eigen::Vector3d, Eigen::Vector3d>& p,
                                                                const std::pair<Eigen::Vector3d, Eigen::Vector3d>& q, double margin) {
    return {p.first.cwiseMax(q.first).array() - margin, p.second.cwiseMin(q.second).array() + margin};
  }

  /// The feature pairs that can come within dhat while no vertex moves farther than `margin`
  /// from `at`, the positions they were found at: per vertex of a and other body b, the
  /// triangles of b within dhat + 2 margin there, and per edge of a and body b > a the edges of b
  /// as near (a feature pair closer than dhat at x was closer than dhat + 2 |x - at| at `at`).
  /// Found with grids of the triangles and edges where the two bodies' boxes overlap, and kept
  /// while every vertex stays within `margin`: a Newton solve's line search and its next
  /// iterations, and the next groups and steps, look up a few pairs each instead of rebuilding
  /// the grids per evaluation. A feature whose nearest pair was farther than dhat + (how far
  /// both bodies moved since) is skipped without a distance.
  struct Candidates {
    struct Feature {
      long a, i, b;       // feature i (a vertex, or an edge) of body a, near body b's
      size_t begin, end;  // features near[begin, end) of b
      double nearest;     // the nearest one's distance at `at`
    };
    bool valid = false;
    double margin = 0;
    std::vector<WorldPoints> at;
    std::vector<Feature> vertices, edges;
    std::vector<int> near_triangles, near_edges;
    std::vector<double> triangle_distance, edge_distance;  // each near feature's distance at `at`
    std::vector<double> moved;           // per body: its vertices' largest move from `at`, at the last lookup
    std::vector<double> standing_moved;  // per body: the same of its standing positions (infinite: not yet measured)
  };
  mutable Candidates candidates;

  double largest_move(const WorldPoints& x, size_t b) const {
    return std::sqrt((x - candidates.at[b]).rowwise().squaredNorm().maxCoeff());
  }
  /// The candidates of every pair of bodies for positions x (found again when a vertex left the
  /// margin); the solve's own pairs are picked from them. A body standing still is measured once
  /// per place it stands at (set_moving).
  const Candidates& candidates_at(const std::vector<WorldPoints>& x) const {
    Candidates& c = candidates;
    bool valid = c.valid;
    for (size_t b = 0; valid && b < bodies.size(); ++b) {
      if (moving(long(b))) c.moved[b] = largest_move(x[b], b);
      else {
        if (std::isinf(c.standing_moved[b])) c.standing_moved[b] = largest_move(x[b], b);
        c.moved[b] = c.standing_moved[b];
      }
      valid = c.moved[b] <= c.margin;
    }
    if (!valid) find_candidates(x);
    return c;
  }
  /// Whether two bodies' boxes at x, one grown by the pair's dhat, meet (pairs apart skip their
  /// candidates: two objects standing side by side, just beyond dhat), for the pairs asked
  /// about: only their bodies' boxes are computed, once each.
  class BoxesMeet {
  public:
    BoxesMeet(const Impl& s, const std::vector<WorldPoints>& x) : s_(s), x_(x), box_(x.size()), meet_(x.size() * x.size(), -1) {}
    bool operator()(long a, long b) {
      signed char& m = meet_[s_.pair_index(a, b)];
      if (m < 0) m = overlap(grown(box(a), s_.pair_distance(a, b)), box(b));
      return m;
    }

  private:
    const std::pair<Eigen::Vector3d, Eigen::Vector3d>& box(long b) {
      auto& out = box_[size_t(b)];
      if (!out) out = std::pair<Eigen::Vector3d, Eigen::Vector3d>{x_[size_t(b)].colwise().minCoeff().transpose(), x_[size_t(b)].colwise().maxCoeff().transpose()};
      return *out;
    }
    const Impl& s_;
    const std::vector<WorldPoints>& x_;
    std::vector<std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>>> box_;
    std::vector<signed char> meet_;
  };
  /// The vertex or edge v cannot be within dhat of the other body at the last lookup's x.
  bool apart(const Candidates::Feature& v) const {
    return v.nearest - candidates.moved[size_t(v.a)] - candidates.moved[size_t(v.b)] >= pair_distance(v.a, v.b);
  }

  void find_candidates(const std::vector<WorldPoints>& x) const {
    Candidates& c = candidates;
    c = Candidates{};
    c.at = x;
    c.moved.assign(bodies.size(), 0);
    for (size_t b = 0; b < bodies.size(); ++b) c.standing_moved.push_back(moving(long(b)) ? kInf : 0);
    c.margin = kInf;
    for (const ContactBody& body : bodies) c.margin = std::min(c.margin, kCandidateMargin * body.distance);
    const auto box = boxes(x, 0);
    std::vector<geometry::TriangleGrid::Boxes> triangle_boxes(bodies.size());
    std::vector<int> scratch;
    for (long b = 0; b < long(bodies.size()); ++b)
      for (long a = 0; a < long(bodies.size()); ++a) {
        if (a == b) continue;
        const double radius = pair_distance(a, b) + 2 * c.margin;
        const auto [lo, hi] = overlap_of(box[size_t(a)], box[size_t(b)], radius);
        if ((lo.array() > hi.array()).any()) continue;
        if (triangle_boxes[size_t(b)].rows() == 0) triangle_boxes[size_t(b)] = geometry::TriangleGrid::boxes_of(x[size_t(b)], bodies[size_t(b)].faces);
        const Patch near = patch(triangle_boxes[size_t(b)], lo, hi);
        if (near.triangles.empty()) continue;
        for (long i = 0; i < x[size_t(a)].rows(); ++i) {
          const Eigen::Vector3d p = x[size_t(a)].row(i).transpose();
          if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
          const size_t begin = c.near_triangles.size();
          double nearest = kInf;
          near.grid.candidates(p, p, radius, scratch);
          for (int k : scratch) {
            const int t = near.triangles[size_t(k)];
            const geometry::ClosestPoint q = geometry::closest_on_triangle(p, vertex(x, b, t, 0), vertex(x, b, t, 1), vertex(x, b, t, 2));
            const double d = (p - q.point).norm();
            if (d > radius) continue;
            c.near_triangles.push_back(t);
            c.triangle_distance.push_back(d);
            nearest = std::min(nearest, d);
          }
          if (c.near_triangles.size() > begin) c.vertices.push_back({a, i, b, begin, c.near_triangles.size(), nearest});
        }
      }
    for (long a = 0; a < long(bodies.size()); ++a)
      for (long b = a + 1; b < long(bodies.size()); ++b) {
        const double radius = pair_distance(a, b) + 2 * c.margin;
        const auto [lo, hi] = overlap_of(box[size_t(a)], box[size_t(b)], radius);
        if ((lo.array() > hi.array()).any()) continue;
        const Patch patch_b = patch(edge_boxes(x, b), lo, hi);
        if (patch_b.triangles.empty()) continue;
        const EdgeList& ea = edges[size_t(a)];
        const EdgeList& eb = edges[size_t(b)];
        for (long e = 0; e < ea.rows(); ++e) {
          const Eigen::Vector3d p0 = x[size_t(a)].row(ea(e, 0)).transpose(), p1 = x[size_t(a)].row(ea(e, 1)).transpose();
          const Eigen::Vector3d elo = p0.cwiseMin(p1), ehi = p0.cwiseMax(p1);
          if ((ehi.array() < lo.array()).any() || (elo.array() > hi.array()).any()) continue;
          const size_t begin = c.near_edges.size();
          double nearest = kInf;
          patch_b.grid.candidates(elo, ehi, radius, scratch);
          for (int k : scratch) {
            const int f = patch_b.triangles[size_t(k)];
            const Eigen::Vector3d q0 = x[size_t(b)].row(eb(f, 0)).transpose(), q1 = x[size_t(b)].row(eb(f, 1)).transpose();
            const Eigen::Vector2d st = geometry::closest_between_segments(p0, p1, q0, q1);
            const double d = (p0 + st(0) * (p1 - p0) - q0 - st(1) * (q1 - q0)).norm();
            if (d > radius) continue;
            c.near_edges.push_back(f);
            c.edge_distance.push_back(d);
            nearest = std::min(nearest, d);
          }
          if (c.near_edges.size() > begin) c.edges.push_back({a, e, b, begin, c.near_edges.size(), nearest});
        }
      }
    c.valid = true;
  }

  /// Visits every (vertex of a, nearest triangle of b != a within the pair's dhat) at x, of the
  /// pairs the solve moves (or all); stops and returns false when a distance is not positive.
  template <class Visit>
  bool for_each_contact(const std::vector<WorldPoints>& x, bool all_pairs, Visit&& visit) const {
    const Candidates& c = candidates_at(x);
    BoxesMeet meet(*this, x);
    for (const Candidates::Feature& v : c.vertices) {
      if (!counts(v.a, v.b, all_pairs) || apart(v) || !meet(v.a, v.b)) continue;
      const double dh = pair_distance(v.a, v.b);
      const Eigen::Vector3d p = x[size_t(v.a)].row(v.i).transpose();
      const double moved = c.moved[size_t(v.a)] + c.moved[size_t(v.b)];
      Nearest best;
      for (size_t k = v.begin; k < v.end; ++k) {
        if (c.triangle_distance[k] - moved >= dh) continue;  // farther than dhat still
        const int t = c.near_triangles[k];
        const geometry::ClosestPoint q = geometry::closest_on_triangle(p, vertex(x, v.b, t, 0), vertex(x, v.b, t, 1), vertex(x, v.b, t, 2));
        const double d = (p - q.point).norm();
        if (d < best.distance) best = {t, d, q};
      }
      if (!(best.distance > 0)) return false;
      if (best.distance < dh) visit(v.a, v.i, v.b, best, p);
    }
    return true;
  }

  /// The rows of the barrier at x and of friction (lagged contacts); false when surfaces touch.
  bool rows(const std::vector<WorldPoints>& x, std::vector<ContactRow>& out, double* energy, bool friction_bound = false) const {
    out.clear();
    double E = 0;
    const bool clear = for_each_contact(x, false, [&](long a, long i, long b, const Nearest& n, const Eigen::Vector3d& p) {
      const double dh = pair_distance(a, b), k = pair_stiffness(a, b), d = n.distance;
      const Eigen::Vector3d normal = (p - n.closest.point) / d;
      ContactRow row = vertex_triangle(a, i, b, n.triangle, n.closest.barycentric);
      E += k * contact::barrier(d, dh);
      row.g = k * contact::barrier_slope(d, dh) * normal;
      row.H = k * contact::barrier_curvature(d, dh) * (normal * normal.transpose());
      out.push_back(row);
    });
    if (!clear) return false;
    const bool edges_clear = for_each_edge_contact(
        x, false, [&](long a, long e, long b, long f, const Eigen::Vector2d& st, double d, const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
          const double dh = pair_distance(a, b), k = pair_stiffness(a, b);
          const Eigen::Vector3d normal = (p - q) / d;
          ContactRow row = edge_edge(a, e, b, f, st);
          E += k * contact::barrier(d, dh);
          row.g = k * contact::barrier_slope(d, dh) * normal;
          row.H = k * contact::barrier_curvature(d, dh) * (normal * normal.transpose());
          out.push_back(row);
        });
    if (!edges_clear) return false;
    for (const Lagged& l : lagged) {
      if (!counts(l.at.a, l.at.b, false)) continue;
      Eigen::Vector3d xi = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        xi += l.at.wa(k) * x[size_t(l.at.a)].row(l.at.va[size_t(k)]).transpose();
        c += l.at.wb(k) * x[size_t(l.at.b)].row(l.at.vb[size_t(k)]).transpose();
      }
      const Eigen::Vector2d u = l.tangent.transpose() * ((xi - l.x0) - (c - l.c0));
      const contact::SlipPotential f = contact::slip_potential(u, l.eps, friction_bound);
      const double scale = friction[pair_index(l.at.a, l.at.b)] * l.normal_force;
      E += scale * f.value;
      ContactRow row = l.at;
      row.g = scale * (l.tangent * f.gradient);
      row.H = scale * (l.tangent * f.hessian * l.tangent.transpose());
      out.push_back(row);
    }
    if (energy) *energy = E;
    return true;
  }

  ContactRow vertex_triangle(long a, long i, long b, long t, const Eigen::Vector3d& beta) const {
    ContactRow r;
    r.a = a, r.b = b;
    r.va = {i, i, i};
    r.wa = Eigen::Vector3d(1, 0, 0);
    for (int k = 0; k < 3; ++k) r.vb[size_t(k)] = bodies[size_t(b)].faces(t, k);
    r.wb = beta;
    return r;
  }

  /// The row of the points at parameters st of edge e of body a and edge f of body b.
  ContactRow edge_edge(long a, long e, long b, long f, const Eigen::Vector2d& st) const {
    ContactRow r;
    r.a = a, r.b = b;
    r.va = {edges[size_t(a)](e, 0), edges[size_t(a)](e, 1), 0};
    r.wa = Eigen::Vector3d(1 - st(0), st(0), 0);
    r.vb = {edges[size_t(b)](f, 0), edges[size_t(b)](f, 1), 0};
    r.wb = Eigen::Vector3d(1 - st(1), st(1), 0);
    return r;
  }

  /// Visits every pair of edges (one of a, one of b, a < b) closer than the pair's dhat at x, of
  /// the pairs the solve moves (or all), with the closest points' parameters; false when two
  /// edges touch.
  template <class Visit>
  bool for_each_edge_contact(const std::vector<WorldPoints>& x, bool all_pairs, Visit&& visit) const {
    const Candidates& c = candidates_at(x);
    BoxesMeet meet(*this, x);
    for (const Candidates::Feature& edge : c.edges) {
      const long a = edge.a, e = edge.i, b = edge.b;
      if (!counts(a, b, all_pairs) || apart(edge) || !meet(a, b)) continue;
      const double dh = pair_distance(a, b);
      const EdgeList& ea = edges[size_t(a)];
      const EdgeList& eb = edges[size_t(b)];
      const Eigen::Vector3d p0 = x[size_t(a)].row(ea(e, 0)).transpose(), p1 = x[size_t(a)].row(ea(e, 1)).transpose();
      const double moved = c.moved[size_t(a)] + c.moved[size_t(b)];
      for (size_t k = edge.begin; k < edge.end; ++k) {
        if (c.edge_distance[k] - moved >= dh) continue;  // farther than dhat still
        const long f = c.near_edges[k];
        const Eigen::Vector3d q0 = x[size_t(b)].row(eb(f, 0)).transpose(), q1 = x[size_t(b)].row(eb(f, 1)).transpose();
        // closest points inside both edges only: at an endpoint the contact is a vertex's, which
        // the vertex-triangle terms hold
        const Eigen::Vector2d st = geometry::closest_between_segments(p0, p1, q0, q1);
        if (st(0) <= 0 || st(0) >= 1 || st(1) <= 0 || st(1) >= 1) continue;
        const Eigen::Vector3d p = p0 + st(0) * (p1 - p0), q = q0 + st(1) * (q1 - q0);
        const double d = (p - q).norm();
        if (!(d > 0)) return false;
        if (d < dh) visit(a, e, b, f, st, d, p, q);
      }
    }
    return true;
  }

  geometry::TriangleGrid::Boxes edge_boxes(const std::vector<WorldPoints>& x, long b) const {
    const EdgeList& e = edges[size_t(b)];
    geometry::TriangleGrid::Boxes out(e.rows(), 6);
    for (long k = 0; k < e.rows(); ++k) {
      const Eigen::Vector3d p = x[size_t(b)].row(e(k, 0)).transpose(), q = x[size_t(b)].row(e(k, 1)).transpose();
      out.row(k) << p.cwiseMin(q).transpose(), p.cwiseMax(q).transpose();
    }
    return out;
  }

  /// Adds the rows' gradients and Hessians to the joint ones, pair of bodies by pair
  /// (contact_point_pairs.hpp: dE/dZ_b = R_b^T g u_b^T per row, u_b its point's map on body b's
  /// handles; the Hessian summed over the rows or over their vertices, whichever is cheaper).
  void assemble(const std::vector<ContactRow>& rows, HandleMatrix* gradient, eigen::BlockSparseMatrix* hessian) const {
    if (rows.empty()) return;
    if (!gradient && !hessian) return;
    // per unordered pair of bodies: a row read from the other side (y -> -y, the same H, g -> -g)
    // joins the pair's other rows, so each pair's Hessian blocks take one set of products
    std::vector<ContactRow> sided(rows);
    std::vector<std::vector<size_t>> pairs(bodies.size() * bodies.size());
    for (size_t j = 0; j < sided.size(); ++j) {
      ContactRow& r = sided[j];
      if (r.a > r.b) std::swap(r.a, r.b), std::swap(r.va, r.vb), std::swap(r.wa, r.wb), r.g = -r.g;
      pairs[pair_index(r.a, r.b)].push_back(j);
    }
    for (size_t pi = 0; pi < pairs.size(); ++pi) {
      if (pairs[pi].empty()) continue;
      const long A = long(pi / bodies.size()), B = long(pi % bodies.size());
      const ContactBody &ba = bodies[size_t(A)], &bb = bodies[size_t(B)];
      const contact::PairSide first{ba.vertices.a, ba.placement.linear()}, second{bb.vertices.a, bb.placement.linear()};
      if (gradient && (moving(A) || moving(B)))
        contact::add_pair_gradient(first, second, sided, pairs[pi], gradient->middleCols(ba.offset, ba.vertices.a.rows()),
                                   gradient->middleCols(bb.offset, bb.vertices.a.rows()));
      if (!hessian) continue;
      // the blocks of the moving bodies (a body standing still has no part)
      const long pa = part_of(A), pb = part_of(B);
      MatrixX* Haa = pa >= 0 ? &hessian->diagonal(pa) : nullptr;
      MatrixX* Hbb = pb >= 0 ? &hessian->diagonal(pb) : nullptr;
      MatrixX* Hab = pa < 0 || pb < 0 ? nullptr : pa < pb ? &hessian->coupling(pa, pb) : &hessian->coupling(pb, pa);
      contact::add_pair_hessian(first, second, sided, pairs[pi], Haa, Hbb, Hab, pa > pb);
    }
  }

  /// ObjectContactTerm::stiffen at positions x, of the pairs the solve moves (or all).
  bool stiffen(const std::vector<WorldPoints>& x, bool all_pairs) {
    // IPC's adaptive kappa (Li et al. 2020 section 4.3): near the wall the barrier's force goes as
    // kappa / gap, so a pair whose gap fell below a tenth of dhat gets the factor that restores that
    // gap under the same force (the ratio of the two gaps, at least 2). A load on a few vertices
    // (a cow landing on a hoof) otherwise settles at gaps so small that the CCD of any sliding
    // along them cuts every Newton step to a fraction of a percent (docs/simulation.md)
    std::vector<double> lowest(boost.size(), kInf);
    for_each_contact(x, all_pairs, [&](long a, long, long b, const Nearest& n, const Eigen::Vector3d&) {
      double& l = lowest[pair_index(a, b)];
      l = std::min(l, n.distance);
    });
    bool changed = false;
    for (long a = 0; a < long(bodies.size()); ++a)
      for (long b = a + 1; b < long(bodies.size()); ++b) {
        const size_t k = pair_index(a, b);
        const double kept = kKeptGap * pair_distance(a, b);
        if (lowest[k] < kept && boost[k] < kMostBoost) {
          boost[k] = std::min(kMostBoost, boost[k] * std::max(2.0, kept / lowest[k]));
          changed = true;
        }
      }
    return changed;
  }
};

ObjectContactTerm::ObjectContactTerm(std::vector<ContactBody> bodies, double friction, const HandleMatrix& Z)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  require(friction >= 0 && std::isfinite(friction), "contact.friction must be >= 0");
  for (const ContactBody& b : bodies) {
    require(b.vertices.size() > 0 && b.faces.rows() > 0, b.name + ": contact needs a surface with triangles");
    require(b.stiffness > 0 && b.distance > 0 && std::isfinite(b.stiffness) && std::isfinite(b.distance),
            b.name + ": the contact stiffness and distance must be positive");
    require(friction == 0 || b.slip_velocity > 0, b.name + ": friction needs a positive slip velocity");
    require(b.faces.minCoeff() >= 0 && b.faces.maxCoeff() < b.vertices.size(), b.name + ": a contact triangle names a missing vertex");
    require(b.offset >= 0 && b.offset + b.vertices.a.rows() <= Z.cols(), b.name + ": its handles lie outside the joint state");
  }
  s.bodies = std::move(bodies);
  s.boost.assign(s.bodies.size() * s.bodies.size(), 1.0);
  s.friction.assign(s.bodies.size() * s.bodies.size(), friction);
  for (const ContactBody& b : s.bodies) {
    s.a_transposed.push_back(b.vertices.a.transpose());
    std::set<std::pair<int, int>> unique;
    for (long t = 0; t < b.faces.rows(); ++t)
      for (int k = 0; k < 3; ++k) {
        const int u = b.faces(t, k), v = b.faces(t, (k + 1) % 3);
        if (u != v) unique.emplace(std::min(u, v), std::max(u, v));
      }
    Impl::EdgeList e(long(unique.size()), 2);
    long row = 0;
    for (const auto& [u, v] : unique) e.row(row++) << u, v;
    s.edges.push_back(std::move(e));
  }
  // no vertex may start on another object or inside a closed one (winding number)
  const std::vector<WorldPoints> x = s.positions(Z);
  const auto box = s.boxes(x, 0);
  std::vector<int> scratch;
  for (long b = 0; b < long(s.bodies.size()); ++b) {
    Impl::Patch grid;  // of b's triangles, once another body's box nears b's
    for (long a = 0; a < long(s.bodies.size()); ++a) {
      if (a == b || !Impl::overlap(Impl::grown(box[size_t(a)], s.pair_distance(a, b)), box[size_t(b)])) continue;
      if (grid.triangles.empty())
        grid = Impl::patch(geometry::TriangleGrid::boxes_of(x[size_t(b)], s.bodies[size_t(b)].faces), Eigen::Vector3d::Constant(-kInf),
                           Eigen::Vector3d::Constant(kInf));
      for (long i = 0; i < x[size_t(a)].rows(); ++i) {
        const Eigen::Vector3d p = x[size_t(a)].row(i).transpose();
        const double d = s.nearest(x, b, grid, p, s.pair_distance(a, b), scratch).distance;
        double winding = 0;
        if (s.bodies[size_t(b)].closed && (p.array() >= box[size_t(b)].first.array()).all() &&
            (p.array() <= box[size_t(b)].second.array()).all())
          for (long t = 0; t < s.bodies[size_t(b)].faces.rows(); ++t)
            winding += geometry::solid_angle(p, s.vertex(x, b, t, 0), s.vertex(x, b, t, 1), s.vertex(x, b, t, 2));
        const bool inside = std::abs(winding) > 2 * M_PI;
        if (!(d > kTouching * s.pair_distance(a, b)) || inside) {
          std::ostringstream msg;
          msg << s.bodies[size_t(a)].name << " starts " << (inside ? "inside " : "touching ") << s.bodies[size_t(b)].name
              << ": its surface point (" << p.x() << ", " << p.y() << ", " << p.z() << ") (world) is "
              << (inside ? "inside it" : "on it") << "; move one of them apart (contact needs a gap of at least a thousandth of the barrier distance at the start)";
          throw Error(msg.str());
        }
      }
    }
  }
  begin_step(Z, 0);
}

ObjectContactTerm::ObjectContactTerm(ObjectContactTerm&&) noexcept = default;
ObjectContactTerm& ObjectContactTerm::operator=(ObjectContactTerm&&) noexcept = default;
ObjectContactTerm::~ObjectContactTerm() = default;

long ObjectContactTerm::bodies() const { return long(impl_->bodies.size()); }

bool ObjectContactTerm::stiffen(const HandleMatrix& Z) { return impl_->stiffen(impl_->positions(Z), false); }

void ObjectContactTerm::set_friction(long a, long b, double mu) {
  Impl& s = *impl_;
  const long n = long(s.bodies.size());
  require(a >= 0 && b >= 0 && a < n && b < n && a != b, "contact friction: a pair of two different objects of the world");
  require(mu >= 0 && std::isfinite(mu), "contact friction of " + s.bodies[size_t(a)].name + " and " + s.bodies[size_t(b)].name +
                                            " must be finite and >= 0");
  require(mu == 0 || (s.bodies[size_t(a)].slip_velocity > 0 && s.bodies[size_t(b)].slip_velocity > 0),
          "contact friction of " + s.bodies[size_t(a)].name + " and " + s.bodies[size_t(b)].name + " needs a positive slip velocity");
  s.friction[s.pair_index(a, b)] = mu;
}

void ObjectContactTerm::set_moving(const std::vector<long>& moving, const HandleMatrix& Z) {
  Impl& s = *impl_;
  s.part.clear();
  if (moving.empty()) return;
  std::vector<long> part(s.bodies.size(), -1);
  for (size_t k = 0; k < moving.size(); ++k) {
    require(moving[k] >= 0 && moving[k] < long(s.bodies.size()) && part[size_t(moving[k])] < 0,
            "object contact: moving bodies must be distinct objects of the world");
    part[size_t(moving[k])] = long(k);
  }
  s.standing.resize(s.bodies.size());
  s.standing_at.resize(s.bodies.size());
  for (size_t b = 0; b < s.bodies.size(); ++b) {
    const ContactBody& body = s.bodies[b];
    const auto handles = Z.middleCols(body.offset, body.vertices.a.rows());
    if (s.standing[b].rows() == body.vertices.rest.rows() && s.standing_at[b] == handles) continue;
    s.standing[b] = s.body_positions(b, Z);
    s.standing_at[b] = handles;
    if (s.candidates.valid) s.candidates.standing_moved[b] = kInf;  // measured where it stands now
  }
  s.part = std::move(part);
}

std::vector<std::pair<long, long>> ObjectContactTerm::near_pairs(const HandleMatrix& Z0, const HandleMatrix& Z1) const {
  const Impl& s = *impl_;
  const auto box0 = s.boxes(s.positions(Z0), 0), box1 = s.boxes(s.positions(Z1), 0);
  std::vector<std::pair<long, long>> out;
  for (long a = 0; a < long(s.bodies.size()); ++a)
    for (long b = a + 1; b < long(s.bodies.size()); ++b) {
      const double dh = s.pair_distance(a, b);
      const std::pair<Eigen::Vector3d, Eigen::Vector3d> swept_a{box0[size_t(a)].first.cwiseMin(box1[size_t(a)].first).array() - dh,
                                                              box0[size_t(a)].second.cwiseMax(box1[size_t(a)].second).array() + dh};
      const std::pair<Eigen::Vector3d, Eigen::Vector3d> swept_b{box0[size_t(b)].first.cwiseMin(box1[size_t(b)].first),
                                                              box0[size_t(b)].second.cwiseMax(box1[size_t(b)].second)};
      if (Impl::overlap(swept_a, swept_b)) out.push_back({a, b});
    }
  return out;
}

void ObjectContactTerm::begin_step(const HandleMatrix& Z, double time_step) {
  Impl& s = *impl_;
  s.lagged.clear();
  if (!(time_step > 0)) return;
  const std::vector<WorldPoints> x = s.positions(Z);
  s.stiffen(x, true);
  if (!(*std::max_element(s.friction.begin(), s.friction.end()) > 0)) return;
  // every barrier contact, vertex-triangle and edge-edge, carries friction on its normal force
  const auto lag = [&](const ContactRow& at, double d, const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
    const long a = at.a, b = at.b;
    if (!(s.friction[s.pair_index(a, b)] > 0)) return;
    Lagged l;
    l.at = at;
    l.normal_force = -s.pair_stiffness(a, b) * contact::barrier_slope(d, s.pair_distance(a, b));
    l.eps = std::min(s.bodies[size_t(a)].slip_velocity, s.bodies[size_t(b)].slip_velocity) * time_step;
    const Eigen::Vector3d normal = (p - q) / d;
    const Eigen::Vector3d helper = std::abs(normal.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    l.tangent.col(0) = normal.cross(helper).normalized();
    l.tangent.col(1) = normal.cross(l.tangent.col(0));
    l.x0 = p;
    l.c0 = q;
    s.lagged.push_back(l);
  };
  s.for_each_contact(x, true, [&](long a, long i, long b, const Nearest& n, const Eigen::Vector3d& p) {
    lag(s.vertex_triangle(a, i, b, n.triangle, n.closest.barycentric), n.distance, p, n.closest.point);
  });
  s.for_each_edge_contact(x, true, [&](long a, long e, long b, long f, const Eigen::Vector2d& st, double d, const Eigen::Vector3d& p,
                                       const Eigen::Vector3d& q) { lag(s.edge_edge(a, e, b, f, st), d, p, q); });
}

double ObjectContactTerm::evaluate(const HandleMatrix& Z, HandleMatrix* gradient, eigen::BlockSparseMatrix* hessian,
                                   bool friction_bound) const {
  const Impl& s = *impl_;
  std::vector<ContactRow> rows;
  double E = 0;
  if (!s.rows(s.positions(Z), rows, &E, friction_bound)) return kInf;
  s.assemble(rows, gradient, hessian);
  return E;
}

bool ObjectContactTerm::rubbing() const {
  const Impl& s = *impl_;
  return std::any_of(s.lagged.begin(), s.lagged.end(), [&s](const Lagged& l) {
    return s.counts(l.at.a, l.at.b, false) && l.normal_force > 0 && s.friction[s.pair_index(l.at.a, l.at.b)] > 0;
  });
}

double ObjectContactTerm::max_step(const HandleMatrix& Z, const HandleMatrix& D) const {
  const Impl& s = *impl_;
  const std::vector<WorldPoints> x = s.positions(Z), dx = s.moves(D);
  // swept boxes of bodies and of each body's triangles over the whole step
  std::vector<WorldPoints> x1(x.size());
  for (size_t b = 0; b < x.size(); ++b) x1[b] = x[b] + dx[b];
  const auto box0 = s.boxes(x, 0), box1 = s.boxes(x1, 0);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> swept(x.size());
  for (size_t b = 0; b < x.size(); ++b) swept[b] = {box0[b].first.cwiseMin(box1[b].first), box0[b].second.cwiseMax(box1[b].second)};
  double alpha = 1;
  // vertex i of a against triangle t of b, and edge e of a against edge f of b: alpha shrunk to
  // keep their distance above the floor over the part of the step not yet excluded; false when
  // the two touch at Z
  const auto vertex_triangle = [&](long a, long i, long b, long t) {
    const ContactBody& body = s.bodies[size_t(b)];
    const Eigen::Vector3d p = x[size_t(a)].row(i).transpose(), dp = dx[size_t(a)].row(i).transpose();
    geometry::MovingHull<1> point;
    geometry::MovingHull<3> triangle;
    point.at[0] = p;
    point.move[0] = alpha * dp;
    for (int c = 0; c < 3; ++c) {
      triangle.at[size_t(c)] = s.vertex(x, b, t, c);
      triangle.move[size_t(c)] = alpha * dx[size_t(b)].row(body.faces(t, c)).transpose();
    }
    const auto closest = [&](double at) {
      const Eigen::Vector3d q = point.vertex(0, at);
      return std::pair{q, geometry::closest_on_triangle(q, triangle.vertex(0, at), triangle.vertex(1, at), triangle.vertex(2, at)).point};
    };
    const auto [on_point, on_triangle] = closest(0);
    const double d0 = (on_point - on_triangle).norm();
    if (!(d0 > 0)) return false;
    const double floor_gap = contact::floor_gap(d0, s.pair_distance(a, b));
    const auto& [v, dv] = triangle;
    alpha *= geometry::conservative_advance(point, triangle, closest, floor_gap, [&] {
      return geometry::plane_advance(p - v[0], point.move[0] - dv[0], v[1] - v[0], dv[1] - dv[0], v[2] - v[0], dv[2] - dv[0], floor_gap);
    });
    return true;
  };
  const auto edge_edge = [&](long a, long e, long b, long f) {
    const Impl::EdgeList &ea = s.edges[size_t(a)], &eb = s.edges[size_t(b)];
    geometry::MovingHull<2> edge, other;
    for (int c = 0; c < 2; ++c) {
      edge.at[size_t(c)] = x[size_t(a)].row(ea(e, c)).transpose();
      edge.move[size_t(c)] = alpha * dx[size_t(a)].row(ea(e, c)).transpose();
      other.at[size_t(c)] = x[size_t(b)].row(eb(f, c)).transpose();
      other.move[size_t(c)] = alpha * dx[size_t(b)].row(eb(f, c)).transpose();
    }
    const auto closest = [&](double at) {
      const Eigen::Vector3d a0 = edge.vertex(0, at), a1 = edge.vertex(1, at), b0 = other.vertex(0, at), b1 = other.vertex(1, at);
      const Eigen::Vector2d st = geometry::closest_between_segments(a0, a1, b0, b1);
      return std::pair<Eigen::Vector3d, Eigen::Vector3d>{a0 + st(0) * (a1 - a0), b0 + st(1) * (b1 - b0)};
    };
    const auto [on_edge, on_other] = closest(0);
    const double d0 = (on_edge - on_other).norm();
    if (!(d0 > 0)) return false;
    const double floor_gap = contact::floor_gap(d0, s.pair_distance(a, b));
    const auto &[p, dp] = edge;
    const auto &[q, dq] = other;
    alpha *= geometry::conservative_advance(edge, other, closest, floor_gap, [&] {
      return geometry::plane_advance(q[0] - p[0], dq[0] - dp[0], p[1] - p[0], dp[1] - dp[0], q[1] - q[0], dq[1] - dq[0], floor_gap);
    });
    return true;
  };
  // A short step needs only the kept candidates (Impl::Candidates): a feature pair outside them
  // is farther than dhat + 2 margin - (both bodies' moves since), and closes at most by both
  // bodies' largest moves along the step, so it stays above the floor (at most kKeptGap dhat)
  // while those four moves sum to at most 2 margin + (1 - kKeptGap) dhat; and a candidate pair
  // that stays above kKeptGap dhat so, or whose swept boxes do not meet, is skipped. Longer
  // steps sweep the boxes of the pair's overlap.
  const Impl::Candidates& kept = s.candidates_at(x);
  std::vector<double> reach(x.size(), 0);  // per body: its vertices' largest move along the step
  for (size_t b = 0; b < x.size(); ++b)
    if (s.moving(long(b)) && dx[b].rows() > 0) reach[b] = std::sqrt(dx[b].rowwise().squaredNorm().maxCoeff());
  const auto closes = [&](long a, long b) { return kept.moved[size_t(a)] + kept.moved[size_t(b)] + reach[size_t(a)] + reach[size_t(b)]; };
  const auto short_step = [&](long a, long b) {
    return closes(a, b) <= 2 * kept.margin + (1 - contact::kKeptGap) * s.pair_distance(a, b);
  };
  const auto stays_apart = [&](double distance, long a, long b) {
    return distance - closes(a, b) >= contact::kKeptGap * s.pair_distance(a, b);
  };
  // the swept boxes of points (of body b, vertices v) over the whole step
  const auto swept_box = [&](long b, std::initializer_list<long> v) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = -lo;
    for (long i : v) {
      const Eigen::Vector3d p = x[size_t(b)].row(i).transpose(), q = x1[size_t(b)].row(i).transpose();
      lo = lo.cwiseMin(p).cwiseMin(q), hi = hi.cwiseMax(p).cwiseMax(q);
    }
    return std::pair{lo, hi};
  };
  const auto sweeps_meet = [&](long a, long b) { return Impl::overlap(swept[size_t(a)], swept[size_t(b)]); };
  for (const Impl::Candidates::Feature& v : kept.vertices) {
    if (!s.counts(v.a, v.b, false) || !short_step(v.a, v.b) || !sweeps_meet(v.a, v.b) || stays_apart(v.nearest, v.a, v.b)) continue;
    const auto point = swept_box(v.a, {v.i});
    for (size_t k = v.begin; k < v.end; ++k) {
      const int t = kept.near_triangles[k];
      const auto& f = s.bodies[size_t(v.b)].faces;
      if (stays_apart(kept.triangle_distance[k], v.a, v.b) || !Impl::overlap(point, swept_box(v.b, {f(t, 0), f(t, 1), f(t, 2)}))) continue;
      if (!vertex_triangle(v.a, v.i, v.b, t)) return 0;
    }
  }
  for (const Impl::Candidates::Feature& v : kept.edges) {
    if (!s.counts(v.a, v.b, false) || !short_step(v.a, v.b) || !sweeps_meet(v.a, v.b) || stays_apart(v.nearest, v.a, v.b)) continue;
    const Impl::EdgeList &ea = s.edges[size_t(v.a)], &eb = s.edges[size_t(v.b)];
    const auto edge = swept_box(v.a, {ea(v.i, 0), ea(v.i, 1)});
    for (size_t k = v.begin; k < v.end; ++k) {
      const int f = kept.near_edges[k];
      if (stays_apart(kept.edge_distance[k], v.a, v.b) || !Impl::overlap(edge, swept_box(v.b, {eb(f, 0), eb(f, 1)}))) continue;
      if (!edge_edge(v.a, v.i, v.b, f)) return 0;
    }
  }
  std::vector<int> tri;
  for (long b = 0; b < long(s.bodies.size()); ++b) {
    const ContactBody& body = s.bodies[size_t(b)];
    geometry::TriangleGrid::Boxes swept_boxes;
    for (long a = 0; a < long(s.bodies.size()); ++a) {
      if (a == b || !s.counts(a, b, false) || short_step(a, b)) continue;
      const auto [lo_ab, hi_ab] = Impl::overlap_of(swept[size_t(a)], swept[size_t(b)], 0);
      if ((lo_ab.array() > hi_ab.array()).any()) continue;
      if (swept_boxes.rows() == 0) {
        swept_boxes = geometry::TriangleGrid::boxes_of(x[size_t(b)], body.faces);
        const geometry::TriangleGrid::Boxes end = geometry::TriangleGrid::boxes_of(x1[size_t(b)], body.faces);
        swept_boxes.leftCols<3>() = swept_boxes.leftCols<3>().cwiseMin(end.leftCols<3>());
        swept_boxes.rightCols<3>() = swept_boxes.rightCols<3>().cwiseMax(end.rightCols<3>());
      }
      const Impl::Patch near = Impl::patch(swept_boxes, lo_ab, hi_ab);
      if (near.triangles.empty()) continue;
      for (long i = 0; i < x[size_t(a)].rows(); ++i) {
        const Eigen::Vector3d p = x[size_t(a)].row(i).transpose(), dp = dx[size_t(a)].row(i).transpose();
        const Eigen::Vector3d lo = p.cwiseMin(p + dp), hi = p.cwiseMax(p + dp);
        if ((hi.array() < lo_ab.array()).any() || (lo.array() > hi_ab.array()).any()) continue;
        near.grid.candidates(lo, hi, 0, tri);
        for (int k : tri) {
          const int t = near.triangles[size_t(k)];
          // the swept boxes of the vertex and the triangle apart: they cannot meet in this step
          if ((hi.array() < swept_boxes.row(t).head<3>().transpose().array()).any() ||
              (lo.array() > swept_boxes.row(t).tail<3>().transpose().array()).any())
            continue;
          if (!vertex_triangle(a, i, b, t)) return 0;
        }
      }
    }
  }
  // edges against edges, each pair of objects once
  for (long a = 0; a < long(s.bodies.size()); ++a)
    for (long b = a + 1; b < long(s.bodies.size()); ++b) {
      if (!s.counts(a, b, false) || short_step(a, b)) continue;
      const auto [lo_ab, hi_ab] = Impl::overlap_of(swept[size_t(a)], swept[size_t(b)], 0);
      if ((lo_ab.array() > hi_ab.array()).any()) continue;
      geometry::TriangleGrid::Boxes swept_b = s.edge_boxes(x, b);
      {
        const geometry::TriangleGrid::Boxes end = s.edge_boxes(x1, b);
        swept_b.leftCols<3>() = swept_b.leftCols<3>().cwiseMin(end.leftCols<3>());
        swept_b.rightCols<3>() = swept_b.rightCols<3>().cwiseMax(end.rightCols<3>());
      }
      const Impl::Patch near = Impl::patch(swept_b, lo_ab, hi_ab);
      if (near.triangles.empty()) continue;
      const Impl::EdgeList& ea = s.edges[size_t(a)];
      for (long e = 0; e < ea.rows(); ++e) {
        const Eigen::Vector3d p0 = x[size_t(a)].row(ea(e, 0)).transpose(), p1 = x[size_t(a)].row(ea(e, 1)).transpose();
        const Eigen::Vector3d q0 = p0 + alpha * dx[size_t(a)].row(ea(e, 0)).transpose(), q1 = p1 + alpha * dx[size_t(a)].row(ea(e, 1)).transpose();
        const Eigen::Vector3d lo = p0.cwiseMin(p1).cwiseMin(q0).cwiseMin(q1), hi = p0.cwiseMax(p1).cwiseMax(q0).cwiseMax(q1);
        if ((hi.array() < lo_ab.array()).any() || (lo.array() > hi_ab.array()).any()) continue;
        near.grid.candidates(lo, hi, 0, tri);
        for (int k : tri) {
          const int f = near.triangles[size_t(k)];
          if ((hi.array() < swept_b.row(f).head<3>().transpose().array()).any() ||
              (lo.array() > swept_b.row(f).tail<3>().transpose().array()).any())
            continue;
          if (!edge_edge(a, e, b, f)) return 0;
        }
      }
    }
  return alpha;
}

Eigen::Vector3d ObjectContactTerm::force_on(long body, const HandleMatrix& Z) const {
  const Impl& s = *impl_;
  require(body >= 0 && body < long(s.bodies.size()), "contact force: no object " + std::to_string(body));
  std::vector<ContactRow> rows;
  if (!s.rows(s.positions(Z), rows, nullptr)) return Eigen::Vector3d::Constant(kInf);
  // the energy's gradient in y = x - c is the force on the triangle's body; minus it on the vertex's
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  for (const ContactRow& r : rows) {
    if (r.a == body) total -= r.g;
    if (r.b == body) total += r.g;
  }
  return total;
}

double ObjectContactTerm::lowest_gap(const HandleMatrix& Z) const {
  const Impl& s = *impl_;
  const std::vector<WorldPoints> x = s.positions(Z);
  double size = 0;
  for (const WorldPoints& p : x) size = std::max(size, (p.colwise().maxCoeff() - p.colwise().minCoeff()).norm());
  const double radius = 0.1 * size;
  double lowest = radius;
  const auto box = s.boxes(x, radius);
  std::vector<int> scratch;
  for (long b = 0; b < long(s.bodies.size()); ++b) {
    const Impl::Patch grid = Impl::patch(geometry::TriangleGrid::boxes_of(x[size_t(b)], s.bodies[size_t(b)].faces),
                                         Eigen::Vector3d::Constant(-kInf), Eigen::Vector3d::Constant(kInf));
    for (long a = 0; a < long(s.bodies.size()); ++a) {
      if (a == b || !Impl::overlap(box[size_t(a)], box[size_t(b)])) continue;
      for (long i = 0; i < x[size_t(a)].rows(); ++i)
        lowest = std::min(lowest, s.nearest(x, b, grid, x[size_t(a)].row(i).transpose(), radius, scratch).distance);
    }
  }
  return lowest;
}

}  // namespace freeform::sim
