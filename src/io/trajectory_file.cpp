#include "freeform/io/trajectory_file.hpp"

#include <limits>

#include "freeform/core/error.hpp"
#include "freeform/formats/atomic_file.hpp"
#include "formats/hdf5_util.hpp"

namespace freeform::io {

namespace h5 = formats::h5;
using formats::AtomicOutput;

namespace {
h5::Handle extendible(hid_t parent, const std::string& name, int rank, const hsize_t* tail, hid_t type) {
  hsize_t dims[3] = {0, rank > 1 ? tail[0] : 0, rank > 2 ? tail[1] : 0};
  hsize_t maxd[3] = {H5S_UNLIMITED, dims[1], dims[2]};
  hsize_t chunk[3] = {16, std::max<hsize_t>(1, dims[1]), std::max<hsize_t>(1, dims[2])};
  h5::Handle space(H5Screate_simple(rank, dims, maxd), H5Sclose);
  h5::Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_chunk(props.get(), rank, chunk);
  h5::Handle set(H5Dcreate2(parent, name.c_str(), type, space.get(), H5P_DEFAULT, props.get(), H5P_DEFAULT), H5Dclose);
  require(set.valid(), "cannot create trajectory dataset " + name);
  return set;
}

void append_rows(hid_t set, hsize_t row, int rank, const hsize_t* tail, const void* data, hid_t memtype) {
  hsize_t dims[3] = {row + 1, rank > 1 ? tail[0] : 0, rank > 2 ? tail[1] : 0};
  require(H5Dset_extent(set, dims) >= 0, "cannot extend a trajectory dataset");
  h5::Handle file_space(H5Dget_space(set), H5Sclose);
  hsize_t start[3] = {row, 0, 0}, count[3] = {1, dims[1], dims[2]};
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr);
  h5::Handle mem(H5Screate_simple(rank, count, nullptr), H5Sclose);
  require(H5Dwrite(set, memtype, mem.get(), file_space.get(), H5P_DEFAULT, data) >= 0,
          "cannot write a trajectory frame (disk full?)");
}
}  // namespace

struct TrajectoryWriter::Impl {
  h5::Handle file;
  h5::Handle time, z, energy, iterations, gradient, converged, probes, contact, estimate, probe_error;
  bool estimates = false;
  hsize_t state = 0, P = 0, C = 0, frames = 0;
  std::string path;
};

TrajectoryWriter::TrajectoryWriter(const std::string& path, long state_size, const Points& probe_rest,
                                   const std::string& scene_json, const std::string& method,
                                   const std::vector<std::string>& contact_names, const TrajectoryExtras& extras)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.path = path;
  s.state = hsize_t(state_size);
  s.P = hsize_t(probe_rest.rows());
  s.C = hsize_t(contact_names.size());
  h5::quiet();
  h5::Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  // Built under a temporary name and moved into place once its structure is on disk, so the
  // target is never an unfinished HDF5 file: a run killed before its first frame leaves either
  // no trajectory or one with zero frames.
  AtomicOutput out(path);
  hid_t f = H5Fcreate(out.temp_path().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
  require(f >= 0, "cannot create trajectory file '" + path + "' (is the directory writable?)");
  s.file = h5::Handle(f, H5Fclose);
  {
    h5::Handle meta = h5::create_group(f, "meta");
    h5::write_attribute(meta.get(), "format_version", 1L);
    h5::write_attribute(meta.get(), "scene", scene_json);
    h5::write_attribute(meta.get(), "method", method);
    h5::write_attribute(meta.get(), "z_layout", state_size > 0 ? std::string("z[12 j + 4 r + c] = Z_j(r, c), x = X + sum_j W_j Z_j [X; 1]")
                                                               : std::string("none (full-order run: no reduced state)"));
    if (!extras.modes_choice.empty()) h5::write_attribute(meta.get(), "modes_choice", extras.modes_choice);
  }
  h5::Handle frames = h5::create_group(f, "frames");
  h5::Handle probes = h5::create_group(f, "probes");
  RowMatrixX rest = probe_rest;
  h5::write_doubles(probes.get(), "rest", rest.data(), s.P, 3);
  const hsize_t one[1] = {s.state}, three[1] = {3}, p3[2] = {s.P, 3};
  s.time = extendible(frames.get(), "time", 1, nullptr, H5T_IEEE_F64LE);
  s.z = extendible(frames.get(), "z", 2, one, H5T_IEEE_F64LE);
  s.energy = extendible(frames.get(), "energy", 2, three, H5T_IEEE_F64LE);
  s.iterations = extendible(frames.get(), "newton_iterations", 1, nullptr, H5T_STD_I32LE);
  s.gradient = extendible(frames.get(), "gradient_norm", 1, nullptr, H5T_IEEE_F64LE);
  s.converged = extendible(frames.get(), "converged", 1, nullptr, H5T_STD_I32LE);
  s.probes = extendible(probes.get(), "positions", 3, p3, H5T_IEEE_F64LE);
  h5::write_attribute(frames.get(), "energy_columns", std::string("elastic, kinetic, total (J)"));
  if (s.C > 0) {
    const hsize_t c3[2] = {s.C, 3};
    s.contact = extendible(frames.get(), "contact_forces", 3, c3, H5T_IEEE_F64LE);
    std::string names;
    for (const auto& n : contact_names) names += (names.empty() ? "" : "; ") + n;
    h5::write_attribute(frames.get(), "contact_bodies", names);
    h5::write_attribute(frames.get(), "contact_forces_unit", std::string("N, world frame, force of each body on the object"));
  }
  if (extras.error_estimates) {
    // created now: SWMR writing allows no new datasets once it has started
    s.estimates = true;
    const hsize_t seven[1] = {7};
    s.estimate = extendible(frames.get(), "error_estimate", 2, seven, H5T_IEEE_F64LE);
    h5::write_attribute(s.estimate.get(), "columns", std::string(kEstimateColumns));
    h5::write_attribute(s.estimate.get(), "meaning",
                        std::string("a-posteriori estimate of the frame's error (docs/accuracy.md, \"Error estimates\"); NaN: not estimated"));
    s.probe_error = extendible(probes.get(), "estimated_error", 3, p3, H5T_IEEE_F64LE);
  }
  require(H5Fstart_swmr_write(f) >= 0, "cannot start SWMR writing of '" + path + "'");
  require(H5Fflush(f, H5F_SCOPE_GLOBAL) >= 0, "cannot flush trajectory '" + path + "' (disk full?)");
  out.commit();
}

