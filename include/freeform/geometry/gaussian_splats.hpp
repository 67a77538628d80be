#pragma once
// 3D Gaussian splats in the standard 3DGS PLY layout (Kerbl et al. 2023): per Gaussian a
// centre x, y, z; log scales scale_0..2; a rotation quaternion rot_0..3 = (w, x, y, z), not
// necessarily normalised; an opacity logit; colour as spherical harmonics f_dc_* (and f_rest_*);
// optional nx, ny, nz. The covariance is Sigma = R S S R^T with S = diag(exp(scale)).
#include <string>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/formats/ply_file.hpp"

namespace freeform::geometry {

struct GaussianSplats {
  Points centres;                                      ///< N x 3
  Points scales;                                       ///< N x 3 standard deviations, exp(scale_i)
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> rotations;  ///< unit (w, x, y, z)
  VectorX opacity;                                     ///< sigmoid(opacity logit), in (0, 1)
  formats::PlyFile layout;                                  ///< the file as read, for writing back
  double length_scale = 1;                             ///< centres and scales are the file's times this
  long size() const { return centres.rows(); }
};

/// True when the PLY's vertex element has the splat properties (opacity, scale_0..2, rot_0..3)
/// and there is no face element.
bool is_splat_layout(const formats::PlyFile& ply);

/// Reads a splat PLY. Throws freeform::Error for missing properties and for Gaussians with
/// non-finite values or a zero quaternion (the message gives the row).
GaussianSplats read_splats(const std::string& path);
GaussianSplats splats_from_ply(formats::PlyFile ply, const std::string& source);

/// The colour columns of a splat layout: f_dc_0..2 and f_rest_* (channel after channel, each
/// band by band, as 3DGS writes them), read and written as one Gaussian's (degree + 1)^2 x 3
/// spherical-harmonic coefficients. `degree` is -1 when the f_rest_* count is no 3DGS degree.
class SplatColourColumns {
public:
  explicit SplatColourColumns(const formats::PlyElement& vertex);  ///< to read
  explicit SplatColourColumns(formats::PlyElement& vertex);        ///< to read and write
  int degree() const { return degree_; }
  /// Row 0 f_dc (0 where a channel is missing), then the bands 1..degree (none when degree < 1).
  Eigen::Matrix<double, Eigen::Dynamic, 3> coefficients(long i) const;
  /// Writes the bands 1..degree of `c` back (f_dc is left as it is).
  void set_bands(long i, const Eigen::Matrix<double, Eigen::Dynamic, 3>& c);

private:
  int degree_ = -1;
  long per_channel_ = 0;
  std::vector<const std::vector<double>*> dc_, rest_;
  std::vector<std::vector<double>*> writable_rest_;  ///< empty when built to read
};

/// Multiplies centres and scales by `factor` (a change of units).
void scale_splats(GaussianSplats& splats, double factor);

/// Sigma = R diag(s)^2 R^T of Gaussian i.
Eigen::Matrix3d splat_covariance(const GaussianSplats& splats, long i);

/// Scale (standard deviations) and a unit quaternion (w, x, y, z) such that
/// R diag(s)^2 R^T = Sigma, for a symmetric positive semi-definite Sigma. The axes are ordered
/// and signed to follow the columns of `reference_axes` (e.g. F R of the undeformed splat) and
/// the quaternion's sign to follow `reference_quaternion`, so that an undeformed splat gets
/// back its own scale_i and rot_i (normalised).
void scale_rotation_from_covariance(const Eigen::Matrix3d& sigma, const Eigen::Matrix3d& reference_axes,
                                    const Eigen::Vector4d& reference_quaternion, Eigen::Vector3d& scale,
                                    Eigen::Vector4d& quaternion);

/// The splat file of the deformed Gaussians: centre i moved to centres.row(i), covariance
/// mapped to F_i Sigma_i F_i^T (written back as log scales and a normalised quaternion),
/// normals (if any) mapped by the cofactor of F_i, the spherical-harmonics bands 1..3 (f_rest_*)
/// turned by the rotation of F_i (spherical_harmonics.hpp); opacity and f_dc_* are kept. A
/// layout whose f_rest_* count is no 3DGS degree keeps them as they are (docs/formats.md).
/// `gradients` holds F_i as rows 3i..3i+2.
formats::PlyFile deformed_splats(const GaussianSplats& splats, const Points& centres, const Eigen::MatrixX3d& gradients);

/// deformed_splats written into `out`, a copy of splats.layout kept from frame to frame (a
/// capture's layout is hundreds of MB): only the Gaussians `rows` (every one when empty) are
/// rewritten, the k-th from centres.row(k) and gradient rows 3k..3k+2; the others keep what
/// `out` holds.
void deform_splats_into(formats::PlyFile& out, const GaussianSplats& splats, const std::vector<int>& rows,
                        const Points& centres, const Eigen::MatrixX3d& gradients);

}  // namespace freeform::geometry
