// Closed volume from any input (include/freeform/geometry/volume_recovery.hpp).
#include "freeform/geometry/volume_recovery.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/geometry/alpha_wrap.hpp"
#include "freeform/geometry/object_selection.hpp"

namespace freeform::geometry {

namespace {
double surface_area(const TriangleMesh& m) {
  double a = 0;
  for (long f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d p = m.V.row(m.F(f, 0)), q = m.V.row(m.F(f, 1)), r = m.V.row(m.F(f, 2));
    a += 0.5 * (q - p).cross(r - p).norm();
  }
  return a;
}

double diagonal(const Points& p) { return (p.colwise().maxCoeff() - p.colwise().minCoeff()).norm(); }
}  // namespace

void validate(const VolumeSettings& s) {
  require(std::isfinite(s.alpha) && s.alpha >= 0, "volume.alpha must be a positive length (or 0 for automatic)");
  require(std::isfinite(s.offset) && s.offset >= 0, "volume.offset must be a positive length (or 0 for automatic)");
  require(s.min_component_fraction >= 0 && s.min_component_fraction < 1, "volume.min_component_fraction must be in [0, 1)");
  require(s.splat_min_opacity >= 0 && s.splat_min_opacity < 1, "volume.splat_min_opacity must be in [0, 1)");
  require(std::isfinite(s.splat_extent) && s.splat_extent > 0 && s.splat_extent <= 5,
          "volume.splat_extent (standard deviations) must be in (0, 5]");
  require(std::isfinite(s.floater_distance) && s.floater_distance >= 0,
          "volume.floater_distance must be a positive length (or 0 for the wrap's alpha)");
}

Points splat_volume_samples(const GaussianSplats& s, double min_opacity, double extent, const std::vector<char>* keep) {
  auto sampled = [&](long i) { return s.opacity(i) >= min_opacity && (!keep || (*keep)[size_t(i)]); };
  long kept = 0;
  for (long i = 0; i < s.size(); ++i) kept += sampled(i);
  Points out(7 * kept, 3);
  long row = 0;
  for (long i = 0; i < s.size(); ++i) {
    if (!sampled(i)) continue;
    const Eigen::Quaterniond q(s.rotations(i, 0), s.rotations(i, 1), s.rotations(i, 2), s.rotations(i, 3));
    const Eigen::Matrix3d R = q.toRotationMatrix();
    const Eigen::RowVector3d c = s.centres.row(i);
    out.row(row++) = c;
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVector3d axis = extent * s.scales(i, k) * R.col(k).transpose();
      out.row(row++) = c + axis;
      out.row(row++) = c - axis;
    }
  }
  return out;
}

