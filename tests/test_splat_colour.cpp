// The view-dependent colour of splats turns with the body (geometry/spherical_harmonics.hpp).
#include "test_support.hpp"

#include <Eigen/Geometry>

#include "freeform/geometry/spherical_harmonics.hpp"

using namespace freeform;
using Coefficients = Eigen::Matrix<double, Eigen::Dynamic, 3>;

namespace {
Eigen::Vector3d random_direction(std::mt19937& g) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(g), n(g), n(g)).normalized();
}

Eigen::Matrix3d random_rotation(std::mt19937& g) {
  std::normal_distribution<double> n;
  return Eigen::Quaterniond(n(g), n(g), n(g), n(g)).normalized().toRotationMatrix();
}

Coefficients random_coefficients(int degree, std::mt19937& g) {
  std::normal_distribution<double> n(0, 0.3);
  Coefficients c((degree + 1) * (degree + 1), 3);
  for (long k = 0; k < c.size(); ++k) c.data()[k] = n(g);
  return c;
}

/// A splat file of `count` Gaussians at random places with SH coefficients of `degree`, as
/// 3DGS writes it (f_rest_* channel after channel), double-valued so nothing is rounded.
formats::PlyFile splat_file(long count, int degree, std::mt19937& g) {
  formats::PlyElement v;
  v.name = "vertex";
  v.count = count;
  std::vector<std::string> names = {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2"};
  const long rest = 3 * ((degree + 1) * (degree + 1) - 1);
  for (long k = 0; k < rest; ++k) names.push_back("f_rest_" + std::to_string(k));
  for (const char* s : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) names.push_back(s);
  for (const auto& name : names) v.properties.push_back({name, formats::PlyType::Float64});
  std::normal_distribution<double> n(0, 0.3);
  v.values.assign(names.size(), std::vector<double>(size_t(count), 0.0));
  for (auto& column : v.values)
    for (double& x : column) x = n(g);
  for (const char* s : {"rot_0", "rot_1", "rot_2", "rot_3"})
    for (double& x : v.values[size_t(v.find(s))]) x += 1.0;  // no zero quaternion
  v.list_offsets.resize(names.size());
  v.list_items.resize(names.size());
  formats::PlyFile ply;
  ply.elements.push_back(v);
  return ply;
}

/// Gaussian i's coefficients ((degree + 1)^2 x 3) from a splat file's columns.
Coefficients coefficients_of(const formats::PlyFile& ply, long i, int degree) {
  const formats::PlyElement& v = *ply.find("vertex");
  const long per_channel = (degree + 1) * (degree + 1) - 1;
  Coefficients c(per_channel + 1, 3);
  for (int ch = 0; ch < 3; ++ch) {
    c(0, ch) = v.column("f_dc_" + std::to_string(ch), "test")[size_t(i)];
    for (long k = 0; k < per_channel; ++k)
      c(1 + k, ch) = v.column("f_rest_" + std::to_string(ch * per_channel + k), "test")[size_t(i)];
  }
  return c;
}
}  // namespace

// the emission of the turned coefficients in the turned direction is the old one in the old
// direction, every band, every degree
TEST(SplatColour, RotatedCoefficientsEmitInTheRotatedDirectionWhatTheOldDidInTheOld) {
  std::mt19937 g(5);
  for (int degree = 0; degree <= geometry::kMaxShDegree; ++degree) {
    const geometry::ShRotation sh(degree);
    for (int trial = 0; trial < 20; ++trial) {
      const Coefficients before = random_coefficients(degree, g);
      const Eigen::Matrix3d R = random_rotation(g);
      Coefficients after = before;
      sh.rotate(R, after);
      EXPECT_EQ(after.row(0), before.row(0));  // band 0 does not turn
      for (int k = 0; k < 10; ++k) {
        const Eigen::Vector3d d = random_direction(g);
        EXPECT_LT((geometry::sh_radiance(after, R * d) - geometry::sh_radiance(before, d)).norm(), 1e-12) << degree;
      }
    }
  }
}

