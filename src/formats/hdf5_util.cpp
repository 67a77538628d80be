#include "formats/hdf5_util.hpp"

namespace freeform::formats::h5 {

void quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

Handle create_file(const std::string& path, unsigned long userblock) {
  quiet();
  hid_t fcpl = H5P_DEFAULT;
  if (userblock > 0) {
    fcpl = H5Pcreate(H5P_FILE_CREATE);
    require(fcpl >= 0 && H5Pset_userblock(fcpl, hsize_t(userblock)) >= 0, "cannot reserve an HDF5 user block");
  }
  hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, H5P_DEFAULT);
  if (fcpl != H5P_DEFAULT) H5Pclose(fcpl);
  require(f >= 0, "cannot create HDF5 file '" + path + "' (is the directory writable?)");
  return Handle(f, H5Fclose);
}

Handle open_file(const std::string& path, bool writable) {
  quiet();
  require(H5Fis_hdf5(path.c_str()) > 0, "'" + path + "' is not an HDF5 file (missing, unreadable or corrupted)");
  hid_t f = H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT);
  require(f >= 0, "cannot open HDF5 file '" + path + "'");
  return Handle(f, H5Fclose);
}

Handle create_group(hid_t parent, const std::string& name) {
  hid_t g = H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  require(g >= 0, "cannot create HDF5 group '" + name + "'");
  return Handle(g, H5Gclose);
}

bool exists(hid_t parent, const std::string& path) {
  // check each component, since H5Lexists fails on a missing intermediate group
  size_t pos = 0;
  while (true) {
    pos = path.find('/', pos + 1);
    const std::string part = path.substr(0, pos);
    if (!part.empty() && part != "/" && H5Lexists(parent, part.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

void write_doubles(hid_t parent, const std::string& name, const double* data, hsize_t rows, hsize_t cols,
                   bool one_d, bool as_float32) {
  const hsize_t dims[2] = {rows, cols};
  Handle space(H5Screate_simple(one_d ? 1 : 2, dims, nullptr), H5Sclose);
  Handle set(H5Dcreate2(parent, name.c_str(), as_float32 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                        H5P_DEFAULT, H5P_DEFAULT),
             H5Dclose);
  require(set.valid(), "cannot create HDF5 dataset '" + name + "'");
  if (rows * (one_d ? 1 : cols) > 0)
    require(H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0,
            "cannot write HDF5 dataset '" + name + "' (disk full?)");
}

void write_ints(hid_t parent, const std::string& name, const std::vector<int>& data) {
  const hsize_t dims[1] = {data.size()};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  Handle set(H5Dcreate2(parent, name.c_str(), H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
             H5Dclose);
  require(set.valid(), "cannot create HDF5 dataset '" + name + "'");
  if (!data.empty())
    require(H5Dwrite(set.get(), H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) >= 0,
            "cannot write HDF5 dataset '" + name + "' (disk full?)");
}

void write_attribute(hid_t object, const std::string& name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  require(attr.valid(), "cannot create HDF5 attribute '" + name + "'");
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  require(H5Awrite(attr.get(), type.get(), padded.data()) >= 0, "cannot write HDF5 attribute '" + name + "'");
}

void write_attribute(hid_t object, const std::string& name, double value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(object, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  require(attr.valid() && H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value) >= 0, "cannot write attribute '" + name + "'");
}

void write_attribute(hid_t object, const std::string& name, long value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(object, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  require(attr.valid() && H5Awrite(attr.get(), H5T_NATIVE_LONG, &value) >= 0, "cannot write attribute '" + name + "'");
}

namespace {
/// A dataset's declared size must fit in its file (FreeForm writes uncompressed data): a
/// corrupted header is refused before anything is allocated.
void require_fits(hid_t set, double bytes, const std::string& path, const std::string& file_name) {
  hsize_t file_size = 0;
  const hid_t file = H5Iget_file_id(set);
  if (file >= 0) {
    H5Fget_filesize(file, &file_size);
    H5Fclose(file);
  }
  require(bytes <= double(file_size), "dataset " + path + " in '" + file_name + "' declares " + std::to_string(bytes) +
                                          " bytes but the file has " + std::to_string(file_size) + " (corrupted?)");
}
}  // namespace

RowMatrixX read_doubles(hid_t file, const std::string& path, const std::string& file_name) {
  require(exists(file, path), "'" + file_name + "' has no dataset " + path);
  Handle set(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  require(set.valid(), "cannot open dataset " + path + " in '" + file_name + "'");
  Handle space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  require(rank == 1 || rank == 2, "dataset " + path + " in '" + file_name + "' must be 1-D or 2-D");
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  Handle type(H5Dget_type(set.get()), H5Tclose);
  require(type.valid() && H5Tget_class(type.get()) == H5T_FLOAT,
          "dataset " + path + " in '" + file_name + "' must hold floating-point numbers");
  const double bytes_each = double(H5Tget_size(type.get()));  // 8, or 4 for the float32 datasets
  require_fits(set.get(), bytes_each * double(dims[0]) * double(rank == 2 ? dims[1] : 1), path, file_name);
  RowMatrixX out(long(dims[0]), long(rank == 2 ? dims[1] : 1));
  if (out.size() > 0)
    require(H5Dread(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0,
            "cannot read dataset " + path + " in '" + file_name + "' (corrupted?)");
  return out;
}

std::vector<int> read_ints(hid_t file, const std::string& path, const std::string& file_name) {
  require(exists(file, path), "'" + file_name + "' has no dataset " + path);
  Handle set(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  Handle space(H5Dget_space(set.get()), H5Sclose);
  require(set.valid() && H5Sget_simple_extent_ndims(space.get()) == 1, "dataset " + path + " must be 1-D");
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space.get(), &n, nullptr);
  require_fits(set.get(), 4.0 * double(n), path, file_name);
  std::vector<int> out(n);
  if (n > 0)
    require(H5Dread(set.get(), H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0,
            "cannot read dataset " + path + " in '" + file_name + "'");
  return out;
}

bool has_attribute(hid_t object, const std::string& name) { return H5Aexists(object, name.c_str()) > 0; }

std::string read_string_attribute(hid_t object, const std::string& name, const std::string& where) {
  require(has_attribute(object, name), where + " has no attribute '" + name + "'");
  Handle attr(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  require(H5Tget_class(type.get()) == H5T_STRING, "attribute '" + name + "' of " + where + " is not a string");
  require(H5Tis_variable_str(type.get()) <= 0, "attribute '" + name + "' of " + where + " is a variable-length string");
  const size_t size = H5Tget_size(type.get());
  std::string value(size, '\0');
  Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), size);
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  require(H5Aread(attr.get(), mem.get(), value.data()) >= 0, "cannot read attribute '" + name + "' of " + where);
  while (!value.empty() && value.back() == '\0') value.pop_back();
  return value;
}

double read_double_attribute(hid_t object, const std::string& name, const std::string& where) {
  require(has_attribute(object, name), where + " has no attribute '" + name + "'");
  Handle attr(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose);
  double v = 0;
  require(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) >= 0, "cannot read attribute '" + name + "' of " + where);
  return v;
}

long read_long_attribute(hid_t object, const std::string& name, const std::string& where) {
  require(has_attribute(object, name), where + " has no attribute '" + name + "'");
  Handle attr(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose);
  long v = 0;
  require(H5Aread(attr.get(), H5T_NATIVE_LONG, &v) >= 0, "cannot read attribute '" + name + "' of " + where);
  return v;
}

}  // namespace freeform::formats::h5
