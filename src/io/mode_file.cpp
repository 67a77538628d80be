#include "freeform/io/mode_file.hpp"

#include <xxhash.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "freeform/formats/atomic_file.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/version.hpp"
#include "formats/hdf5_util.hpp"

namespace freeform::io {

namespace h5 = formats::h5;
using formats::AtomicOutput;

namespace {

RowMatrixX region_table(const std::vector<geometry::Region>& regions) {
  RowMatrixX t(long(regions.size()), 8);
  for (size_t i = 0; i < regions.size(); ++i) {
    const auto& r = regions[i];
    t.row(long(i)) << double(int(r.kind)), r.a.x(), r.a.y(), r.a.z(), r.b.x(), r.b.y(), r.b.z(), r.scalar;
  }
  return t;
}

std::vector<geometry::Region> regions_from_table(const RowMatrixX& t, const std::string& where) {
  std::vector<geometry::Region> out;
  if (t.cols() != 8 && t.rows() > 0) throw Error(where + " must have 8 columns");
  for (long i = 0; i < t.rows(); ++i) {
    const int kind = int(t(i, 0));
    require(kind >= 0 && kind <= 2 && t.row(i).allFinite(), where + " row " + std::to_string(i) + " is not a region");
    geometry::Region r;
    r.kind = geometry::Region::Kind(kind);
    r.a = t.row(i).segment<3>(1).transpose();
    r.b = t.row(i).segment<3>(4).transpose();
    r.scalar = t(i, 7);
    out.push_back(r);
  }
  return out;
}

void write_matrix(hid_t group, const std::string& name, const RowMatrixX& m, bool one_d = false) {
  h5::write_doubles(group, name, m.data(), one_d ? hsize_t(m.size()) : hsize_t(m.rows()), hsize_t(m.cols()), one_d);
}

void write_xdmf(const modes::ModeSet& ms, const std::string& h5_path, const std::string& xdmf_path) {
  AtomicOutput out(xdmf_path);
  {
    std::ofstream x(out.temp_path());
    require(x.good(), "cannot write '" + xdmf_path + "'");
    const std::string file = std::filesystem::path(h5_path).filename().string();
    const long Q = ms.quadrature.size(), m = ms.weights.cols(), nd = ms.driven_weights.cols();
    x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n  <Grid Name=\"quadrature\" GridType=\"Uniform\">\n";
    x << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << Q << "\" NodesPerElement=\"1\"/>\n";
    x << "   <Geometry GeometryType=\"XYZ\">\n    <DataItem Dimensions=\"" << Q
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file << ":/quadrature/points</DataItem>\n   </Geometry>\n";
    auto scalar = [&](const std::string& name, const std::string& path) {
      x << "   <Attribute Name=\"" << name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n    <DataItem Dimensions=\"" << Q
        << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file << ":" << path << "</DataItem>\n   </Attribute>\n";
    };
    scalar("volume", "/quadrature/volumes");
    scalar("density", "/quadrature/density");
    auto column = [&](const std::string& name, const std::string& path, long col, long cols) {
      x << "   <Attribute Name=\"" << name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "    <DataItem ItemType=\"HyperSlab\" Dimensions=\"" << Q << " 1\" Type=\"HyperSlab\">\n"
        << "     <DataItem Dimensions=\"3 2\" Format=\"XML\">0 " << col << " 1 1 " << Q << " 1</DataItem>\n"
        << "     <DataItem Dimensions=\"" << Q << " " << cols << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
        << file << ":" << path << "</DataItem>\n    </DataItem>\n   </Attribute>\n";
    };
    for (long j = 0; j < m; ++j) column("mode_" + std::to_string(j), "/modes/weights", j, m);
    for (long j = 0; j < nd; ++j) column("driven_" + std::to_string(j), "/modes/driven_weights", j, nd);
    x << "  </Grid>\n </Domain>\n</Xdmf>\n";
    require(x.good(), "cannot write '" + xdmf_path + "' (disk full?)");
  }
  out.commit();
}

// The checksum block: HDF5's user block (bytes HDF5 itself skips; h5py and ParaView open the
// file as usual) holds a line with the xxHash64 of everything after it. read_mode_file checks it
// before libhdf5 parses a byte: a corrupted file is refused cleanly instead of reaching HDF5's
// own parser, which fuzz_mode_file found reading freed memory on a damaged object header
// (libhdf5 1.10, H5O__msg_iterate_real from H5Aexists).
constexpr unsigned long kChecksumBlock = 512;
constexpr char kChecksumMagic[] = "FreeForm mode file\n";

std::string checksum_after_block(const std::string& path, unsigned long long& bytes) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(std::streamoff(kChecksumBlock));
  XXH64_state_t* state = XXH64_createState();
  XXH64_reset(state, 0);
  std::vector<char> buffer(1 << 16);
  bytes = 0;
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    XXH64_update(state, buffer.data(), size_t(in.gcount()));
    bytes += static_cast<unsigned long long>(in.gcount());
  }
  const XXH64_hash_t h = XXH64_digest(state);
  XXH64_freeState(state);
  char text[32];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return text;
}

