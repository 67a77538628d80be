#pragma once
// The mode file (HDF5; schema in docs/formats.md). Row-major datasets that h5py and ParaView
// (through the XDMF sidecar) open directly.
#include <string>

#include "freeform/modes/build_modes.hpp"

namespace freeform::io {

/// Current /meta format_version; read_mode_file refuses other versions.
constexpr int mode_file_format_version = 1;

/// Writes `modes` to `path` atomically (temporary name, then rename). If `xdmf_path` is not
/// empty, also writes an XDMF sidecar there that shows the quadrature points with every mode.
void write_mode_file(const modes::ModeSet& modes, const std::string& path, const std::string& xdmf_path = "");

/// Reads a mode file. Throws freeform::Error naming the file and the missing or malformed
/// dataset, or the version mismatch.
modes::ModeSet read_mode_file(const std::string& path);

}  // namespace freeform::io