TrajectoryWriter::~TrajectoryWriter() = default;

void TrajectoryWriter::append(const FrameRecord& fr) {
  Impl& s = *impl_;
  require(hsize_t(fr.z.size()) == s.state, "trajectory frame has the wrong state size");
  require(hsize_t(fr.probes.rows()) == s.P, "trajectory frame has the wrong number of probes");
  const hsize_t row = s.frames;
  const hsize_t one[1] = {s.state}, three[1] = {3}, p3[2] = {s.P, 3};
  append_rows(s.time.get(), row, 1, nullptr, &fr.time, H5T_NATIVE_DOUBLE);
  if (s.state > 0) {
    append_rows(s.z.get(), row, 2, one, fr.z.data(), H5T_NATIVE_DOUBLE);
  } else {
    const hsize_t dims[2] = {row + 1, 0};
    require(H5Dset_extent(s.z.get(), dims) >= 0, "cannot extend /frames/z");
  }
  const double e[3] = {fr.elastic_energy, fr.kinetic_energy, fr.total_energy};
  append_rows(s.energy.get(), row, 2, three, e, H5T_NATIVE_DOUBLE);
  const int it = fr.newton_iterations, conv = fr.converged ? 1 : 0;
  append_rows(s.iterations.get(), row, 1, nullptr, &it, H5T_NATIVE_INT);
  append_rows(s.gradient.get(), row, 1, nullptr, &fr.gradient_norm, H5T_NATIVE_DOUBLE);
  append_rows(s.converged.get(), row, 1, nullptr, &conv, H5T_NATIVE_INT);
  if (s.C > 0) {
    require(hsize_t(fr.contact_forces.rows()) == s.C, "trajectory frame has the wrong number of contact forces");
    RowMatrixX forces = fr.contact_forces;
    const hsize_t c3[2] = {s.C, 3};
    append_rows(s.contact.get(), row, 3, c3, forces.data(), H5T_NATIVE_DOUBLE);
  }
  if (s.estimates) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    double row7[7] = {nan, nan, nan, nan, nan, nan, nan};
    RowMatrixX err = RowMatrixX::Constant(long(s.P), 3, nan);
    if (fr.estimate) {
      const EstimateRecord& e = *fr.estimate;
      const double values[7] = {double(e.modes), double(e.enlarged_modes), e.probe_mse, e.probe_max, e.body_mse, e.body_max, e.seconds};
      std::copy(values, values + 7, row7);
      if (e.probe_error.rows() == long(s.P)) err = e.probe_error;
    }
    const hsize_t seven[1] = {7};
    append_rows(s.estimate.get(), row, 2, seven, row7, H5T_NATIVE_DOUBLE);
    if (s.P > 0) append_rows(s.probe_error.get(), row, 3, p3, err.data(), H5T_NATIVE_DOUBLE);
    else {
      const hsize_t dims[3] = {row + 1, 0, 3};
      require(H5Dset_extent(s.probe_error.get(), dims) >= 0, "cannot extend /probes/estimated_error");
    }
  }
  RowMatrixX probes = fr.probes;
  if (s.P > 0) {
    append_rows(s.probes.get(), row, 3, p3, probes.data(), H5T_NATIVE_DOUBLE);
  } else {
    const hsize_t dims[3] = {row + 1, 0, 3};
    require(H5Dset_extent(s.probes.get(), dims) >= 0, "cannot extend /probes/positions");
  }
  require(H5Fflush(s.file.get(), H5F_SCOPE_GLOBAL) >= 0, "cannot flush trajectory '" + s.path + "' (disk full?)");
  ++s.frames;
}