void write_checksum_block_to(const std::string& path) {
  unsigned long long bytes = 0;
  const std::string hash = checksum_after_block(path, bytes);
  std::string block = std::string(kChecksumMagic) + "xxh64 " + hash + " bytes " + std::to_string(bytes) + "\n";
  block.resize(kChecksumBlock, '\0');
  std::fstream out(path, std::ios::binary | std::ios::in | std::ios::out);
  out.seekp(0);
  out.write(block.data(), std::streamsize(block.size()));
  out.flush();
  require(out.good(), "cannot write the checksum block of '" + path + "' (disk full?)");
}

/// The block is there and well formed (not yet whether the checksum matches); returns its line.
std::string verify_checksum_block_format(const std::string& path) {
  namespace fs = std::filesystem;
  require(fs::is_regular_file(path), "mode file '" + path + "' does not exist or is not a regular file");
  const std::string rebuild = "; rebuild it with ffbuild";
  std::string block(kChecksumBlock, '\0');
  {
    std::ifstream in(path, std::ios::binary);
    in.read(block.data(), std::streamsize(block.size()));
    require(in.gcount() == std::streamsize(kChecksumBlock) && block.rfind(kChecksumMagic, 0) == 0,
            "'" + path + "' is not a FreeForm mode file of format version " + std::to_string(mode_file_format_version) +
                " (no checksum block: corrupted, not a mode file, or written by an older FreeForm)" + rebuild);
  }
  return block.substr(sizeof kChecksumMagic - 1);
}

void verify_checksum_block(const std::string& path) {
  const std::string rebuild = "; rebuild it with ffbuild";
  std::istringstream line(verify_checksum_block_format(path));
  std::string tag, hash, bytes_tag;
  unsigned long long bytes = 0;
  line >> tag >> hash >> bytes_tag >> bytes;
  require(line && tag == "xxh64" && bytes_tag == "bytes", "'" + path + "' has a corrupted checksum block" + rebuild);
  unsigned long long actual_bytes = 0;
  const std::string actual = checksum_after_block(path, actual_bytes);
  require(actual_bytes == bytes, "'" + path + "' is corrupted: " + std::to_string(actual_bytes) + " bytes after the checksum block, " +
                                     std::to_string(bytes) + " when written (truncated or appended to)" + rebuild);
  require(actual == hash, "'" + path + "' is corrupted: its checksum (xxh64 " + actual + ") differs from the one written (" + hash +
                              ")" + rebuild);
}

}  // namespace