RecoveredVolume recover_volume(const InputGeometry& input, const VolumeSettings& s) {
  validate(s);
  auto log = logger();
  Stopwatch clock;
  RecoveredVolume out;
  if (input.kind == InputKind::Mesh) {
    require(s.crop_regions.empty() && s.crop_indices.empty(),
            "crop.regions and crop.indices select points of a point cloud or splat file, but '" + input.path +
                "' is a mesh: cut the mesh itself, or remove the crop");
    const long open = count_open_edges(input.mesh);
    if (open == 0) out.input_volume = std::abs(signed_volume(input.mesh));
    if (s.method == VolumeMethod::Mesh || (s.method == VolumeMethod::Auto && open == 0)) {
      require(open == 0, "mesh '" + input.path + "' is not closed (" + std::to_string(open) +
                             " edges are not shared by exactly two triangles): set volume.method to alpha_wrap "
                             "(or auto) to wrap it");
      out.boundary = input.mesh;
      if (signed_volume(out.boundary) < 0) out.boundary.F.col(1).swap(out.boundary.F.col(2));
      out.method = VolumeMethod::Mesh;
      out.volume = out.input_volume;
      out.seconds = clock.seconds();
      return out;
    }
    if (open > 0)
      log->info("mesh '{}' is not closed ({} edges not shared by exactly two triangles): alpha-wrapping it", input.path, open);
  } else {
    require(s.method != VolumeMethod::Mesh, std::string("volume.method 'mesh' needs a mesh input, but '") + input.path + "' is " +
                                    option_name(input.kind) + ": use auto or alpha_wrap");
  }

  Points points;
  std::vector<char> crop;  // the input points the crop keeps (clouds and splats)
  if (input.kind != InputKind::Mesh) {
    crop = crop_mask(input.points(), s.crop_regions, s.crop_indices, input.path);
    out.cropped_out = long(std::count(crop.begin(), crop.end(), char(0)));
  }
  if (input.kind == InputKind::Splats) {
    points = splat_volume_samples(input.splats, s.splat_min_opacity, s.splat_extent, &crop);
    require(points.rows() > 0, "splat file '" + input.path + "': no Gaussian" + (out.cropped_out ? " in the crop" : "") +
                                   " has opacity of at least " + std::to_string(s.splat_min_opacity) +
                                   "; lower volume.splat_min_opacity");
  } else if (input.kind == InputKind::PointCloud) {
    points.resize(input.cloud.positions.rows() - out.cropped_out, 3);
    long row = 0;
    for (long i = 0; i < input.cloud.positions.rows(); ++i)
      if (crop[size_t(i)]) points.row(row++) = input.cloud.positions.row(i);
  }
  const Points& extent_points = input.kind == InputKind::Mesh ? input.mesh.V : points;
  const double diag = diagonal(extent_points);
  require(std::isfinite(diag) && diag > 0, "'" + input.path + "' has no extent (all points coincide)");
  out.method = VolumeMethod::AlphaWrap;
  out.wrapped_points = input.kind == InputKind::Mesh ? input.mesh.V.rows() : points.rows();

  // The automatic alpha starts at diagonal / 50 and doubles while the wrap is a hollow shell
  // (it went through a hole into the interior: enclosed volume below 5 x area x offset, where a
  // shell of thickness 2 offset has about area x offset) up to diagonal / 3.
  double alpha = s.alpha > 0 ? s.alpha : diag / 50.0;
  const double alpha_max = s.alpha > 0 ? s.alpha : diag / 3.0;
  for (;;) {
    const double offset = s.offset > 0 ? s.offset : alpha / 30.0;
    Stopwatch wrapping;
    TriangleMesh wrap = input.kind == InputKind::Mesh ? alpha_wrap_triangles(input.mesh, alpha, offset)
                                                      : alpha_wrap_points(points, alpha, offset);
    require(wrap.F.rows() > 0, "alpha wrap of '" + input.path + "' is empty");
    const long dropped = drop_small_components(wrap, s.min_component_fraction);
    const double volume = std::abs(signed_volume(wrap));
    const double area = surface_area(wrap);
    const bool hollow = volume < 5.0 * area * offset;
    log->info("alpha wrap of {} ({} points): alpha {:.4g}, offset {:.4g}: {} triangles, volume {:.6g}, area {:.6g}{}{} ({:.2f} s)",
              input.path, out.wrapped_points, alpha, offset, wrap.F.rows(), volume, area,
              dropped ? ", " + std::to_string(dropped) + " small parts dropped" : "", hollow ? " (hollow)" : "",
              wrapping.seconds());
    if (!hollow || alpha * 2 > alpha_max * 1.0001) {
      require(!hollow, "the alpha wrap of '" + input.path + "' at alpha " + std::to_string(alpha) +
                           " is a hollow shell, not a solid: the input is too sparse or has holes wider than alpha; "
                           "raise volume.alpha (or give a denser or closed input)");
      if (signed_volume(wrap) < 0) wrap.F.col(1).swap(wrap.F.col(2));
      out.boundary = std::move(wrap);
      out.volume = volume;
      out.alpha = alpha;
      out.offset = offset;
      out.dropped_components = dropped;
      break;
    }
    alpha *= 2;
  }
  if (input.kind != InputKind::Mesh) {
    // of the cropped points, those far from the solid are floaters: left out of the object
    Stopwatch selection;
    out.floater_distance = s.floater_distance > 0 ? s.floater_distance : out.alpha;
    std::vector<char> object = near_solid_mask(input.points(), out.boundary, out.floater_distance, &crop);
    for (size_t i = 0; i < object.size(); ++i) {
      out.floaters += crop[i] && !object[i];
      object[i] = object[i] && crop[i];
    }
    if (out.cropped_out + out.floaters > 0) {
      out.object_points = indices_of(object);
      log->info("{}: {} of {} points are the object ({} outside the crop, {} floaters farther than {:.4g} m from the solid); "
                "the others stay as they are in the output",
                input.path, out.object_points.size(), object.size(), out.cropped_out, out.floaters, out.floater_distance);
    }
    log->debug("object points found in {:.2f} s", selection.seconds());
  }
  out.seconds = clock.seconds();
  return out;
}

}  // namespace freeform::geometry