// band 1 is a linear function of the direction, C1 (-y a1 + z a2 - x a3) = C1 w . d with
// w = (-a3, -a1, a2), so it turns as the vector w: w' = R w
TEST(SplatColour, BandOneTurnsAsAVector) {
  std::mt19937 g(11);
  const geometry::ShRotation sh(1);
  for (int trial = 0; trial < 10; ++trial) {
    const Coefficients before = random_coefficients(1, g);
    const Eigen::Matrix3d R = random_rotation(g);
    Coefficients after = before;
    sh.rotate(R, after);
    for (int ch = 0; ch < 3; ++ch) {
      const Eigen::Vector3d w(-before(3, ch), -before(1, ch), before(2, ch));
      const Eigen::Vector3d turned = R * w;
      EXPECT_NEAR(after(1, ch), -turned.y(), 1e-13);
      EXPECT_NEAR(after(2, ch), turned.z(), 1e-13);
      EXPECT_NEAR(after(3, ch), -turned.x(), 1e-13);
    }
  }
}

// no rotation changes nothing, and two rotations compose as one
TEST(SplatColour, RotationsComposeAndTheIdentityKeepsTheCoefficients) {
  std::mt19937 g(17);
  const geometry::ShRotation sh(3);
  const Coefficients c = random_coefficients(3, g);
  Coefficients same = c;
  sh.rotate(Eigen::Matrix3d::Identity(), same);
  EXPECT_LT((same - c).cwiseAbs().maxCoeff(), 1e-14);
  const Eigen::Matrix3d R1 = random_rotation(g), R2 = random_rotation(g);
  Coefficients twice = c, once = c;
  sh.rotate(R1, twice);
  sh.rotate(R2, twice);
  sh.rotate(R2 * R1, once);
  EXPECT_LT((twice - once).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(SplatColour, DegreeFollowsTheRestCount) {
  EXPECT_EQ(geometry::sh_degree_of_rest_count(0), 0);
  EXPECT_EQ(geometry::sh_degree_of_rest_count(9), 1);
  EXPECT_EQ(geometry::sh_degree_of_rest_count(24), 2);
  EXPECT_EQ(geometry::sh_degree_of_rest_count(45), 3);
  EXPECT_EQ(geometry::sh_degree_of_rest_count(10), -1);
  EXPECT_EQ(geometry::sh_degree_of_rest_count(72), -1);  // degree 4: not a 3DGS layout
}

// the deformed splat file: a Gaussian turned (and stretched) by F shows, seen from the turned
// direction, the colour it showed before; the rotation is F's polar factor
TEST(SplatColour, DeformedSplatsShowTheirColoursTurnedWithTheBody) {
  std::mt19937 g(23);
  for (int degree : {1, 2, 3}) {
    const geometry::GaussianSplats s = geometry::splats_from_ply(splat_file(40, degree, g), "test");
    Eigen::MatrixX3d F(3 * s.size(), 3);
    std::vector<Eigen::Matrix3d> turns;
    for (long i = 0; i < s.size(); ++i) {
      const Eigen::Matrix3d Q = random_rotation(g);
      const Eigen::Matrix3d stretch = Eigen::Vector3d(1.3, 0.8, 1.1).asDiagonal();
      turns.push_back(Q);
      // Q S with S symmetric positive definite: Q is the polar factor
      F.middleRows<3>(3 * i) = i % 2 ? Eigen::Matrix3d(Q) : Eigen::Matrix3d(Q * stretch);
    }
    const formats::PlyFile out = geometry::deformed_splats(s, s.centres, F);
    for (long i = 0; i < s.size(); ++i) {
      const Coefficients before = coefficients_of(s.layout, i, degree), after = coefficients_of(out, i, degree);
      EXPECT_EQ(after.row(0), before.row(0));
      for (int k = 0; k < 5; ++k) {
        const Eigen::Vector3d d = random_direction(g);
        EXPECT_LT((geometry::sh_radiance(after, turns[size_t(i)] * d) - geometry::sh_radiance(before, d)).norm(), 1e-11)
            << "degree " << degree << " Gaussian " << i;
      }
    }
  }
}

TEST(SplatColour, PolarRotationIsTheNearestRotation) {
  std::mt19937 g(29);
  const Eigen::Matrix3d Q = random_rotation(g);
  Eigen::Matrix3d S;
  S << 2.0, 0.3, 0.1, 0.3, 1.0, -0.2, 0.1, -0.2, 0.7;  // symmetric positive definite
  EXPECT_LT((geometry::polar_rotation(Q * S) - Q).norm(), 1e-12);
  EXPECT_NEAR(geometry::polar_rotation(Q * S).determinant(), 1.0, 1e-12);
}