void write_mode_file(const modes::ModeSet& ms, const std::string& path, const std::string& xdmf_path) {
  AtomicOutput out(path);
  {
    h5::Handle file = h5::create_file(out.temp_path(), kChecksumBlock);
    const hid_t f = file.get();
    {
      h5::Handle g = h5::create_group(f, "modes");
      write_matrix(g.get(), "eigenvalues", ms.eigen.eigenvalues.transpose(), true);
      write_matrix(g.get(), "residuals", ms.eigen.residuals.transpose(), true);
      write_matrix(g.get(), "weights", ms.weights);
      write_matrix(g.get(), "driven_weights", ms.driven_weights);
      h5::write_attribute(g.get(), "solver", ms.eigen.solver);
      h5::write_attribute(g.get(), "sigma", ms.eigen.sigma);
      h5::write_attribute(g.get(), "orthonormality_error", ms.eigen.orthonormality_error);
      h5::write_attribute(g.get(), "iterations", long(ms.eigen.iterations));
    }
    {
      h5::Handle g = h5::create_group(f, "quadrature");
      write_matrix(g.get(), "points", ms.quadrature.points);
      write_matrix(g.get(), "volumes", ms.quadrature.volumes.transpose(), true);
      write_matrix(g.get(), "density", ms.materials.density.transpose(), true);
      write_matrix(g.get(), "lame", ms.materials.lame);
      h5::write_attribute(g.get(), "spacing", ms.quadrature.spacing);
    }
    {
      h5::Handle g = h5::create_group(f, "basis");
      const auto& b = ms.basis;
      write_matrix(g.get(), "kernel_centres", b.kernels.centres());
      write_matrix(g.get(), "kernel_radii", b.kernels.radii().transpose(), true);
      write_matrix(g.get(), "coefficients", b.coefficients);
      write_matrix(g.get(), "driven_coefficients", b.driven_coefficients);
      write_matrix(g.get(), "held_regions", region_table(b.regions.held));
      write_matrix(g.get(), "driven_regions", region_table(b.regions.driven));
      h5::write_attribute(g.get(), "basis_scale", b.kernels.basis_scale());
      h5::write_attribute(g.get(), "window", std::string("gaussian_c1: exp(-q^2/sigma^2) (1-q^2)^2, q = r/a"));
      h5::write_attribute(g.get(), "window_sigma", b.basis_options.window.sigma);
      h5::write_attribute(g.get(), "max_moment_condition", b.basis_options.max_condition);
      h5::write_attribute(g.get(), "underresolved_kernels_dropped", ms.underresolved_kernels);
      h5::write_attribute(g.get(), "blend_width", b.regions.blend_width);
      h5::write_attribute(g.get(), "active_kernels", ms.active_kernels);
    }
    if (ms.volume_boundary.F.rows() > 0) {
      // the closed surface the quadrature integrated over (the input mesh, or its alpha wrap)
      h5::Handle g = h5::create_group(f, "geometry");
      write_matrix(g.get(), "boundary_vertices", ms.volume_boundary.V);
      const auto& F = ms.volume_boundary.F;
      h5::write_ints(g.get(), "boundary_faces", std::vector<int>(F.data(), F.data() + F.size()));
      h5::write_attribute(g.get(), "volume_method", ms.volume_method);
      if (!ms.object_points.empty()) h5::write_ints(g.get(), "object_points", ms.object_points);
    }
    if (!ms.cubature.empty()) {
      // the fitted dynamics cubature: points of /quadrature and their weights
      h5::Handle g = h5::create_group(f, "cubature");
      h5::write_ints(g.get(), "source", std::vector<int>(ms.cubature.source.begin(), ms.cubature.source.end()));
      write_matrix(g.get(), "weights", ms.cubature.weights.transpose(), true);
      h5::write_attribute(g.get(), "modes", ms.cubature.modes);
      h5::write_attribute(g.get(), "tolerance", ms.cubature.tolerance);
      h5::write_attribute(g.get(), "training_residual", ms.cubature.training_residual);
      h5::write_attribute(g.get(), "validation_residual", ms.cubature.validation_residual);
    }
    if (!ms.pressure.empty()) {
      // the locking-free energy's pressure space: Legendre products in a principal frame
      h5::Handle g = h5::create_group(f, "pressure");
      write_matrix(g.get(), "center", ms.pressure.center.transpose(), true);
      write_matrix(g.get(), "axes", ms.pressure.axes);
      write_matrix(g.get(), "half_extent", ms.pressure.half_extent.transpose(), true);
      std::vector<int> e;
      for (const auto& k : ms.pressure.exponents) e.insert(e.end(), k.begin(), k.end());
      h5::write_ints(g.get(), "exponents", e);
    }
    {
      h5::Handle g = h5::create_group(f, "meta");
      h5::write_attribute(g.get(), "format_version", long(mode_file_format_version));
      h5::write_attribute(g.get(), "tool_version", std::string(FREEFORM_VERSION));
      h5::write_attribute(g.get(), "parameters", build_config_to_json(ms.settings));
      h5::write_attribute(g.get(), "input", ms.settings.input);
      h5::write_attribute(g.get(), "input_hash", ms.input_hash);
      h5::write_attribute(g.get(), "enclosed_volume", ms.enclosed_volume);
      h5::write_attribute(g.get(), "input_kind", std::string(option_name(ms.input_kind)));
      h5::write_attribute(g.get(), "volume_method", ms.volume_method);
      h5::write_attribute(g.get(), "input_volume", ms.input_volume);
      h5::write_attribute(g.get(), "bounding_length", ms.bounding_length);
      h5::write_attribute(g.get(), "max_moment_condition_seen", ms.moment.max_condition);
      nlohmann::json timings = nlohmann::json::object();
      for (const auto& [stage, t] : ms.timings) timings[stage] = t;
      h5::write_attribute(g.get(), "timings", timings.dump());
      nlohmann::json warnings = ms.warnings;
      h5::write_attribute(g.get(), "warnings", warnings.dump());
      RowMatrixX times(1, long(ms.timings.size()));
      for (size_t i = 0; i < ms.timings.size(); ++i) times(0, long(i)) = ms.timings[i].second;
      write_matrix(g.get(), "stage_seconds", times, true);
    }
    require(H5Fflush(f, H5F_SCOPE_GLOBAL) >= 0, "cannot flush '" + out.temp_path() + "' (disk full?)");
  }
  write_checksum_block_to(out.temp_path());  // the file is closed and complete: seal it
  out.commit();
  if (!xdmf_path.empty()) write_xdmf(ms, path, xdmf_path);
}

