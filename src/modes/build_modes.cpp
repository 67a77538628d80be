#include "freeform/modes/build_modes.hpp"

#include <cmath>
#include <filesystem>
#include <random>
#include <regex>
#include <sstream>

#include <tbb/parallel_for.h>

#include "freeform/assembly/weight_hessian.hpp"
#include "freeform/core/error.hpp"
#include "freeform/core/hash.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/geometry/input_geometry.hpp"
#include "freeform/geometry/mesh_solid.hpp"
#include "freeform/geometry/volume_recovery.hpp"
#include "freeform/modes/driven_handles.hpp"
#include "freeform/modes/mode_spectrum.hpp"
#include "freeform/modes/spurious_modes.hpp"
#include "freeform/modes/underresolved_kernels.hpp"

namespace freeform::modes {

ModeSet build_modes_once(const BuildSettings& raw, const geometry::Solid& solid, HandleWeights* at_quadrature,
                         const material::MaterialSamples* samples);

namespace {
/// The materials the input file carries per point (material.E_property, ...), at the object's
/// points. Throws freeform::Error for a property the file does not have and for values out of
/// range, naming the property and the row.
material::MaterialSamples material_samples(const geometry::InputGeometry& input, const BuildSettings& s,
                                           const std::vector<int>& object_points) {
  material::MaterialSamples out;
  const std::pair<const std::string*, VectorX*> wanted[] = {
      {&s.youngs_property, &out.youngs}, {&s.poisson_property, &out.poisson}, {&s.density_property, &out.density}};
  const char* keys[] = {"material.E_property", "material.nu_property", "material.rho_property"};
  const formats::PlyFile* layout = input.kind == geometry::InputKind::Splats       ? &input.splats.layout
                                   : input.kind == geometry::InputKind::PointCloud ? &input.cloud.layout
                                                                                   : nullptr;
  for (int k = 0; k < 3; ++k) {
    const std::string& name = *wanted[k].first;
    if (name.empty()) continue;
    const formats::PlyElement* vertex = layout ? layout->find("vertex") : nullptr;
    require(vertex && vertex->find(name) >= 0 && !vertex->properties[size_t(vertex->find(name))].is_list,
            std::string(keys[k]) + " names the property '" + name + "', but '" + input.path +
                "' has no such scalar vertex property (per-point materials come from a PLY point cloud or splat file)");
    const std::vector<double>& column = vertex->column(name, input.path);
    VectorX& values = *wanted[k].second;
    const long n = object_points.empty() ? long(column.size()) : long(object_points.size());
    values.resize(n);
    for (long i = 0; i < n; ++i) {
      const long row = object_points.empty() ? i : object_points[size_t(i)];
      values(i) = column[size_t(row)];
      material::Material m;
      (k == 0 ? m.youngs : k == 1 ? m.poisson : m.density) = values(i);
      material::validate(m, "'" + input.path + "' row " + std::to_string(row) + " property '" + name + "' (" + keys[k] + ")");
    }
  }
  if (out.empty()) return out;
  const Points& all = input.points();
  out.points.resize(object_points.empty() ? all.rows() : long(object_points.size()), 3);
  for (long i = 0; i < out.points.rows(); ++i) out.points.row(i) = all.row(object_points.empty() ? i : object_points[size_t(i)]);
  return out;
}
}  // namespace

bool is_primitive(const std::string& input) { return input.rfind("box:", 0) == 0; }

std::unique_ptr<geometry::Solid> make_solid(const std::string& input) {
  require(!input.empty(), "no input given: pass a mesh file or box:LXxLYxLZ");
  if (input.rfind("box:", 0) == 0) {
    static const std::regex pattern(R"(box:([^x]+)x([^x]+)x([^x]+))");
    std::smatch m;
    require(std::regex_match(input, m, pattern), "box input '" + input + "' is not of the form box:LXxLYxLZ (e.g. box:5x1x1)");
    Eigen::Vector3d size;
    for (int d = 0; d < 3; ++d) {
      try {
        size_t used = 0;
        size(d) = std::stod(m[size_t(d + 1)].str(), &used);
        require(used == m[size_t(d + 1)].str().size(), "");
      } catch (...) {
        throw Error("box input '" + input + "': side '" + m[size_t(d + 1)].str() + "' is not a number");
      }
      require(std::isfinite(size(d)) && size(d) > 0, "box input '" + input + "': every side must be a positive length");
    }
    return std::make_unique<geometry::BoxSolid>(Eigen::Vector3d::Zero(), size);
  }
  return geometry::make_mesh_solid(geometry::read_triangle_mesh(input), input);
}

BuildSettings resolve(const BuildSettings& in, const geometry::Solid& solid) {
  validate(in);
  BuildSettings s = in;
  const geometry::AABB box = solid.bounds();
  require(box.extent().allFinite() && box.longest_side() > 0, "the input's bounding box is empty or not finite");
  if (s.kernel_spacing == 0) {
    // 320 kernels per enclosed volume, not per bounding box: a shape that fills a quarter of
    // its box (the bunny, the cow) otherwise gets a quarter of the kernels where its strain is,
    // and was 2-5x less accurate on the real-shape protocol (docs/accuracy.md). A box is
    // unchanged (0.25 m for the 5 x 1 x 1 beam).
    const double box_volume = box.extent().cwiseMax(1e-3 * box.longest_side()).prod();
    const double volume = solid.enclosed_volume();
    s.kernel_spacing = std::cbrt((std::isfinite(volume) && volume > 0 ? std::min(volume, box_volume) : box_volume) / 320.0);
  }
  require(std::isfinite(s.kernel_spacing) && s.kernel_spacing > 0, "kernel.spacing must be positive");
  if (s.quad_spacing == 0) s.quad_spacing = s.kernel_spacing / 4.0;
  if (s.quad_spacing > 0.5 * s.kernel_spacing)
    logger()->warn("quadrature spacing {} is coarser than half the kernel spacing {}: expect spurious soft modes "
                   "(METHOD.md section 7); decrease quadrature.spacing", s.quad_spacing, s.kernel_spacing);
  if (s.blend_width == 0) s.blend_width = s.kernel_spacing;
  return s;
}

ModeSet build_modes(const BuildSettings& settings, HandleWeights* at_quadrature) {
  validate(settings);
  require(!settings.input.empty(), "no input given: pass a mesh, point cloud or splat file, or box:LXxLYxLZ");
  Stopwatch clock;
  if (is_primitive(settings.input)) {
    require(settings.volume.crop_regions.empty() && settings.volume.crop_indices.empty(),
            "crop.regions and crop.indices select points of a point cloud or splat file; '" + settings.input +
                "' is a primitive: remove the crop");
    require(settings.youngs_property.empty() && settings.poisson_property.empty() && settings.density_property.empty(),
            "material.E_property, nu_property and rho_property read per-point materials of a PLY point cloud or splat file; '" +
                settings.input + "' is a primitive: use material_overrides");
    auto solid = make_solid(settings.input);
    const double t_read = clock.seconds();  // parsing the primitive, not the build that follows
    ModeSet out = build_modes(settings, *solid, at_quadrature);
    out.timings.insert(out.timings.begin(), {"read", t_read});
    out.input_volume = out.enclosed_volume;
    return out;
  }
  // any file: read it, find the closed volume it describes, integrate over that
  const geometry::InputGeometry input = geometry::read_input_geometry(settings.input, settings.input_scale);
  const double t_read = clock.seconds();
  geometry::RecoveredVolume volume = geometry::recover_volume(input, settings.volume);
  auto log = logger();
  log->info("volume: {} {} by {}: {:.6g} m^3{} ({:.2f} s)", option_name(input.kind), settings.input,
            volume.method == geometry::VolumeMethod::Mesh ? "the closed mesh itself" : "alpha wrap", volume.volume,
            std::isnan(volume.input_volume) ? std::string()
                                            : fmt::format(", the mesh's own {:.6g} m^3 ({:+.2f}%)", volume.input_volume,
                                                          100.0 * (volume.volume / volume.input_volume - 1.0)),
            volume.seconds);
  const material::MaterialSamples samples = material_samples(input, settings, volume.object_points);
  auto solid = geometry::make_mesh_solid(volume.boundary, volume.method == geometry::VolumeMethod::Mesh ? settings.input : "alpha wrap of " + settings.input);
  BuildSettings resolved_input = settings;
  resolved_input.volume.alpha = volume.alpha;
  resolved_input.volume.offset = volume.offset;
  ModeSet out = build_modes(resolved_input, *solid, at_quadrature, &samples);
  out.timings.insert(out.timings.begin(), {"volume", volume.seconds});
  out.timings.insert(out.timings.begin(), {"read", t_read});
  out.input_hash = hash_file(settings.input);
  out.input_kind = input.kind;
  out.volume_method = option_name(volume.method);
  out.input_volume = volume.input_volume;
  out.volume_boundary = std::move(volume.boundary);
  out.object_points = std::move(volume.object_points);
  return out;
}

ModeSet build_modes(const BuildSettings& raw, const geometry::Solid& solid, HandleWeights* at_quadrature,
                    const material::MaterialSamples* samples) {
  // an automatic quadrature spacing is halved (at most twice) while spurious modes remain
  BuildSettings s = raw;
  for (int attempt = 0;; ++attempt) {
    ModeSet out = build_modes_once(s, solid, at_quadrature, samples);
    if (out.spurious_modes == 0) return out;
    const bool automatic = raw.quad_spacing == 0 && attempt < 2;
    std::ostringstream w;
    w << out.spurious_modes << " spurious zero-energy mode(s) at quadrature spacing " << out.settings.quad_spacing
      << " m (lambda_0 = " << out.eigen.eigenvalues(0) << "): the quadrature under-integrates some of the kernels";
    if (!automatic) {
      w << "; decrease quadrature.spacing";
      out.warnings.push_back(w.str());
      logger()->warn("{}", w.str());
      return out;
    }
    s.quad_spacing = out.settings.quad_spacing / 2;
    logger()->warn("{}; rebuilding at quadrature spacing {} m", w.str(), s.quad_spacing);
  }
}

ModeSet build_modes_once(const BuildSettings& raw, const geometry::Solid& solid, HandleWeights* at_quadrature,
                         const material::MaterialSamples* samples) {
  auto log = logger();
  ModeSet out;
  out.settings = resolve(raw, solid);
  const BuildSettings& s = out.settings;
  const geometry::AABB box = solid.bounds();
  out.bounding_length = box.longest_side();
  out.enclosed_volume = solid.enclosed_volume();
  log->info("input: {}, bounding box {:.4g} x {:.4g} x {:.4g} m, enclosed volume {:.6g} m^3", solid.describe(),
            box.extent().x(), box.extent().y(), box.extent().z(), out.enclosed_volume);
  log->info("settings: kernel spacing {:.4g} m, kernel radius {:.4g} m ({} x spacing), quadrature spacing {:.4g} m, "
            "blend width {:.4g} m", s.kernel_spacing, s.kernel_radius * s.kernel_spacing, s.kernel_radius,
            s.quad_spacing, s.blend_width);

  BoundaryRegions regions{s.held_regions, s.driven_regions, s.blend_width};
  Stopwatch clock;
  auto stage = [&](const char* name) {
    out.timings.emplace_back(name, clock.seconds());
    clock.restart();
  };

  // 1. quadrature over the free material
  out.quadrature = quadrature::build_grid_quadrature(solid, {s.quad_spacing, s.quad_cross_samples}, regions.all());
  out.materials = samples ? material::assign_materials(out.quadrature.points, s.material, s.material_overrides, *samples)
                          : material::assign_materials(out.quadrature.points, s.material, s.material_overrides);
  stage("quadrature");
  log->info("quadrature: {} points, volume {:.6g} m^3{}", out.quadrature.size(), out.quadrature.total_volume(),
            regions.empty() ? "" : " (free material, held and driven regions removed)");

  // 2. kernels: a grid over the body, keeping the nodes whose support reaches a quadrature point
  rkpm::KernelSet grid = rkpm::grid_kernels(box, s.kernel_spacing, s.kernel_radius, s.kernel_outer_layers);
  if (s.kernel_jitter > 0) {
    // irregular node placements (the "random kernel placements" hard case, docs/robustness.md):
    // RKPM reproduces linear fields for any placement whose moment matrices stay invertible
    std::mt19937 rng(static_cast<unsigned>(s.kernel_seed));
    std::uniform_real_distribution<double> u(-s.kernel_jitter * s.kernel_spacing, s.kernel_jitter * s.kernel_spacing);
    Points moved = grid.centres();
    for (long k = 0; k < moved.rows(); ++k)
      for (int d = 0; d < 3; ++d) moved(k, d) += u(rng);
    grid = rkpm::KernelSet(moved, grid.radii(), grid.basis_scale());
  }
  {
    // nearest quadrature point of each node, from a k-d tree over the points
    using Tree = nanoflann::KDTreeEigenMatrixAdaptor<Points, 3, nanoflann::metric_L2_Simple>;
    Tree tree(3, std::cref(out.quadrature.points), 16);
    tree.index->buildIndex();
    std::vector<char> keep(static_cast<size_t>(grid.size()), 0);
    tbb::parallel_for(0L, grid.size(), [&](long k) {
      Eigen::Index nearest = 0;
      double d2 = 0;
      nanoflann::KNNResultSet<double, Eigen::Index> result(1);
      result.init(&nearest, &d2);
      tree.index->findNeighbors(result, grid.centres().row(k).data(), nanoflann::SearchParams());
      keep[size_t(k)] = d2 < grid.radii()(k) * grid.radii()(k);
    });
    out.basis.kernels = grid.subset(keep);
  }
  out.basis.basis_options.window.sigma = s.window_sigma;
  out.basis.basis_options.max_condition = s.max_moment_condition;
  out.basis.regions = regions;
  rkpm::BasisAtPoints basis =
      rkpm::evaluate_rkpm_basis(out.basis.kernels, out.quadrature.points, out.basis.basis_options, &out.moment);
  // kernels the quadrature cannot resolve (underresolved_kernels.hpp)
  if (s.drop_underresolved_kernels) {
    const long K0 = out.basis.kernels.size();
    out.underresolved_kernels =
        drop_kernels(resolved_kernels(basis, out.quadrature.volumes, s.quad_spacing), out.quadrature.points,
                     out.basis.basis_options, out.basis.kernels, basis, out.moment);
    if (out.underresolved_kernels > 0)
      log->info("basis: {} of {} kernels dropped: their support meets the body too thinly for the quadrature to "
                "resolve (Rayleigh length below h_q / pi)", out.underresolved_kernels, K0);
  }
  apply_blend(regions, out.quadrature.points, basis);
  stage("basis");
  const long K = out.basis.kernels.size();
  log->info("basis: {} kernels, {:.1f} per quadrature point, worst moment condition {:.3g} at ({:.4g}, {:.4g}, {:.4g})",
            K, double(basis.nonzeros()) / double(std::max(1L, basis.rows)), out.moment.max_condition,
            out.moment.worst_position.x(), out.moment.worst_position.y(), out.moment.worst_position.z());

  // 3. kernels in the eigenproblem: all, less (boundary-aware) those centred inside a held or
  //    driven region, whose blended functions are tiny and make spurious soft modes
  std::vector<int> active_of(static_cast<size_t>(K), -1), kernel_of;
  {
    const auto excluded = regions.all();
    for (long k = 0; k < K; ++k) {
      const Eigen::Vector3d c = out.basis.kernels.centres().row(k).transpose();
      bool inside = false;
      for (const auto& r : excluded) inside = inside || r.contains(c);
      if (!inside) { active_of[size_t(k)] = int(kernel_of.size()); kernel_of.push_back(int(k)); }
    }
  }
  rkpm::BasisAtPoints& active = basis;
  active.keep_columns(active_of, long(kernel_of.size()));
  out.active_kernels = active.cols;
  const VectorX lam4mu = out.materials.lame.col(0) + 4.0 * out.materials.lame.col(1);
  const VectorX wh = out.quadrature.volumes.cwiseProduct(lam4mu);
  const VectorX wm = out.quadrature.volumes.cwiseProduct(out.materials.density);
  assembly::WeightSpaceMatrices mats = assembly::assemble_weight_space(active, wh, wm);
  stage("assembly");
  for (long i = 0; i < mats.mass.rows(); ++i)
    require(mats.mass.coeff(i, i) > 0, "kernel " + std::to_string(kernel_of[size_t(i)]) +
                                           " has an empty row in the mass matrix; decrease kernel.spacing");
  log->info("assembly: Hw and M are {} x {} with {} nonzeros each", mats.hessian.rows(), mats.hessian.cols(),
            mats.hessian.nonZeros());

  // 4. eigenmodes (mode_spectrum.hpp), with each cluster's basis fixed (eigen_clusters.hpp)
  const long Ka = active.cols;
  SpectrumRequest request;
  request.modes = s.modes;
  request.eigensolver = s.eigensolver;
  request.tolerance = s.eigen_tolerance;
  request.complete_clusters = s.complete_clusters;
  request.lambda_scale = spectrum_scale(wh, wm, out.bounding_length);
  Spectrum spectrum = solve_mode_spectrum(mats, active, out.quadrature.points, wm, request);
  out.eigen = std::move(spectrum.eigen);
  out.warnings.insert(out.warnings.end(), spectrum.warnings.begin(), spectrum.warnings.end());
  const long m = out.eigen.eigenvalues.size();
  stage("eigensolve");
  const double worst_residual = out.eigen.residuals.maxCoeff();
  log->info("eigen: {} modes by {}, lambda {:.6g} .. {:.6g} 1/s^2, max residual {:.2e}, |C^T M C - I| {:.2e}", m,
            out.eigen.solver, out.eigen.eigenvalues(0), out.eigen.eigenvalues(m - 1), worst_residual,
            out.eigen.orthonormality_error);
  if (worst_residual > 1e-6) {
    std::string w = "largest eigen residual " + std::to_string(worst_residual) + " exceeds 1e-6";
    out.warnings.push_back(w);
    log->warn("{}", w);
  }
  require(out.eigen.vectors.allFinite() && out.eigen.eigenvalues.allFinite(), "the eigen-solve produced non-finite values");
  long parts = 0;
  const long free = free_parts(mats.hessian, active, &parts);
  if (parts > 1)
    log->info("basis: the body is {} separate parts, {} of them free (each a zero-energy mode: it moves rigidly on its own)",
              parts, free);
  out.spurious_modes = count_spurious_modes(mats.hessian, mats.mass, out.eigen.eigenvalues, free);

  // 5. driven handles (driven_handles.hpp)
  const long nd = long(regions.driven.size());
  const MatrixX driven_active = driven_handle_coefficients(regions, active, out.quadrature.points, wh, mats.hessian);
  if (nd > 0) stage("driven");

  // 6. coefficients over all kernels (zero rows for left-out ones) and weights at the quadrature points
  out.basis.coefficients = MatrixX::Zero(K, m);
  out.basis.driven_coefficients = MatrixX::Zero(K, nd);
  for (long a = 0; a < Ka; ++a) {
    out.basis.coefficients.row(kernel_of[size_t(a)]) = out.eigen.vectors.row(a);
    if (nd > 0) out.basis.driven_coefficients.row(kernel_of[size_t(a)]) = driven_active.row(a);
  }
  // weights at the quadrature points straight from the blended basis already in hand
  out.weights = RowMatrixX::Zero(active.rows, m);
  out.driven_weights = RowMatrixX::Zero(active.rows, nd);
  tbb::parallel_for(0L, active.rows, [&](long p) {
    for (long e = active.row_start[size_t(p)]; e < active.row_start[size_t(p + 1)]; ++e) {
      const double v = active.value[size_t(e)];
      out.weights.row(p) += v * out.eigen.vectors.row(active.col[size_t(e)]);
      if (nd > 0) out.driven_weights.row(p) += v * driven_active.row(active.col[size_t(e)]);
    }
    for (long r = 0; r < nd; ++r) {
      Eigen::Vector3d gb;
      out.driven_weights(p, r) += regions.driven_profile(size_t(r), out.quadrature.points.row(p).transpose(), &gb);
    }
  });
  if (at_quadrature) *at_quadrature = out.basis.combine(active, out.quadrature.points, -1, true, &kernel_of);
  stage("weights");
  // the frame of the locking-free energy's pressure space (docs/locking.md), from the material
  // the modes integrate over, so that a reader of the file has the whole reduced model
  out.pressure = with_degree(pressure_frame(out.quadrature.points, out.quadrature.volumes), default_pressure_degree(m));
  return out;
}

}  // namespace freeform::modes
