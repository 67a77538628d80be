// Pictures of splats (io/splat_preview.hpp) against analytic footprints and rotation invariance.
#include "test_support.hpp"

#include <Eigen/Geometry>

#include "freeform/io/splat_preview.hpp"

using namespace freeform;

namespace {
constexpr double kC0 = 0.28209479177387814;  // the band-0 basis function of 3DGS

struct Gaussian {
  Eigen::Vector3d centre, log_scale;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  double opacity = 0.8;
  Eigen::Vector3d colour = Eigen::Vector3d(0.2, 0.5, 0.9);  ///< the band-0 colour (what f_dc gives)
  double band1 = 0;                                          ///< a band-1 coefficient on every channel
};

/// A splat set in the 3DGS layout (degree 1), double-valued.
geometry::GaussianSplats splats_of(const std::vector<Gaussian>& gs) {
  formats::PlyElement v;
  v.name = "vertex";
  v.count = long(gs.size());
  std::vector<std::string> names = {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int k = 0; k < 9; ++k) names.push_back("f_rest_" + std::to_string(k));
  for (const char* s : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) names.push_back(s);
  for (const auto& name : names) v.properties.push_back({name, formats::PlyType::Float64});
  v.values.assign(names.size(), std::vector<double>(gs.size(), 0.0));
  v.list_offsets.resize(names.size());
  v.list_items.resize(names.size());
  auto col = [&](const std::string& name) -> std::vector<double>& { return v.values[size_t(v.find(name))]; };
  for (size_t i = 0; i < gs.size(); ++i) {
    const Gaussian& g = gs[i];
    for (int d = 0; d < 3; ++d) {
      col(std::string(1, "xyz"[d]))[i] = g.centre(d);
      col("f_dc_" + std::to_string(d))[i] = (g.colour(d) - 0.5) / kC0;
      col("scale_" + std::to_string(d))[i] = g.log_scale(d);
      for (int k = 0; k < 3; ++k) col("f_rest_" + std::to_string(3 * d + k))[i] = g.band1 * (k + 1);
    }
    col("opacity")[i] = std::log(g.opacity / (1 - g.opacity));
    col("rot_0")[i] = g.rotation.w();
    col("rot_1")[i] = g.rotation.x();
    col("rot_2")[i] = g.rotation.y();
    col("rot_3")[i] = g.rotation.z();
  }
  formats::PlyFile ply;
  ply.elements.push_back(v);
  return geometry::splats_from_ply(ply, "test");
}

io::SplatCamera axis_camera() {
  io::SplatCamera c;  // at the origin, looking down -z
  c.position = Eigen::Vector3d::Zero();
  c.target = Eigen::Vector3d(0, 0, -1);
  c.up = Eigen::Vector3d::UnitY();
  c.fov_y_degrees = 40;
  c.width = 121;
  c.height = 91;
  return c;
}
}  // namespace

// one isotropic Gaussian on the axis at depth z: its footprint is the 2D Gaussian of covariance
// (f sigma / z)^2 I + 0.3 I about the picture's centre, blended over white with its opacity
TEST(SplatPreview, OneGaussianHasItsAnalyticFootprint) {
  const double sigma = 0.05, z = 2.0;
  Gaussian g;
  g.centre = Eigen::Vector3d(0, 0, -z);
  g.log_scale = Eigen::Vector3d::Constant(std::log(sigma));
  const io::SplatCamera cam = axis_camera();
  const io::SplatImage image = io::render_splats(splats_of({g}), cam);
  const double f = 0.5 * cam.height / std::tan(0.5 * cam.fov_y_degrees * 3.141592653589793 / 180);
  const double var = std::pow(f * sigma / z, 2) + 0.3;
  int checked = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const double dx = x + 0.5 - 0.5 * cam.width, dy = y + 0.5 - 0.5 * cam.height;
      double alpha = std::min(0.99, g.opacity * std::exp(-0.5 * (dx * dx + dy * dy) / var));
      if (alpha < 1.0 / 255) alpha = 0;
      const Eigen::Vector3d want = alpha * g.colour + (1 - alpha) * Eigen::Vector3d::Ones();
      ASSERT_LT((image.pixel(x, y).cast<double>() - want).cwiseAbs().maxCoeff(), 1e-6) << x << ", " << y;
      checked += alpha > 0.05;
    }
  EXPECT_GT(checked, 20);  // the footprint spans many pixels
}

