#pragma once
// Everything an engine needs to build skinning modes and read mode files.
#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/geometry/mesh_solid.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/geometry/solid.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/modes/build_modes.hpp"
#include "freeform/modes/skinning_basis.hpp"
#include "freeform/version.hpp"
