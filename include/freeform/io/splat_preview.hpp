#pragma once
// Pictures of 3D Gaussian splats as the 3DGS rasteriser draws them (Kerbl et al. 2023), on the
// CPU: each Gaussian becomes a 2D Gaussian by the local affine approximation of the
// perspective at its centre (EWA splatting, Zwicker et al. 2001: Sigma' = J W Sigma W^T J^T,
// plus 3DGS's low-pass of 0.3 pixel^2), the Gaussians are sorted by depth and blended front to
// back, alpha = min(0.99, opacity exp(-d^T Sigma'^-1 d / 2)) (terms below 1/255 skipped, a pixel
// done once its transmittance falls below 1e-4), each with its view-dependent colour
// (spherical_harmonics.hpp) plus 0.5, clamped at 0. Written by hand: no packaged library of
// the design's list draws splats.
#include <string>
#include <vector>

#include "freeform/geometry/gaussian_splats.hpp"

namespace freeform::io {

/// A pinhole camera: at `position`, looking at `target`, `up` towards the top of the picture.
struct SplatCamera {
  Eigen::Vector3d position = Eigen::Vector3d(0, 0, 1), target = Eigen::Vector3d::Zero(), up = Eigen::Vector3d::UnitY();
  double fov_y_degrees = 40;  ///< vertical field of view
  int width = 800, height = 600;
};

/// A camera looking along -view_direction at the centre of the points' bounding box, from where
/// their bounding sphere fills about 90% of the picture's height.
SplatCamera framing_camera(const Points& points, const Eigen::Vector3d& view_direction, int width = 800, int height = 600);

/// Linear RGB in [0, 1], rows top to bottom.
struct SplatImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  ///< 3 per pixel
  Eigen::Vector3f pixel(int x, int y) const { return Eigen::Vector3f::Map(&rgb[3 * (size_t(y) * size_t(width) + size_t(x))]); }
};

/// The splats (centres, scales, rotations, opacities and the f_dc / f_rest colour of their
/// layout) seen by `camera` over `background`.
SplatImage render_splats(const geometry::GaussianSplats& splats, const SplatCamera& camera,
                         const Eigen::Vector3d& background = Eigen::Vector3d::Ones());

/// render_splats, written as an 8-bit RGB PNG.
void write_splat_preview(const std::string& path, const geometry::GaussianSplats& splats, const SplatCamera& camera);

}  // namespace freeform::io
