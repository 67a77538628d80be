// Definitions behind io/splat_preview.hpp.
#include "freeform/io/splat_preview.hpp"

#include <algorithm>
#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/geometry/spherical_harmonics.hpp"
#include "freeform/io/surface_output.hpp"

namespace freeform::io {

namespace {
constexpr double kLowPass = 0.3;          // pixel^2 added to every 2D covariance (3DGS)
constexpr double kMostAlpha = 0.99;
constexpr double kLeastAlpha = 1.0 / 255;
constexpr double kDoneTransmittance = 1e-4;
constexpr double kNear = 1e-6;            // depths (m) nearer than this are behind the camera
}  // namespace

SplatCamera framing_camera(const Points& points, const Eigen::Vector3d& view_direction, int width, int height) {
  require(points.rows() > 0, "framing_camera: no points");
  const Eigen::Vector3d lo = points.colwise().minCoeff().transpose(), hi = points.colwise().maxCoeff().transpose();
  SplatCamera c;
  c.width = width;
  c.height = height;
  c.target = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * (hi - lo).norm(), 1e-9);
  const double half = 0.5 * c.fov_y_degrees * 3.141592653589793 / 180.0;
  c.position = c.target + view_direction.normalized() * (radius / std::sin(0.9 * half));
  c.up = std::abs(view_direction.normalized().y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  return c;
}

SplatImage render_splats(const geometry::GaussianSplats& s, const SplatCamera& camera, const Eigen::Vector3d& background) {
  require(camera.width > 0 && camera.height > 0 && camera.fov_y_degrees > 0 && camera.fov_y_degrees < 180,
          "splat preview: the camera needs a positive size and a field of view between 0 and 180 degrees");
  const Eigen::Vector3d forward = (camera.target - camera.position).normalized();
  const Eigen::Vector3d right = forward.cross(camera.up).normalized(), down = forward.cross(right);
  require(forward.allFinite() && right.allFinite(), "splat preview: the camera's target and up must not be along its view");
  Eigen::Matrix3d W;  // world -> camera (x right, y down, z forward)
  W.row(0) = right.transpose();
  W.row(1) = down.transpose();
  W.row(2) = forward.transpose();
  const double focal = 0.5 * camera.height / std::tan(0.5 * camera.fov_y_degrees * 3.141592653589793 / 180.0);

  const geometry::SplatColourColumns colours(*s.layout.find("vertex"));  // f_dc_*, f_rest_*

  // project every Gaussian in front of the camera
  struct Projected {
    double depth, u, v;
    Eigen::Matrix2d inverse;
    int x0, x1, y0, y1;
    Eigen::Vector3d colour;
    double opacity;
  };
  std::vector<Projected> drawn;
  drawn.reserve(size_t(s.size()));
  for (long i = 0; i < s.size(); ++i) {
    const Eigen::Vector3d mu = s.centres.row(i).transpose();
    const Eigen::Vector3d t = W * (mu - camera.position);
    if (t.z() <= kNear) continue;
    Eigen::Matrix<double, 2, 3> J;
    J << focal / t.z(), 0, -focal * t.x() / (t.z() * t.z()), 0, focal / t.z(), -focal * t.y() / (t.z() * t.z());
    const Eigen::Matrix3d sigma = geometry::splat_covariance(s, i);
    Eigen::Matrix2d cov = J * W * sigma * W.transpose() * J.transpose();
    cov.diagonal().array() += kLowPass;
    const double det = cov.determinant();
    if (!(det > 0)) continue;
    Projected p;
    p.depth = t.z();
    p.u = focal * t.x() / t.z() + 0.5 * camera.width;
    p.v = focal * t.y() / t.z() + 0.5 * camera.height;
    p.inverse = cov.inverse();
    const double largest = 0.5 * (cov.trace() + std::sqrt(std::max(0.0, cov.trace() * cov.trace() - 4 * det)));
    const double reach = std::ceil(3 * std::sqrt(largest));
    p.x0 = int(std::max(0.0, std::floor(p.u - reach)));
    p.x1 = int(std::min(double(camera.width - 1), std::ceil(p.u + reach)));
    p.y0 = int(std::max(0.0, std::floor(p.v - reach)));
    p.y1 = int(std::min(double(camera.height - 1), std::ceil(p.v + reach)));
    if (p.x0 > p.x1 || p.y0 > p.y1) continue;
    p.colour = (geometry::sh_radiance(colours.coefficients(i), (mu - camera.position).normalized()).array() + 0.5).cwiseMax(0.0);
    p.opacity = s.opacity(i);
    drawn.push_back(p);
  }
  std::sort(drawn.begin(), drawn.end(), [](const Projected& a, const Projected& b) { return a.depth < b.depth; });

  // front to back: each pixel keeps its colour so far and its transmittance
  const size_t pixels = size_t(camera.width) * size_t(camera.height);
  std::vector<double> colour(3 * pixels, 0.0), transmittance(pixels, 1.0);
  for (const Projected& p : drawn)
    for (int y = p.y0; y <= p.y1; ++y)
      for (int x = p.x0; x <= p.x1; ++x) {
        const size_t at = size_t(y) * size_t(camera.width) + size_t(x);
        double& T = transmittance[at];
        if (T < kDoneTransmittance) continue;
        const Eigen::Vector2d d(x + 0.5 - p.u, y + 0.5 - p.v);
        const double power = -0.5 * d.dot(p.inverse * d);
        const double alpha = std::min(kMostAlpha, p.opacity * std::exp(power));
        if (alpha < kLeastAlpha) continue;
        for (int c = 0; c < 3; ++c) colour[3 * at + size_t(c)] += alpha * T * p.colour(c);
        T *= 1 - alpha;
      }
  SplatImage image;
  image.width = camera.width;
  image.height = camera.height;
  image.rgb.resize(3 * pixels);
  for (size_t at = 0; at < pixels; ++at)
    for (int c = 0; c < 3; ++c) image.rgb[3 * at + size_t(c)] = float(colour[3 * at + size_t(c)] + transmittance[at] * background(c));
  return image;
}

void write_splat_preview(const std::string& path, const geometry::GaussianSplats& splats, const SplatCamera& camera) {
  const SplatImage image = render_splats(splats, camera);
  std::vector<unsigned char> bytes(image.rgb.size());
  for (size_t k = 0; k < bytes.size(); ++k) bytes[k] = static_cast<unsigned char>(std::lround(255.0 * std::clamp(double(image.rgb[k]), 0.0, 1.0)));
  write_png_rgb(path, image.width, image.height, bytes);
}

}  // namespace freeform::io
