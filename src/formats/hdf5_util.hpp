#pragma once
// Thin RAII and error-checking layer over the HDF5 C API, for the mode and trajectory files.
#include <hdf5.h>

#include <string>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/core/types.hpp"

namespace freeform::formats::h5 {

class Handle {
public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    std::swap(id_, o.id_);
    std::swap(close_, o.close_);
    return *this;
  }
  ~Handle() { if (id_ >= 0 && close_) close_(id_); }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

/// Silences HDF5's own error printing (errors become freeform::Error messages instead).
void quiet();
/// `userblock` bytes (0 or a power of two >= 512) are reserved at the start for the caller.
Handle create_file(const std::string& path, unsigned long userblock = 0);
Handle open_file(const std::string& path, bool writable = false);
Handle create_group(hid_t parent, const std::string& name);
bool exists(hid_t parent, const std::string& path);

/// rows x cols doubles in row-major order; one_d writes a 1-D dataset of `rows` instead;
/// as_float32 stores them as 32-bit floats (HDF5 rounds on writing).
void write_doubles(hid_t parent, const std::string& name, const double* data, hsize_t rows, hsize_t cols,
                   bool one_d = false, bool as_float32 = false);
void write_ints(hid_t parent, const std::string& name, const std::vector<int>& data);
void write_attribute(hid_t object, const std::string& name, const std::string& value);
void write_attribute(hid_t object, const std::string& name, double value);
void write_attribute(hid_t object, const std::string& name, long value);

/// Reads a 1-D or 2-D double dataset (1-D comes back as rows x 1).
RowMatrixX read_doubles(hid_t file, const std::string& path, const std::string& file_name);
std::vector<int> read_ints(hid_t file, const std::string& path, const std::string& file_name);
std::string read_string_attribute(hid_t object, const std::string& name, const std::string& where);
double read_double_attribute(hid_t object, const std::string& name, const std::string& where);
long read_long_attribute(hid_t object, const std::string& name, const std::string& where);
bool has_attribute(hid_t object, const std::string& name);

}  // namespace freeform::formats::h5
