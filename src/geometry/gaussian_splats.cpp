// 3DGS splat files in and out (include/freeform/geometry/gaussian_splats.hpp).
#include "freeform/geometry/gaussian_splats.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <tbb/parallel_for.h>
#include <algorithm>
#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/geometry/spherical_harmonics.hpp"

namespace freeform::geometry {

namespace {
const char* kScale[] = {"scale_0", "scale_1", "scale_2"};
const char* kRot[] = {"rot_0", "rot_1", "rot_2", "rot_3"};
const char* kPos[] = {"x", "y", "z"};
const char* kNormal[] = {"nx", "ny", "nz"};
}  // namespace

bool is_splat_layout(const formats::PlyFile& ply) {
  const formats::PlyElement* v = ply.find("vertex");
  const formats::PlyElement* f = ply.find("face");
  if (!v || (f && f->count > 0)) return false;
  for (const char* n : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    if (v->find(n) < 0) return false;
  return true;
}

GaussianSplats splats_from_ply(formats::PlyFile ply, const std::string& source) {
  require(is_splat_layout(ply), "'" + source + "' is not a Gaussian splat PLY: its vertex element needs opacity, "
                                "scale_0..2 and rot_0..3 (the 3DGS layout)");
  const formats::PlyElement& v = *ply.find("vertex");
  require(v.count > 0, "splat file '" + source + "' has no Gaussians");
  GaussianSplats s;
  const long n = v.count;
  s.centres.resize(n, 3);
  s.scales.resize(n, 3);
  s.rotations.resize(n, 4);
  s.opacity.resize(n);
  const auto& op = v.column("opacity", source);
  for (int d = 0; d < 3; ++d) {
    const auto& p = v.column(kPos[d], source);
    const auto& sc = v.column(kScale[d], source);
    for (long r = 0; r < n; ++r) {
      s.centres(r, d) = p[size_t(r)];
      s.scales(r, d) = std::exp(sc[size_t(r)]);
    }
  }
  for (int k = 0; k < 4; ++k) {
    const auto& q = v.column(kRot[k], source);
    for (long r = 0; r < n; ++r) s.rotations(r, k) = q[size_t(r)];
  }
  for (long r = 0; r < n; ++r) {
    const auto refuse = [&](const std::string& what) {  // the message is built only for a bad row
      throw Error("splat file '" + source + "': Gaussian " + std::to_string(r) + what);
    };
    if (!s.centres.row(r).allFinite()) refuse(" has a NaN or Inf centre");
    if (!std::isfinite(op[size_t(r)])) refuse(" has a NaN or Inf opacity");
    if (!s.scales.row(r).allFinite()) refuse(" has a NaN, Inf or overflowing scale (scale_i are log standard deviations)");
    const double qn = s.rotations.row(r).norm();
    if (!(std::isfinite(qn) && qn > 1e-12)) refuse(" has a zero or non-finite rotation quaternion");
    s.rotations.row(r) /= qn;
    s.opacity(r) = 1.0 / (1.0 + std::exp(-op[size_t(r)]));
  }
  s.layout = std::move(ply);
  return s;
}

GaussianSplats read_splats(const std::string& path) { return splats_from_ply(formats::read_ply_file(path), path); }

void scale_splats(GaussianSplats& splats, double factor) {
  splats.centres *= factor;
  splats.scales *= factor;
  splats.length_scale *= factor;
}

Eigen::Matrix3d splat_covariance(const GaussianSplats& s, long i) {
  const Eigen::Quaterniond q(s.rotations(i, 0), s.rotations(i, 1), s.rotations(i, 2), s.rotations(i, 3));
  const Eigen::Matrix3d R = q.toRotationMatrix();
  const Eigen::Vector3d sd = s.scales.row(i).transpose();
  return R * sd.cwiseAbs2().asDiagonal() * R.transpose();
}

void scale_rotation_from_covariance(const Eigen::Matrix3d& sigma, const Eigen::Matrix3d& reference_axes,
                                    const Eigen::Vector4d& reference_quaternion, Eigen::Vector3d& scale,
                                    Eigen::Vector4d& quaternion) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (sigma + sigma.transpose()));
  const Eigen::Matrix3d& E = eig.eigenvectors();
  // the assignment of eigenvectors to the reference axes that aligns them best (3! choices)
  Eigen::Matrix3d ref = reference_axes;
  for (int k = 0; k < 3; ++k)
    if (ref.col(k).norm() > 0) ref.col(k).normalize();
  static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  int best = 0;
  double best_score = -1;
  for (int p = 0; p < 6; ++p) {
    double score = 0;
    for (int k = 0; k < 3; ++k) score += std::abs(E.col(perms[p][k]).dot(ref.col(k)));
    if (score > best_score) best_score = score, best = p;
  }
  Eigen::Matrix3d R;
  for (int k = 0; k < 3; ++k) {
    const int e = perms[best][k];
    scale(k) = std::sqrt(std::max(eig.eigenvalues()(e), 0.0));
    R.col(k) = E.col(e) * (E.col(e).dot(ref.col(k)) < 0 ? -1.0 : 1.0);
  }
  if (R.determinant() < 0) {
    // a reflection: flip the axis that follows its reference least
    int worst = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(R.col(k).dot(ref.col(k))) < std::abs(R.col(worst).dot(ref.col(worst)))) worst = k;
    R.col(worst) = -R.col(worst);
  }
  Eigen::Quaterniond q(R);
  q.normalize();
  quaternion << q.w(), q.x(), q.y(), q.z();
  if (quaternion.dot(reference_quaternion) < 0) quaternion = -quaternion;
}

