// PLY reading and writing that keeps the file's layout (include/freeform/formats/ply_file.hpp).
// Every count in a header is checked against the bytes the file has before anything is
// allocated, so a corrupted header is an error, never a huge allocation or a long read.
#include "freeform/formats/ply_file.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <type_traits>

#include "freeform/core/error.hpp"
#include "freeform/formats/atomic_file.hpp"

namespace freeform::formats {

namespace {

struct TypeInfo {
  PlyType type;
  const char* name;      // the name we write
  const char* alias;     // the other name the format allows
  int bytes;
};
constexpr TypeInfo kTypes[] = {
    {PlyType::Int8, "char", "int8", 1},     {PlyType::UInt8, "uchar", "uint8", 1},
    {PlyType::Int16, "short", "int16", 2},  {PlyType::UInt16, "ushort", "uint16", 2},
    {PlyType::Int32, "int", "int32", 4},    {PlyType::UInt32, "uint", "uint32", 4},
    {PlyType::Float32, "float", "float32", 4}, {PlyType::Float64, "double", "float64", 8},
};

const TypeInfo& info(PlyType t) { return kTypes[int(t)]; }

bool parse_type(const std::string& s, PlyType& out) {
  for (const auto& t : kTypes)
    if (s == t.name || s == t.alias) {
      out = t.type;
      return true;
    }
  return false;
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

/// A value that fits the type exactly (integers in range, integral); floats are always allowed.
bool representable(double v, PlyType t) {
  if (t == PlyType::Float32 || t == PlyType::Float64) return true;
  if (!std::isfinite(v) || v != std::floor(v)) return false;
  switch (t) {
    case PlyType::Int8: return v >= -128 && v <= 127;
    case PlyType::UInt8: return v >= 0 && v <= 255;
    case PlyType::Int16: return v >= -32768 && v <= 32767;
    case PlyType::UInt16: return v >= 0 && v <= 65535;
    case PlyType::Int32: return v >= -2147483648.0 && v <= 2147483647.0;
    case PlyType::UInt32: return v >= 0 && v <= 4294967295.0;
    default: return true;
  }
}

/// The value of type t at `at` (its bytes swapped first when `swap`).
inline double decode(const char* at, PlyType t, bool swap) {
  const int n = info(t).bytes;
  unsigned char b[8];
  std::memcpy(b, at, size_t(n));
  if (swap)
    for (int i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  switch (t) {
    case PlyType::Int8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
    case PlyType::UInt8: return b[0];
    case PlyType::Int16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
    case PlyType::UInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
    case PlyType::Int32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    case PlyType::UInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case PlyType::Float32: { float v; std::memcpy(&v, b, 4); return double(v); }
    case PlyType::Float64: { double v; std::memcpy(&v, b, 8); return v; }
  }
  return 0;
}

/// Bounds-checked reader of a binary body.
class BinaryCursor {
public:
  BinaryCursor(const std::vector<char>& data, size_t start, bool swap, std::string source)
      : data_(data), pos_(start), swap_(swap), source_(std::move(source)) {}

  template <class Where>
  double read(PlyType t, const Where& where) {
    const int n = info(t).bytes;
    if (pos_ + size_t(n) > data_.size())
      throw Error("PLY file '" + source_ + "' is truncated: it ends inside " + where());
    const double v = decode(data_.data() + pos_, t, swap_);
    pos_ += size_t(n);
    return v;
  }
  size_t remaining() const { return data_.size() - pos_; }
  size_t position() const { return pos_; }
  const char* here() const { return data_.data() + pos_; }
  void skip(size_t bytes) { pos_ += bytes; }
  bool swaps() const { return swap_; }

private:
  const std::vector<char>& data_;
  size_t pos_;
  bool swap_;
  std::string source_;
};

/// Whitespace-separated tokens of an ASCII body.
class AsciiCursor {
public:
  AsciiCursor(const std::vector<char>& data, size_t start, std::string source)
      : data_(data), pos_(start), source_(std::move(source)) {}

  template <class Where>
  double read(PlyType t, const Where& where) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    if (pos_ >= data_.size()) throw Error("PLY file '" + source_ + "' is truncated: it ends inside " + where());
    size_t end = pos_;
    while (end < data_.size() && !std::isspace(static_cast<unsigned char>(data_[end]))) ++end;
    const std::string token(data_.data() + pos_, end - pos_);
    pos_ = end;
    char* stop = nullptr;
    const double v = std::strtod(token.c_str(), &stop);
    if (token.empty() || stop != token.c_str() + token.size())
      throw Error("PLY file '" + source_ + "': '" + token + "' in " + where() + " is not a number");
    if (!representable(v, t))
      throw Error("PLY file '" + source_ + "': " + token + " in " + where() + " is not a valid " + info(t).name);
    return v;
  }
  size_t remaining() const { return data_.size() - pos_; }

private:
  const std::vector<char>& data_;
  size_t pos_;
  std::string source_;
};

/// The input file, opened to read (a clear error when it is missing or no regular file).
std::ifstream open_input(const std::string& path) {
  namespace fs = std::filesystem;
  require(fs::exists(path), "input file '" + path + "' does not exist");
  require(fs::is_regular_file(path), "input '" + path + "' is not a regular file");
  std::ifstream in(path, std::ios::binary);
  require(in.good(), "input file '" + path + "' cannot be opened for reading");
  return in;
}

std::vector<char> read_all(const std::string& path) {
  namespace fs = std::filesystem;
  std::ifstream in = open_input(path);
  // one read of the file's size (a stream iterator reads byte by byte: 20 MB/s)
  std::vector<char> data(size_t(fs::file_size(path)));
  in.read(data.data(), std::streamsize(data.size()));
  data.resize(size_t(in.gcount()));
  require(!data.empty(), "input file '" + path + "' is empty");
  return data;
}

/// The start of the file up to its end_header line (or all of it when there is none): a header
/// without the body, which may be hundreds of MB.
std::vector<char> read_head(const std::string& path) {
  std::ifstream in = open_input(path);
  std::vector<char> data;
  const std::string end = "end_header";
  for (;;) {
    const size_t at = data.size();
    data.resize(at + 65536);
    in.read(data.data() + at, 65536);
    data.resize(at + size_t(in.gcount()));
    const size_t from = at > end.size() ? at - end.size() : 0;
    if (in.gcount() == 0 || std::search(data.begin() + long(from), data.end(), end.begin(), end.end()) != data.end()) break;
  }
  require(!data.empty(), "input file '" + path + "' is empty");
  return data;
}

/// Parses the header; returns the offset of the body.
size_t parse_header(const std::vector<char>& data, const std::string& path, PlyFile& ply) {
  size_t pos = 0;
  long line_no = 0;
  auto next_line = [&](std::string& line) {
    if (pos >= data.size()) return false;
    size_t end = pos;
    while (end < data.size() && data[end] != '\n') ++end;
    line.assign(data.data() + pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = end < data.size() ? end + 1 : end;
    ++line_no;
    return true;
  };
  auto where = [&] { return "PLY file '" + path + "', header line " + std::to_string(line_no); };
  std::string line;
  require(next_line(line) && line == "ply", "'" + path + "' is not a PLY file (it does not start with 'ply')");
  bool have_format = false, ended = false;
  while (next_line(line)) {
    if (line.size() > 4096) throw Error(where() + " is too long to be a PLY header line");
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key.empty()) continue;
    if (key == "end_header") {
      ended = true;
      break;
    }
    if (key == "comment" || key == "obj_info") {
      ply.header_lines.push_back(line);
    } else if (key == "format") {
      std::string f, version;
      words >> f >> version;
      if (f == "ascii") ply.format = PlyFormat::Ascii;
      else if (f == "binary_little_endian") ply.format = PlyFormat::BinaryLittleEndian;
      else if (f == "binary_big_endian") ply.format = PlyFormat::BinaryBigEndian;
      else throw Error(where() + ": unknown format '" + f + "' (ascii, binary_little_endian or binary_big_endian)");
      have_format = true;
    } else if (key == "element") {
      PlyElement e;
      std::string count;
      words >> e.name >> count;
      char* stop = nullptr;
      const double c = std::strtod(count.c_str(), &stop);
      if (e.name.empty() || count.empty() || *stop != '\0' || c < 0 || c != std::floor(c) || c > 4e9)
        throw Error(where() + ": 'element' needs a name and a non-negative count (got '" + line + "')");
      e.count = long(c);
      ply.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (ply.elements.empty()) throw Error(where() + ": a property before any element");
      PlyProperty p;
      std::string t;
      words >> t;
      if (t == "list") {
        std::string ct, it;
        words >> ct >> it >> p.name;
        if (!parse_type(ct, p.count_type) || !parse_type(it, p.type) || p.name.empty())
          throw Error(where() + ": malformed list property '" + line + "'");
        if (p.count_type == PlyType::Float32 || p.count_type == PlyType::Float64)
          throw Error(where() + ": a list's count type must be an integer type ('" + line + "')");
        p.is_list = true;
      } else {
        words >> p.name;
        if (!parse_type(t, p.type) || p.name.empty()) throw Error(where() + ": malformed property '" + line + "'");
      }
      PlyElement& e = ply.elements.back();
      if (e.find(p.name) >= 0) throw Error(where() + ": property '" + p.name + "' of element '" + e.name + "' repeats");
      e.properties.push_back(p);
    } else {
      throw Error(where() + ": unknown keyword '" + key + "'");
    }
  }
  require(ended, "PLY file '" + path + "' has no 'end_header' line (truncated or not a PLY file)");
  require(have_format, "PLY file '" + path + "' has no 'format' line in its header");
  return pos;
}

template <class Cursor>
void read_body(Cursor& cursor, PlyFile& ply, const std::string& path, bool binary) {
  for (PlyElement& e : ply.elements) {
    // the smallest size a row can have; the file must hold count rows of it
    size_t min_row = 0;
    for (const auto& p : e.properties) min_row += binary ? size_t(info(p.is_list ? p.count_type : p.type).bytes) : 2;
    if (min_row > 0 && double(e.count) * double(min_row) > double(cursor.remaining()) + (binary ? 0.0 : 1.0))
      throw Error("PLY file '" + path + "' is truncated or its header is wrong: element '" + e.name + "' declares " +
                  std::to_string(e.count) + " rows but the file has room for fewer");
    e.values.assign(e.properties.size(), {});
    e.list_offsets.assign(e.properties.size(), {});
    e.list_items.assign(e.properties.size(), {});
    for (size_t p = 0; p < e.properties.size(); ++p) {
      if (e.properties[p].is_list) e.list_offsets[p].reserve(size_t(e.count) + 1), e.list_offsets[p].push_back(0);
      else e.values[p].reserve(size_t(e.count));
    }
    if constexpr (std::is_same_v<Cursor, BinaryCursor>) {
      // rows of scalars only (the splat and point layouts): every row has min_row bytes, which
      // the check above found in the file, so each column is decoded straight, in parallel
      const bool fixed = std::none_of(e.properties.begin(), e.properties.end(), [](const PlyProperty& p) { return p.is_list; });
      if (fixed) {
        std::vector<size_t> offset(e.properties.size(), 0);
        for (size_t p = 1; p < e.properties.size(); ++p) offset[p] = offset[p - 1] + size_t(info(e.properties[p - 1].type).bytes);
        const char* start = cursor.here();
        tbb::parallel_for(size_t(0), e.properties.size(), [&](size_t p) {
          std::vector<double>& column = e.values[p];
          column.resize(size_t(e.count));
          const PlyType type = e.properties[p].type;
          for (long r = 0; r < e.count; ++r) column[size_t(r)] = decode(start + size_t(r) * min_row + offset[p], type, cursor.swaps());
        });
        cursor.skip(size_t(e.count) * min_row);
        continue;
      }
    }
    for (long r = 0; r < e.count; ++r) {
      for (size_t p = 0; p < e.properties.size(); ++p) {
        const PlyProperty& prop = e.properties[p];
        const auto where = [&] { return "element '" + e.name + "' row " + std::to_string(r) + " property '" + prop.name + "'"; };
        if (!prop.is_list) {
          e.values[p].push_back(cursor.read(prop.type, where));
          continue;
        }
        const double n = cursor.read(prop.count_type, where);
        if (n < 0 || n * double(binary ? info(prop.type).bytes : 2) > double(cursor.remaining()) + 1.0)
          throw Error("PLY file '" + path + "': list length " + std::to_string(long(n)) + " at " + where() +
                      " is negative or longer than the rest of the file");
        for (long k = 0; k < long(n); ++k) e.list_items[p].push_back(cursor.read(prop.type, where));
        e.list_offsets[p].push_back(long(e.list_items[p].size()));
      }
    }
  }
}

/// Writes v as type t at `at` (its bytes swapped when `swap`).
inline void encode(char* at, double v, PlyType t, bool swap) {
  unsigned char b[8];
  const int n = info(t).bytes;
  switch (t) {
    case PlyType::Int8: { auto x = std::int8_t(v); std::memcpy(b, &x, 1); break; }
    case PlyType::UInt8: { auto x = std::uint8_t(v); std::memcpy(b, &x, 1); break; }
    case PlyType::Int16: { auto x = std::int16_t(v); std::memcpy(b, &x, 2); break; }
    case PlyType::UInt16: { auto x = std::uint16_t(v); std::memcpy(b, &x, 2); break; }
    case PlyType::Int32: { auto x = std::int32_t(v); std::memcpy(b, &x, 4); break; }
    case PlyType::UInt32: { auto x = std::uint32_t(v); std::memcpy(b, &x, 4); break; }
    case PlyType::Float32: { auto x = float(v); std::memcpy(b, &x, 4); break; }
    case PlyType::Float64: std::memcpy(b, &v, 8); break;
  }
  if (swap)
    for (int i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  std::memcpy(at, b, size_t(n));
}

void write_value(std::ostream& out, double v, PlyType t, bool ascii, bool swap) {
  if (ascii) {
    char buf[40];
    if (t == PlyType::Float32) std::snprintf(buf, sizeof buf, "%.9g", double(float(v)));
    else if (t == PlyType::Float64) std::snprintf(buf, sizeof buf, "%.17g", v);
    else std::snprintf(buf, sizeof buf, "%.0f", v);
    out << buf;
    return;
  }
  char b[8];
  encode(b, v, t, swap);
  out.write(b, info(t).bytes);
}

}  // namespace

int PlyElement::find(const std::string& n) const {
  for (size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == n) return int(i);
  return -1;
}

const std::vector<double>& PlyElement::column(const std::string& n, const std::string& source) const {
  const int p = find(n);
  if (p < 0 || properties[size_t(p)].is_list)
    throw Error("'" + source + "': element '" + name + "' has no scalar property '" + n + "'");
  return values[size_t(p)];
}

std::vector<double>& PlyElement::column(const std::string& n, const std::string& source) {
  return const_cast<std::vector<double>&>(static_cast<const PlyElement&>(*this).column(n, source));
}

const PlyElement* PlyFile::find(const std::string& name) const {
  for (const auto& e : elements)
    if (e.name == name) return &e;
  return nullptr;
}

PlyElement* PlyFile::find(const std::string& name) {
  return const_cast<PlyElement*>(static_cast<const PlyFile&>(*this).find(name));
}

const char* ply_type_name(PlyType type) { return info(type).name; }

PlyFile read_ply_header(const std::string& path) {
  const std::vector<char> data = read_head(path);
  PlyFile ply;
  parse_header(data, path, ply);
  return ply;
}

PlyFile read_ply_file(const std::string& path) {
  const std::vector<char> data = read_all(path);
  PlyFile ply;
  const size_t body = parse_header(data, path, ply);
  if (ply.format == PlyFormat::Ascii) {
    AsciiCursor cursor(data, body, path);
    read_body(cursor, ply, path, false);
  } else {
    const bool swap = (ply.format == PlyFormat::BinaryLittleEndian) != host_is_little_endian();
    BinaryCursor cursor(data, body, swap, path);
    read_body(cursor, ply, path, true);
  }
  return ply;
}

void write_ply_file(const std::string& path, const PlyFile& ply) {
  AtomicOutput target(path);
  {
    std::ofstream out(target.temp_path(), std::ios::binary);
    require(out.good(), "cannot write '" + path + "'");
    const bool ascii = ply.format == PlyFormat::Ascii;
    const bool swap = !ascii && (ply.format == PlyFormat::BinaryLittleEndian) != host_is_little_endian();
    out << "ply\nformat "
        << (ascii ? "ascii" : ply.format == PlyFormat::BinaryLittleEndian ? "binary_little_endian" : "binary_big_endian")
        << " 1.0\n";
    for (const auto& l : ply.header_lines) out << l << "\n";
    for (const auto& e : ply.elements) {
      out << "element " << e.name << " " << e.count << "\n";
      for (const auto& p : e.properties) {
        if (p.is_list) out << "property list " << info(p.count_type).name << " " << info(p.type).name << " " << p.name << "\n";
        else out << "property " << info(p.type).name << " " << p.name << "\n";
      }
    }
    out << "end_header\n";
    for (const auto& e : ply.elements) {
      for (size_t p = 0; p < e.properties.size(); ++p) {
        const bool ok = e.properties[p].is_list ? e.list_offsets[p].size() == size_t(e.count) + 1
                                                : e.values[p].size() == size_t(e.count);
        require(ok, "internal: PLY element '" + e.name + "' property '" + e.properties[p].name + "' has the wrong size");
      }
      const bool fixed = std::none_of(e.properties.begin(), e.properties.end(), [](const PlyProperty& p) { return p.is_list; });
      if (!ascii && fixed) {
        // rows of scalars: encoded a block of rows at a time, the columns in parallel, and
        // written in one call per block (a write per value runs at a tenth of the disk's speed)
        std::vector<size_t> offset(e.properties.size(), 0);
        size_t row = 0;
        for (size_t p = 0; p < e.properties.size(); ++p) offset[p] = row, row += size_t(info(e.properties[p].type).bytes);
        const long block = std::max<long>(1, long((size_t(16) << 20) / std::max<size_t>(row, 1)));
        std::vector<char> buffer;
        for (long first = 0; first < e.count; first += block) {
          const long rows = std::min(block, e.count - first);
          buffer.resize(size_t(rows) * row);
          tbb::parallel_for(size_t(0), e.properties.size(), [&](size_t p) {
            const std::vector<double>& column = e.values[p];
            const PlyType type = e.properties[p].type;
            for (long r = 0; r < rows; ++r) encode(buffer.data() + size_t(r) * row + offset[p], column[size_t(first + r)], type, swap);
          });
          out.write(buffer.data(), std::streamsize(buffer.size()));
        }
        continue;
      }
      for (long r = 0; r < e.count; ++r) {
        for (size_t p = 0; p < e.properties.size(); ++p) {
          const PlyProperty& prop = e.properties[p];
          if (ascii && p > 0) out << ' ';
          if (!prop.is_list) {
            write_value(out, e.values[p][size_t(r)], prop.type, ascii, swap);
            continue;
          }
          const long a = e.list_offsets[p][size_t(r)], b = e.list_offsets[p][size_t(r) + 1];
          write_value(out, double(b - a), prop.count_type, ascii, swap);
          for (long k = a; k < b; ++k) {
            if (ascii) out << ' ';
            write_value(out, e.list_items[p][size_t(k)], prop.type, ascii, swap);
          }
        }
        if (ascii) out << '\n';
      }
    }
    out.flush();
    require(out.good(), "cannot write '" + path + "' (disk full?)");
  }
  target.commit();
}

}  // namespace freeform::formats
