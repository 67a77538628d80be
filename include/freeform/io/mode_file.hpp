#pragma once
// The mode file (HDF5; schema in docs/formats.md). Row-major datasets that h5py and ParaView
// (through the XDMF sidecar) open directly.
#include <string>

#include "freeform/modes/mode_set.hpp"

namespace freeform::io {

/// Current /meta format_version; read_mode_file refuses other versions. Version 2 added the
/// checksum block (the first 512 bytes, HDF5's user block: docs/formats.md).
constexpr int mode_file_format_version = 2;

/// Writes `modes` to `path` atomically (temporary name, then rename). If `xdmf_path` is not
/// empty, also writes an XDMF sidecar there that shows the quadrature points with every mode.
void write_mode_file(const modes::ModeSet& modes, const std::string& path, const std::string& xdmf_path = "");

/// Reads a mode file. Throws freeform::Error naming the file and the missing or malformed
/// dataset, or the version mismatch.
/// The checksum block is verified before HDF5 reads anything: a file changed after it was
/// written (corrupted, truncated, or edited) is refused.
modes::ModeSet read_mode_file(const std::string& path);

/// Recomputes the checksum block of a mode file edited on purpose with other tools (h5py).
void reseal_mode_file(const std::string& path);

}  // namespace freeform::io