long TrajectoryWriter::frames() const { return long(impl_->frames); }

Trajectory read_trajectory(const std::string& path) {
  h5::quiet();
  require(H5Fis_hdf5(path.c_str()) > 0, "'" + path + "' is not an HDF5 file");
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT);
  if (f < 0) f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  require(f >= 0, "cannot open trajectory '" + path + "'");
  h5::Handle file(f, H5Fclose);
  Trajectory t;
  t.time = h5::read_doubles(f, "/frames/time", path).col(0);
  t.z = h5::read_doubles(f, "/frames/z", path);
  // a writer killed between the datasets of one frame leaves them one apart: keep complete frames
  const long frames = std::min<long>(t.time.size(), t.z.rows());
  t.newton_iterations = VectorX::Zero(frames);
  {
    const auto its = h5::read_ints(f, "/frames/newton_iterations", path);
    for (long i = 0; i < frames && i < long(its.size()); ++i) t.newton_iterations(i) = its[size_t(i)];
  }
  // probes: frames x P x 3
  h5::Handle set(H5Dopen2(f, "/probes/positions", H5P_DEFAULT), H5Dclose);
  require(set.valid(), path + ": no /probes/positions");
  h5::Handle space(H5Dget_space(set.get()), H5Sclose);
  hsize_t dims[3] = {0, 0, 0};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  std::vector<double> all(dims[0] * dims[1] * dims[2]);
  if (!all.empty())
    require(H5Dread(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, all.data()) >= 0, path + ": cannot read probes");
  const long complete = std::min<long>(frames, long(dims[0]));
  t.time.conservativeResize(complete);
  t.z.conservativeResize(complete, Eigen::NoChange);
  t.newton_iterations.conservativeResize(complete);
  for (hsize_t i = 0; i < hsize_t(complete); ++i) {
    RowMatrixX p(long(dims[1]), 3);
    for (hsize_t j = 0; j < dims[1] * 3; ++j) p.data()[j] = all[i * dims[1] * 3 + j];
    t.probes.push_back(p);
  }
  // contact forces: frames x C x 3, when the run had contact
  if (h5::exists(f, "/frames/contact_forces")) {
    h5::Handle cset(H5Dopen2(f, "/frames/contact_forces", H5P_DEFAULT), H5Dclose);
    h5::Handle cspace(H5Dget_space(cset.get()), H5Sclose);
    hsize_t cdims[3] = {0, 0, 0};
    H5Sget_simple_extent_dims(cspace.get(), cdims, nullptr);
    std::vector<double> forces(cdims[0] * cdims[1] * cdims[2]);
    if (!forces.empty())
      require(H5Dread(cset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, forces.data()) >= 0,
              path + ": cannot read contact forces");
    for (hsize_t i = 0; i < std::min<hsize_t>(hsize_t(complete), cdims[0]); ++i) {
      RowMatrixX c(long(cdims[1]), 3);
      for (hsize_t j = 0; j < cdims[1] * 3; ++j) c.data()[j] = forces[i * cdims[1] * 3 + j];
      t.contact_forces.push_back(c);
    }
    h5::Handle frames_group(H5Gopen2(f, "/frames", H5P_DEFAULT), H5Gclose);
    std::string names = h5::read_string_attribute(frames_group.get(), "contact_bodies", path + ":/frames");
    for (size_t at = 0; !names.empty();) {
      at = names.find("; ");
      t.contact_bodies.push_back(names.substr(0, at));
      names = at == std::string::npos ? "" : names.substr(at + 2);
    }
  }
  if (h5::exists(f, "/frames/error_estimate")) {
    t.error_estimate = h5::read_doubles(f, "/frames/error_estimate", path);
    t.error_estimate.conservativeResize(std::min<long>(complete, t.error_estimate.rows()), Eigen::NoChange);
  }
  if (h5::exists(f, "/meta")) {
    h5::Handle meta(H5Gopen2(f, "/meta", H5P_DEFAULT), H5Gclose);
    if (H5Aexists(meta.get(), "modes_choice") > 0) t.modes_choice = h5::read_string_attribute(meta.get(), "modes_choice", path + ":/meta");
  }
  return t;
}

}  // namespace freeform::io
