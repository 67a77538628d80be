// The mode build's stages, each alone (modes/underresolved_kernels, mode_spectrum, spurious_modes).
#include "test_support.hpp"

#include "freeform/geometry/mesh_solid.hpp"
#include "freeform/modes/mode_spectrum.hpp"
#include "freeform/modes/spurious_modes.hpp"
#include "freeform/modes/underresolved_kernels.hpp"

using namespace freeform;

// Nodes whose support only grazes the body (a grid that starts 2.3 h_k before a box, support
// radius 2.5 h_k: a sliver 0.2 h_k deep) are dropped; the nodes inside the body never are.
TEST(BuildStages, OnlyNodesGrazingTheBodyAreUnderresolved) {
  geometry::BoxSolid box(Eigen::Vector3d::Zero(), {2, 1, 1});
  const double h = 0.25;
  const auto q = quadrature::build_grid_quadrature(box, {h / 4, 4});
  std::vector<Eigen::Vector3d> nodes;
  for (double x = -2.3 * h; x <= 2 + h + 1e-9; x += h)
    for (double y = -h; y <= 1 + h + 1e-9; y += h)
      for (double z = -h; z <= 1 + h + 1e-9; z += h) nodes.emplace_back(x, y, z);
  Points centres(long(nodes.size()), 3);
  for (size_t k = 0; k < nodes.size(); ++k) centres.row(long(k)) = nodes[k].transpose();
  const rkpm::KernelSet kernels(centres, VectorX::Constant(centres.rows(), 2.5 * h), h);
  const auto basis = rkpm::evaluate_rkpm_basis(kernels, q.points);
  const auto keep = modes::resolved_kernels(basis, q.volumes, h / 4);
  long inside = 0, dropped_inside = 0;
  for (long k = 0; k < kernels.size(); ++k) {
    const Eigen::Vector3d c = kernels.centres().row(k).transpose();
    const bool in = (c.array() > -1e-12).all() && (c.array() < Eigen::Array3d(2, 1, 1) + 1e-12).all();
    inside += in;
    dropped_inside += in && !keep[size_t(k)];
  }
  EXPECT_GT(inside, 0);
  EXPECT_EQ(dropped_inside, 0);
  long grazing = 0;
  for (long k = 0; k < kernels.size(); ++k) grazing += !keep[size_t(k)] && kernels.centres()(k, 0) < -2.2 * h;
  // a much coarser quadrature resolves less: the dropped set can only grow
  const auto coarse = modes::resolved_kernels(basis, q.volumes, 4 * h);
  long dropped = 0, dropped_coarse = 0;
  for (size_t k = 0; k < keep.size(); ++k) {
    dropped += !keep[k];
    dropped_coarse += !coarse[k];
    if (!keep[k]) EXPECT_FALSE(coarse[k]) << k;
  }
  std::printf("dropped %ld of %ld at h_q = h_k / 4, %ld at 4 h_k\n", dropped, long(keep.size()), dropped_coarse);
  EXPECT_GT(dropped_coarse, dropped);
  EXPECT_GT(grazing, 0);
  EXPECT_EQ(grazing, dropped);  // the grazing layer, and only it
}

TEST(BuildStages, SpuriousModesAreZeroEigenvaluesBeyondTheExpected) {
  SparseMatrix H(3, 3), M(3, 3);
  H.insert(0, 0) = 1e4, H.insert(1, 1) = 1e4, H.insert(2, 2) = 1e4;
  M.insert(0, 0) = 1, M.insert(1, 1) = 1, M.insert(2, 2) = 1;
  VectorX lambda(4);
  lambda << 1e-12, -3e-9, 2.0, 5.0;  // top = 1e4: zero means below 1e-7
  EXPECT_EQ(modes::count_spurious_modes(H, M, lambda, 1), 1);  // free: one zero expected
  EXPECT_EQ(modes::count_spurious_modes(H, M, lambda, 0), 2);  // boundary-aware: none expected
  lambda(1) = 1.0;
  EXPECT_EQ(modes::count_spurious_modes(H, M, lambda, 1), 0);
}

// (lambda + 4 mu) / rho / L^2 for one material, whatever the point volumes
TEST(BuildStages, SpectrumScaleIsTheWaveSpeedOverTheLengthSquared) {
  const material::Material m{5e6, 0.45, 1000};
  VectorX volumes(3);
  volumes << 0.1, 0.2, 0.7;
  const double c2 = (m.lambda() + 4 * m.mu()) / m.density;
  EXPECT_NEAR(modes::spectrum_scale(volumes * (m.lambda() + 4 * m.mu()), volumes * m.density, 5.0), c2 / 25, 1e-12 * c2);
}

// A body of two boxes 1 m apart (farther than two kernel radii: no kernel reaches both) has two zero-energy modes when free (each box moves rigidly on its
// own) and one when a held region reaches one box: neither is a sign of under-integration, so
// the build neither warns nor refines its quadrature (it did both, 30x slower, on a splat of
// three separate parts)
TEST(BuildStages, SeparatePartsAreFreeModesNotSpuriousOnes) {
  // two closed boxes, 8 corners and 12 outward triangles each
  geometry::TriangleMesh two;
  two.V.resize(16, 3);
  two.F.resize(24, 3);
  const int faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                            {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (int b = 0; b < 2; ++b) {
    for (int c = 0; c < 8; ++c) two.V.row(8 * b + c) << 2.0 * b + (c & 1), 0.5 * ((c >> 1) & 1), 0.5 * ((c >> 2) & 1);
    for (int f = 0; f < 12; ++f) two.F.row(12 * b + f) << 8 * b + faces[f][0], 8 * b + faces[f][1], 8 * b + faces[f][2];
  }
  const auto solid = geometry::make_mesh_solid(two, "two boxes");
  const geometry::BoxSolid one(Eigen::Vector3d::Zero(), {1, 0.5, 0.5});
  for (bool held : {false, true}) {
    modes::BuildSettings s;
    s.input = "two boxes";
    s.modes = 6;
    s.kernel_spacing = 0.125;
    if (held) s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
    const modes::ModeSet ms = modes::build_modes(s, *solid);
    const modes::ModeSet alone = modes::build_modes(s, one);
    EXPECT_EQ(ms.spurious_modes, 0) << held;
    EXPECT_EQ(ms.settings.quad_spacing, alone.settings.quad_spacing) << held;  // not refined
    const long zeros = held ? 1 : 2;
    const VectorX& lambda = ms.eigen.eigenvalues;
    for (long k = 0; k < zeros; ++k) EXPECT_LT(std::abs(lambda(k)), 1e-8 * lambda(zeros)) << held << " " << k;
    EXPECT_GT(lambda(zeros), 1.0) << held;  // the next one is elastic
    for (const std::string& w : ms.warnings) EXPECT_EQ(w.find("spurious"), std::string::npos) << held << ": " << w;
  }
}
