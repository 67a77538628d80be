#!/usr/bin/env python3
"""Fails (exit 1, the offending lines listed) when a header or source includes a folder of a
higher layer than its own, or a sibling of its own layer. The layers follow the pipeline
(docs/design.md): a stage builds on the ones below it and never reaches up."""
import pathlib
import re
import sys

# rank of each folder of include/freeform and src; folders of equal rank are independent
LAYERS = {
    "core": 0,
    "formats": 1,      # PLY, atomic files, HDF5 helpers
    "geometry": 2,     # inputs to solids and regions
    "material": 3,
    "rkpm": 4, "quadrature": 4,
    "assembly": 5, "eigen": 5,
    "modes": 6,        # the build of the skinning modes
    "sim": 7,          # the reduced simulator and its terms
    "io": 8,           # mode file, build config, trajectory, surface output
    "pipeline": 8,     # the whole build in one call: modes and their cubature
    "scene": 9,        # scenes and the run loop
    "fem": 10,         # the FEM reference, of scenes too
}
INCLUDE = re.compile(r'#include\s+"(?:freeform/)?([a-z_]+)/')

root = pathlib.Path(__file__).resolve().parent.parent
bad = []
for base in (root / "include" / "freeform", root / "src"):
    for path in sorted(base.rglob("*")):
        if path.suffix not in (".hpp", ".cpp", ".h"):
            continue
        rel = path.relative_to(base)
        if len(rel.parts) < 2:
            continue  # the umbrella header freeform.hpp includes every stage
        own = rel.parts[0]
        if own not in LAYERS:
            bad.append(f"{path.relative_to(root)}: folder '{own}' has no layer in scripts/check_layers.py")
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            match = INCLUDE.match(line.strip())
            if not match or match.group(1) not in LAYERS or match.group(1) == own:
                continue
            target = match.group(1)
            if LAYERS[target] >= LAYERS[own]:
                bad.append(f"{path.relative_to(root)}:{number}: {own} (layer {LAYERS[own]}) includes "
                           f"{target} (layer {LAYERS[target]}): {line.strip()}")
if bad:
    print("includes that point up or sideways (move the code to the lower layer, or the include out):")
    print("\n".join(bad))
    sys.exit(1)
print("every include points down")