// an elongated, turned Gaussian well off the axis: every pixel is the 2D Gaussian of the
// projected covariance J W Sigma W^T J^T + 0.3 I about the projected centre (opacity 0.3: the
// 1/255 floor, not the 3-sigma box, ends the footprint)
TEST(SplatPreview, AnOffAxisGaussianHasItsProjectedCovariance) {
  Gaussian g;
  g.centre = Eigen::Vector3d(0.6, -0.3, -3.0);
  g.log_scale = Eigen::Vector3d(std::log(0.25), std::log(0.04), std::log(0.01));
  g.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.9, Eigen::Vector3d(0.3, 1.0, 0.4).normalized()));
  g.opacity = 0.3;
  g.colour = Eigen::Vector3d(0.1, 0.6, 0.3);
  io::SplatCamera cam = axis_camera();
  cam.width = 301;
  cam.height = 241;
  const io::SplatImage image = io::render_splats(splats_of({g}), cam);
  const double f = 0.5 * cam.height / std::tan(0.5 * cam.fov_y_degrees * 3.141592653589793 / 180);
  const Eigen::Vector3d t(g.centre.x(), -g.centre.y(), -g.centre.z());  // camera frame: x right, y down, z forward
  Eigen::Matrix3d W;
  W << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  Eigen::Matrix<double, 2, 3> J;
  J << f / t.z(), 0, -f * t.x() / (t.z() * t.z()), 0, f / t.z(), -f * t.y() / (t.z() * t.z());
  const Eigen::Matrix3d R = g.rotation.toRotationMatrix();
  const Eigen::Matrix3d S = R * g.log_scale.array().exp().square().matrix().asDiagonal() * R.transpose();
  Eigen::Matrix2d cov = J * W * S * W.transpose() * J.transpose();
  cov.diagonal().array() += 0.3;
  const Eigen::Matrix2d inverse = cov.inverse();
  const Eigen::Vector2d centre(f * t.x() / t.z() + 0.5 * cam.width, f * t.y() / t.z() + 0.5 * cam.height);
  int covered = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector2d d = Eigen::Vector2d(x + 0.5, y + 0.5) - centre;
      double alpha = g.opacity * std::exp(-0.5 * d.dot(inverse * d));
      if (alpha < 1.0 / 255) alpha = 0;
      const Eigen::Vector3d want = alpha * g.colour + (1 - alpha) * Eigen::Vector3d::Ones();
      ASSERT_LT((image.pixel(x, y).cast<double>() - want).cwiseAbs().maxCoeff(), 1e-6) << x << ", " << y;
      covered += alpha > 0;
    }
  EXPECT_GT(covered, 300);
}

// the scene and the camera turned together give the same picture: covariances, centres and
// the view-dependent colours turn with the body (deformed_splats with F = R)
TEST(SplatPreview, ASceneTurnedWithItsCameraLooksTheSame) {
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4), s(std::log(0.02), std::log(0.12)), o(0.3, 0.95);
  std::vector<Gaussian> gs;
  for (int i = 0; i < 30; ++i) {
    Gaussian g;
    g.centre = Eigen::Vector3d(u(gen), u(gen), u(gen) - 2.5);
    g.log_scale = Eigen::Vector3d(s(gen), s(gen), s(gen));
    g.rotation = Eigen::Quaterniond(u(gen), u(gen), u(gen), u(gen) + 1).normalized();
    g.opacity = o(gen);
    g.colour = Eigen::Vector3d(0.5 + u(gen), 0.5 + u(gen), 0.5 + u(gen));
    g.band1 = 0.2 * u(gen);
    gs.push_back(g);
  }
  const geometry::GaussianSplats splats = splats_of(gs);
  const io::SplatCamera cam = axis_camera();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  Eigen::MatrixX3d F(3 * splats.size(), 3);
  for (long i = 0; i < splats.size(); ++i) F.middleRows<3>(3 * i) = R;
  const Points turned_centres = (splats.centres * R.transpose()).eval();
  const geometry::GaussianSplats turned = geometry::splats_from_ply(geometry::deformed_splats(splats, turned_centres, F), "turned");
  io::SplatCamera turned_cam = cam;
  turned_cam.position = R * cam.position;
  turned_cam.target = R * cam.target;
  turned_cam.up = R * cam.up;
  const io::SplatImage a = io::render_splats(splats, cam), b = io::render_splats(turned, turned_cam);
  double worst = 0, darkest = 1;
  for (size_t k = 0; k < a.rgb.size(); ++k) {
    worst = std::max(worst, double(std::abs(a.rgb[k] - b.rgb[k])));
    darkest = std::min(darkest, double(a.rgb[k]));
  }
  EXPECT_LT(worst, 1e-5);
  EXPECT_LT(darkest, 0.5);  // the picture shows something
  // the view-dependent colour matters: without turning it the pictures differ
  geometry::GaussianSplats unturned_colour = turned;
  formats::PlyElement& v = *unturned_colour.layout.find("vertex");
  for (int k = 0; k < 9; ++k) v.column("f_rest_" + std::to_string(k), "test") = splats.layout.find("vertex")->column("f_rest_" + std::to_string(k), "test");
  const io::SplatImage c = io::render_splats(unturned_colour, turned_cam);
  double differs = 0;
  for (size_t k = 0; k < a.rgb.size(); ++k) differs = std::max(differs, double(std::abs(a.rgb[k] - c.rgb[k])));
  EXPECT_GT(differs, 1e-2);
}

// a nearly opaque Gaussian in front hides the one behind it, whichever order they come in
TEST(SplatPreview, TheNearerGaussianIsInFront) {
  Gaussian front, back;
  front.centre = Eigen::Vector3d(0, 0, -2);
  back.centre = Eigen::Vector3d(0, 0, -3);
  front.log_scale = back.log_scale = Eigen::Vector3d::Constant(std::log(0.2));
  front.opacity = 0.999;
  back.opacity = 0.999;
  front.colour = Eigen::Vector3d(1, 0, 0);
  back.colour = Eigen::Vector3d(0, 0, 1);
  const io::SplatCamera cam = axis_camera();
  for (const auto& order : {std::vector<Gaussian>{front, back}, std::vector<Gaussian>{back, front}}) {
    const Eigen::Vector3f centre = io::render_splats(splats_of(order), cam).pixel(cam.width / 2, cam.height / 2);
    // alpha capped at 0.99: 1% of the back one shows through
    EXPECT_NEAR(centre(0), 0.99, 1e-3);
    EXPECT_NEAR(centre(2), 0.01 * 0.99, 1e-3);
  }
}
