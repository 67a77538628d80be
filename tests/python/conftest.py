"""Shared fixtures of the Python package's tests: the C++ tools of the build beside it (the
bindings are compared with them), a small beam's mode file built by ffbuild, and scene files."""
import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("FREEFORM_BUILD_DIR", REPO / "build"))

# The small beam of these tests: 2 x 0.4 x 0.4 m, soft, one end held by boundary-aware modes.
BEAM = "box:2x0.4x0.4"
MATERIAL = {"E": 2e5, "nu": 0.4, "rho": 1000}
HELD = {"type": "half_space", "normal": [1, 0, 0], "offset": 0.1}


def tool(name):
    path = BUILD / name
    if not path.exists():
        pytest.fail(f"{path} is missing: build the C++ tools first (scripts/build.sh) or set FREEFORM_BUILD_DIR")
    return str(path)


def run_tool(name, *args, cwd=None, check=True):
    result = subprocess.run([tool(name), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"{name} failed ({result.returncode}):\n{result.stderr}")
    return result


@pytest.fixture(scope="session")
def beam_config(tmp_path_factory):
    folder = tmp_path_factory.mktemp("beam")
    config = folder / "beam.json"
    config.write_text(json.dumps({"input": BEAM, "modes": 8, "material": MATERIAL, "boundary": {"held": [HELD]}}))
    return config


@pytest.fixture(scope="session")
def beam_modes(beam_config):
    """The beam's mode file as ffbuild writes it (one thread, as the bindings' builds here)."""
    path = beam_config.parent / "beam.h5"
    run_tool("ffbuild", "--config", beam_config, "-o", path, "--no-xdmf", "--threads", "1", "-q")
    return path


def write_scene(folder, modes, *, static, frames=20, load_steps=4, probes=True, extra=None):
    """A scene of the beam held at x <= 0.1 under gravity (docs/scene.md)."""
    folder = Path(folder)
    obj = {"modes": str(modes), "boundary": [{"type": "held", "region": HELD}]}
    if probes:
        (folder / "probes.txt").write_text("2 0.2 0.2\n1 0.2 0.2\n1.5 0 0.4\n")
        obj["probes"] = "probes.txt"
    scene = {"integrator": "static" if static else "implicit_euler", "gravity": [0, -9.81, 0],
             "objects": [obj], "output": {"mesh_format": "none", "vtu": False}}
    if static:
        scene["load_steps"] = load_steps
    else:
        scene["frames"] = frames
    scene.update(extra or {})
    path = folder / ("static.json" if static else "dynamic.json")
    path.write_text(json.dumps(scene))
    return path