SplatColourColumns::SplatColourColumns(const formats::PlyElement& v) {
  long rest_count = 0;
  while (v.find("f_rest_" + std::to_string(rest_count)) >= 0) ++rest_count;
  degree_ = sh_degree_of_rest_count(rest_count);
  per_channel_ = degree_ > 0 ? (degree_ + 1) * (degree_ + 1) - 1 : 0;
  for (int c = 0; c < 3; ++c) dc_.push_back(v.find("f_dc_" + std::to_string(c)) >= 0 ? &v.column("f_dc_" + std::to_string(c), "splats") : nullptr);
  for (long k = 0; k < 3 * per_channel_; ++k) rest_.push_back(&v.column("f_rest_" + std::to_string(k), "splats"));
}

Eigen::Matrix<double, Eigen::Dynamic, 3> SplatColourColumns::coefficients(long i) const {
  Eigen::Matrix<double, Eigen::Dynamic, 3> c(per_channel_ + 1, 3);
  for (int ch = 0; ch < 3; ++ch) {
    c(0, ch) = dc_[size_t(ch)] ? (*dc_[size_t(ch)])[size_t(i)] : 0.0;
    for (long k = 0; k < per_channel_; ++k) c(1 + k, ch) = (*rest_[size_t(ch * per_channel_ + k)])[size_t(i)];
  }
  return c;
}

SplatColourColumns::SplatColourColumns(formats::PlyElement& v) : SplatColourColumns(static_cast<const formats::PlyElement&>(v)) {
  for (long k = 0; k < 3 * per_channel_; ++k) writable_rest_.push_back(&v.column("f_rest_" + std::to_string(k), "splats"));
}

void SplatColourColumns::set_bands(long i, const Eigen::Matrix<double, Eigen::Dynamic, 3>& c) {
  require(writable_rest_.size() == rest_.size(), "internal: splat colour columns built to read only");
  for (int ch = 0; ch < 3; ++ch)
    for (long k = 0; k < per_channel_; ++k) (*writable_rest_[size_t(ch * per_channel_ + k)])[size_t(i)] = c(1 + k, ch);
}

formats::PlyFile deformed_splats(const GaussianSplats& s, const Points& centres, const Eigen::MatrixX3d& gradients) {
  formats::PlyFile ply = s.layout;
  deform_splats_into(ply, s, {}, centres, gradients);
  return ply;
}

void deform_splats_into(formats::PlyFile& ply, const GaussianSplats& s, const std::vector<int>& rows, const Points& centres,
                        const Eigen::MatrixX3d& gradients) {
  const long count = rows.empty() ? s.size() : long(rows.size());
  require(centres.rows() == count && gradients.rows() == 3 * count, "internal: splat count changed on output");
  formats::PlyElement& v = *ply.find("vertex");
  require(v.count == s.size(), "internal: the splat file to write into is not a copy of the input's layout");
  const bool normals = v.find("nx") >= 0 && v.find("ny") >= 0 && v.find("nz") >= 0;
  std::vector<double>* pos[3];
  std::vector<double>* sc[3];
  std::vector<double>* rot[4];
  std::vector<double>* nrm[3] = {nullptr, nullptr, nullptr};
  for (int d = 0; d < 3; ++d) {
    pos[d] = &v.column(kPos[d], "splats");
    sc[d] = &v.column(kScale[d], "splats");
    if (normals) nrm[d] = &v.column(kNormal[d], "splats");
  }
  for (int k = 0; k < 4; ++k) rot[k] = &v.column(kRot[k], "splats");
  // view-dependent colour: bands 1..3 turn with the rotation of F (spherical_harmonics.hpp)
  SplatColourColumns colour(v);
  const int degree = colour.degree();
  const ShRotation sh(std::max(degree, 0));
  // each Gaussian on its own, in parallel, each writing only its own row (at degree 3 the
  // colour's rotation is most of the cost)
  tbb::parallel_for(0L, count, [&](long k) {
    const long i = rows.empty() ? k : rows[size_t(k)];
    const Eigen::Matrix3d F = gradients.middleRows<3>(3 * k);
    const Eigen::Vector4d q0 = s.rotations.row(i).transpose();
    const Eigen::Matrix3d R0 = Eigen::Quaterniond(q0(0), q0(1), q0(2), q0(3)).toRotationMatrix();
    Eigen::Vector3d scale;
    Eigen::Vector4d q;
    scale_rotation_from_covariance(F * splat_covariance(s, i) * F.transpose(), F * R0, q0, scale, q);
    // a splat flattened to zero width stays representable: log of at least 1e-30 of its size
    const double floor = std::max(1e-30, 1e-12 * scale.maxCoeff());
    for (int d = 0; d < 3; ++d) {
      (*pos[d])[size_t(i)] = centres(k, d);
      (*sc[d])[size_t(i)] = std::log(std::max(scale(d), floor));
    }
    for (int k = 0; k < 4; ++k) (*rot[k])[size_t(i)] = q(k);
    if (degree > 0) {
      Eigen::Matrix<double, Eigen::Dynamic, 3> coefficients = colour.coefficients(i);
      sh.rotate(polar_rotation(F), coefficients);
      colour.set_bands(i, coefficients);
    }
    if (normals) {
      const Eigen::Vector3d n((*nrm[0])[size_t(i)], (*nrm[1])[size_t(i)], (*nrm[2])[size_t(i)]);
      if (n.squaredNorm() > 0) {
        // normals move with the cofactor of F (det F F^-T), renormalised
        Eigen::Vector3d m = F.inverse().transpose() * n;
        if (m.allFinite() && m.norm() > 0) m *= n.norm() / m.norm();
        else m = n;
        for (int d = 0; d < 3; ++d) (*nrm[d])[size_t(i)] = m(d);
      }
    }
  });
}

}  // namespace freeform::geometry
