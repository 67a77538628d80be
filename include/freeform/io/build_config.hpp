#pragma once
// The build config file (docs/config.md): a JSON document that can hold every BuildSettings
// field, read strictly (an unknown or mistyped key is an error naming its path).
#include <string>

#include "freeform/modes/build_settings.hpp"

namespace freeform::io {

/// Applies the JSON text `json_text` on top of `base`. `source` names the file in messages.
modes::BuildSettings parse_build_config(const std::string& json_text, const modes::BuildSettings& base,
                                        const std::string& source);
/// Reads a config file (see parse_build_config).
modes::BuildSettings read_build_config(const std::string& path, const modes::BuildSettings& base);
/// A region from the command line: box:X0,Y0,Z0,X1,Y1,Z1 | sphere:CX,CY,CZ,R |
/// halfspace:NX,NY,NZ,D (the set n.X <= D). `option` names the flag in messages.
geometry::Region parse_region_spec(const std::string& spec, const std::string& option);

/// Every setting as a JSON document that parse_build_config reads back to the same settings.
std::string build_config_to_json(const modes::BuildSettings& settings);

}  // namespace freeform::io
