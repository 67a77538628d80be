// The compact skinned output (include/freeform/io/skinning_file.hpp).
#include "freeform/io/skinning_file.hpp"

#include <hdf5.h>

#include "formats/hdf5_util.hpp"
#include "freeform/formats/atomic_file.hpp"

namespace freeform::io {

namespace h5 = formats::h5;

void write_skinning_file(const std::string& path, const SkinningFile& f) {
  const long P = f.rest.rows(), n = f.weights.W.cols();
  require(long(f.input_index.size()) == P && f.weights.W.rows() == P && f.weights.gradient.rows() == P &&
              f.weights.gradient.cols() == 3 * n,
          "internal: skinning file rows disagree");
  h5::quiet();
  formats::AtomicOutput out(path);
  {
    h5::Handle file = h5::create_file(out.temp_path());
    h5::Handle g = h5::create_group(file.get(), "points");
    h5::write_doubles(g.get(), "rest", f.rest.data(), hsize_t(P), 3);
    h5::write_ints(g.get(), "input_index", f.input_index);
    h5::write_doubles(g.get(), "weights", f.weights.W.data(), hsize_t(P), hsize_t(n), false, true);
    h5::write_doubles(g.get(), "weight_gradients", f.weights.gradient.data(), hsize_t(P), hsize_t(3 * n), false, true);
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = f.object_to_world;
    h5::write_doubles(file.get(), "object_to_world", T.data(), 4, 4);
    h5::Handle meta = h5::create_group(file.get(), "meta");
    h5::write_attribute(meta.get(), "format_version", 1L);
    h5::write_attribute(meta.get(), "input", f.input);
    h5::write_attribute(meta.get(), "input_hash", f.input_hash);
    h5::write_attribute(meta.get(), "input_scale", f.input_scale);
    h5::write_attribute(meta.get(), "handles", n);
    h5::write_attribute(meta.get(), "skinning",
                        std::string("x = X + sum_j W_j Z_j [X; 1], F = I + sum_j (W_j Z_j[:, :3] + Z_j [X; 1] gradW_j^T), "
                                    "Z_j from the trajectory's /frames/z (z[12 j + 4 r + c] = Z_j(r, c)), object frame; "
                                    "world = object_to_world [x; 1]"));
  }
  out.commit();
}

SkinningFile read_skinning_file(const std::string& path) {
  h5::quiet();
  h5::Handle file = h5::open_file(path);
  SkinningFile f;
  const RowMatrixX rest = h5::read_doubles(file.get(), "/points/rest", path);
  f.input_index = h5::read_ints(file.get(), "/points/input_index", path);
  f.weights.W = h5::read_doubles(file.get(), "/points/weights", path);
  f.weights.gradient = h5::read_doubles(file.get(), "/points/weight_gradients", path);
  const RowMatrixX T = h5::read_doubles(file.get(), "/object_to_world", path);
  const long P = rest.rows(), n = f.weights.W.cols();
  require(rest.cols() == 3 && long(f.input_index.size()) == P && f.weights.W.rows() == P && f.weights.gradient.rows() == P &&
              f.weights.gradient.cols() == 3 * n && T.rows() == 4 && T.cols() == 4,
          path + ": /points/rest (P x 3), input_index (P), weights (P x n), weight_gradients (P x 3n) and "
                 "/object_to_world (4 x 4) disagree in shape");
  f.rest = rest;
  f.object_to_world = T;
  h5::Handle meta(H5Gopen2(file.get(), "/meta", H5P_DEFAULT), H5Gclose);
  require(meta.valid(), path + ": no /meta group");
  f.input = h5::read_string_attribute(meta.get(), "input", path + ":/meta");
  f.input_hash = h5::read_string_attribute(meta.get(), "input_hash", path + ":/meta");
  f.input_scale = h5::read_double_attribute(meta.get(), "input_scale", path + ":/meta");
  return f;
}

}  // namespace freeform::io