void reseal_mode_file(const std::string& path) {
  verify_checksum_block_format(path);
  write_checksum_block_to(path);
}

modes::ModeSet read_mode_file(const std::string& path) {
  verify_checksum_block(path);
  h5::Handle file = h5::open_file(path);
  const hid_t f = file.get();
  modes::ModeSet ms;
  require(h5::exists(f, "/meta"), "'" + path + "' is not a FreeForm mode file (no /meta group)");
  {
    h5::Handle g(H5Gopen2(f, "/meta", H5P_DEFAULT), H5Gclose);
    const long version = h5::read_long_attribute(g.get(), "format_version", path + ":/meta");
    require(version == mode_file_format_version,
            "'" + path + "' has mode file format version " + std::to_string(version) + " but this FreeForm (" +
                FREEFORM_VERSION + ") reads version " + std::to_string(mode_file_format_version) + "; rebuild it with ffbuild");
    ms.settings = parse_build_config(h5::read_string_attribute(g.get(), "parameters", path + ":/meta"), {},
                                     path + ":/meta/parameters");
    ms.input_hash = h5::read_string_attribute(g.get(), "input_hash", path + ":/meta");
    ms.enclosed_volume = h5::read_double_attribute(g.get(), "enclosed_volume", path + ":/meta");
    ms.bounding_length = h5::read_double_attribute(g.get(), "bounding_length", path + ":/meta");
    if (h5::has_attribute(g.get(), "input_kind")) {
      ms.input_kind = parse_option<geometry::InputKind>(h5::read_string_attribute(g.get(), "input_kind", path + ":/meta"),
                                                     path + ":/meta/input_kind");
      ms.volume_method = h5::read_string_attribute(g.get(), "volume_method", path + ":/meta");
      ms.input_volume = h5::read_double_attribute(g.get(), "input_volume", path + ":/meta");
    }
    // build timings (stage -> seconds), for tools that report speed beside error
    const auto timings = nlohmann::json::parse(h5::read_string_attribute(g.get(), "timings", path + ":/meta"), nullptr, false);
    if (timings.is_object())
      for (const auto& [stage, t] : timings.items())
        if (t.is_number()) ms.timings.emplace_back(stage, t.get<double>());
  }
  ms.quadrature.points = h5::read_doubles(f, "/quadrature/points", path);
  const long Q = ms.quadrature.points.rows();
  require(ms.quadrature.points.cols() == 3, path + ": /quadrature/points must be Q x 3");
  ms.quadrature.volumes = h5::read_doubles(f, "/quadrature/volumes", path).col(0);
  ms.materials.density = h5::read_doubles(f, "/quadrature/density", path).col(0);
  ms.materials.lame = h5::read_doubles(f, "/quadrature/lame", path);
  require(ms.quadrature.volumes.size() == Q && ms.materials.density.size() == Q && ms.materials.lame.rows() == Q &&
              ms.materials.lame.cols() == 2,
          path + ": /quadrature datasets disagree in size");
  ms.eigen.eigenvalues = h5::read_doubles(f, "/modes/eigenvalues", path).col(0);
  ms.eigen.residuals = h5::read_doubles(f, "/modes/residuals", path).col(0);
  ms.weights = h5::read_doubles(f, "/modes/weights", path);
  ms.driven_weights = h5::read_doubles(f, "/modes/driven_weights", path);
  const long m = ms.eigen.eigenvalues.size();
  require(ms.weights.rows() == Q && ms.weights.cols() == m, path + ": /modes/weights must be Q x m");

  const Points centres = h5::read_doubles(f, "/basis/kernel_centres", path);
  const VectorX radii = h5::read_doubles(f, "/basis/kernel_radii", path).col(0);
  require(centres.cols() == 3 && radii.size() == centres.rows(), path + ": /basis kernel datasets disagree");
  {
    h5::Handle g(H5Gopen2(f, "/basis", H5P_DEFAULT), H5Gclose);
    const double scale = h5::read_double_attribute(g.get(), "basis_scale", path + ":/basis");
    ms.basis.basis_options.window.sigma = h5::read_double_attribute(g.get(), "window_sigma", path + ":/basis");
    ms.basis.basis_options.max_condition = h5::read_double_attribute(g.get(), "max_moment_condition", path + ":/basis");
    ms.basis.regions.blend_width = h5::read_double_attribute(g.get(), "blend_width", path + ":/basis");
    ms.active_kernels = h5::read_long_attribute(g.get(), "active_kernels", path + ":/basis");
    require(std::isfinite(scale) && scale > 0 && ms.basis.basis_options.window.sigma > 0, path + ": /basis attributes are invalid");
    ms.basis.kernels = rkpm::KernelSet(centres, radii, scale);
  }
  ms.basis.coefficients = h5::read_doubles(f, "/basis/coefficients", path);
  ms.basis.driven_coefficients = h5::read_doubles(f, "/basis/driven_coefficients", path);
  require(ms.basis.coefficients.rows() == centres.rows() && ms.basis.coefficients.cols() == m,
          path + ": /basis/coefficients must be K x m");
  ms.basis.regions.held = regions_from_table(h5::read_doubles(f, "/basis/held_regions", path), path + ":/basis/held_regions");
  ms.basis.regions.driven = regions_from_table(h5::read_doubles(f, "/basis/driven_regions", path), path + ":/basis/driven_regions");
  const long nd = long(ms.basis.regions.driven.size());
  require(ms.basis.driven_coefficients.rows() == centres.rows() && ms.basis.driven_coefficients.cols() == nd &&
              ms.driven_weights.cols() == nd,
          path + ": driven handle datasets disagree with /basis/driven_regions");
  ms.eigen.vectors = ms.basis.coefficients;
  if (h5::exists(f, "/geometry")) {
    ms.volume_boundary.V = h5::read_doubles(f, "/geometry/boundary_vertices", path);
    const std::vector<int> faces = h5::read_ints(f, "/geometry/boundary_faces", path);
    const long nv = ms.volume_boundary.V.rows();
    require(ms.volume_boundary.V.cols() == 3 && faces.size() % 3 == 0 && ms.volume_boundary.V.allFinite(),
            path + ": /geometry/boundary_vertices must be V x 3 finite values and boundary_faces a multiple of 3 long");
    ms.volume_boundary.F.resize(long(faces.size() / 3), 3);
    for (size_t k = 0; k < faces.size(); ++k) {
      require(faces[k] >= 0 && faces[k] < nv, path + ": /geometry/boundary_faces has an index out of range");
      ms.volume_boundary.F(long(k / 3), int(k % 3)) = faces[k];
    }
    if (h5::exists(f, "/geometry/object_points")) {
      ms.object_points = h5::read_ints(f, "/geometry/object_points", path);
      for (size_t k = 0; k < ms.object_points.size(); ++k)
        require(ms.object_points[k] >= 0 && (k == 0 || ms.object_points[k] > ms.object_points[k - 1]),
                path + ": /geometry/object_points must be increasing point indices from 0");
      require(!ms.object_points.empty(), path + ": /geometry/object_points is empty (the object has no point)");
    }
  }
  if (h5::exists(f, "/cubature")) {
    h5::Handle g(H5Gopen2(f, "/cubature", H5P_DEFAULT), H5Gclose);
    const std::string where = path + ":/cubature";
    const std::vector<int> source = h5::read_ints(f, "/cubature/source", path);
    const RowMatrixX w = h5::read_doubles(f, "/cubature/weights", path);
    ms.cubature.modes = h5::read_long_attribute(g.get(), "modes", where);
    ms.cubature.tolerance = h5::read_double_attribute(g.get(), "tolerance", where);
    ms.cubature.training_residual = h5::read_double_attribute(g.get(), "training_residual", where);
    ms.cubature.validation_residual = h5::read_double_attribute(g.get(), "validation_residual", where);
    require(long(source.size()) == w.size() && !source.empty() && ms.cubature.modes == m,
            where + " must hold as many weights as point indices, for the file's " + std::to_string(m) + " modes");
    ms.cubature.weights = Eigen::Map<const VectorX>(w.data(), w.size());
    require(ms.cubature.weights.allFinite() && ms.cubature.weights.minCoeff() > 0, where + "/weights must be finite and positive");
    for (int q : source) {
      require(q >= 0 && q < ms.quadrature.size(), where + "/source has an index outside the quadrature");
      ms.cubature.source.push_back(q);
    }
  }
  if (h5::exists(f, "/pressure")) {
    const std::string where = path + ":/pressure";
    const RowMatrixX c = h5::read_doubles(f, "/pressure/center", path);
    const RowMatrixX a = h5::read_doubles(f, "/pressure/axes", path);
    const RowMatrixX h = h5::read_doubles(f, "/pressure/half_extent", path);
    const std::vector<int> e = h5::read_ints(f, "/pressure/exponents", path);
    require(c.size() == 3 && a.rows() == 3 && a.cols() == 3 && h.size() == 3 && c.allFinite() && a.allFinite() &&
                h.allFinite() && h.minCoeff() > 0 && !e.empty() && e.size() % 3 == 0,
            where + " must hold a centre (3), axes (3 x 3), positive half extents (3) and exponents (K x 3)");
    require((a.transpose() * a - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9, where + "/axes must be orthonormal");
    ms.pressure.center = Eigen::Map<const Eigen::Vector3d>(c.data());
    ms.pressure.axes = a;
    ms.pressure.half_extent = Eigen::Map<const Eigen::Vector3d>(h.data());
    for (size_t k = 0; k < e.size(); k += 3) {
      for (size_t a = 0; a < 3; ++a)  // ffbuild writes degrees below 10; the bound keeps evaluation finite
        require(e[k + a] >= 0 && e[k + a] <= 32, where + "/exponents must be Legendre degrees between 0 and 32");
      ms.pressure.exponents.push_back({e[k], e[k + 1], e[k + 2]});
    }
  }
  require(ms.weights.allFinite() && ms.basis.coefficients.allFinite() && ms.quadrature.points.allFinite(),
          path + ": the mode file holds non-finite values (corrupted?)");
  return ms;
}

}  // namespace freeform::io
