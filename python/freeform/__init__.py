"""FreeForm from Python: RKPM skinning eigenmodes of meshes, point clouds and Gaussian splats,
and reduced-order elastic simulation with them (docs/python.md).

The numerics are FreeForm's C++ library (the extension module ``freeform._core``); this
package turns keyword arguments into the build config the tools read, arrays into the files
the tools write, and trajectories into numpy arrays.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import numpy as np

from . import _core
from ._core import (
    ErrorEstimator,
    FreeFormError,
    ModeSet,
    Region,
    RigidMotion,
    Simulator,
    SkinnedPoints,
    StepReport,
    World,
    box_surface,
    compare_positions,
    read_modes,
    set_log_level,
    set_threads,
)

__version__ = _core.__version__

__all__ = [
    "ErrorEstimator", "FreeFormError", "ModeSet", "Region", "RigidMotion", "Simulator", "SkinnedPoints", "StepReport",
    "Trajectory", "World", "box_surface", "build", "build_mesh", "build_point_cloud", "build_splats", "build_settings",
    "compare", "compare_positions", "read_modes", "read_splats", "read_trajectory", "run_fem", "run_scene",
    "splat_centres",
    "set_log_level", "set_threads",
]

# The stages a build logs in order (modes/build_modes.hpp, pipeline/build.hpp): progress is
# the share of them reached.
BUILD_STAGES = ("input", "settings", "quadrature", "basis", "assembly", "eigen", "cubature")

ProgressCallback = Callable[[float, str, str], None]


def _config_value(value: Any) -> Any:
    if isinstance(value, Region):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not a build setting value")


def _settings_json(input: Optional[str], settings: dict) -> str:
    # Keyword arguments are the config file's keys: nested objects (material={"E": 5e6}) or
    # dotted names in a dict (**{"kernel.spacing": 0.2}); the C++ config reader checks them.
    doc: dict = {}
    for key, value in settings.items():
        parts = key.split(".")
        node = doc
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise FreeFormError(f"{key}: {part} is not an object")
        if isinstance(value, dict) and isinstance(node.get(parts[-1]), dict):
            node[parts[-1]].update(value)
        else:
            node[parts[-1]] = value
    if input is not None:
        doc["input"] = os.fspath(input)
    return json.dumps(doc, default=_config_value)


def build_settings(input: Optional[str] = None, *, config: Optional[str] = None, **settings: Any) -> dict:
    """Every setting of the build these arguments ask for (docs/config.md), defaults filled in."""
    return json.loads(_core.build_settings_json(os.fspath(config or ""), _settings_json(input, settings)))


class _StageProgress:
    """Turns the build's stage messages into a fraction for a callback and a tqdm bar."""

    def __init__(self, progress: Any):
        self.callback: Optional[ProgressCallback] = progress if callable(progress) else None
        self.bar = None
        want_bar = progress is True or (progress is None and sys.stderr.isatty())
        if want_bar:
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=len(BUILD_STAGES), desc="ffbuild", unit="stage", leave=False)
            except ImportError:
                self.bar = None
        self.reached = 0

    @property
    def active(self) -> bool:
        return self.callback is not None or self.bar is not None

    def __call__(self, level: str, message: str) -> None:
        stage = message.split(":", 1)[0]
        if stage not in BUILD_STAGES:
            return
        index = BUILD_STAGES.index(stage) + 1
        if index <= self.reached:
            return
        if self.bar is not None:
            self.bar.update(index - self.reached)
            self.bar.set_postfix_str(stage)
        self.reached = index
        if self.callback is not None:
            self.callback(index / len(BUILD_STAGES), stage, message)

    def finish(self) -> None:
        """The build is done: the stages it skipped (no cubature fit) count as reached."""
        if self.reached < len(BUILD_STAGES):
            if self.bar is not None:
                self.bar.update(len(BUILD_STAGES) - self.reached)
            self.reached = len(BUILD_STAGES)
            if self.callback is not None:
                self.callback(1.0, "done", "")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def build(input: Optional[str] = None, *, config: Optional[str] = None, progress: Any = None, **settings: Any) -> ModeSet:
    """Builds the modes of `input` (a mesh, point cloud or splat file, or "box:LXxLYxLZ") and
    fits their dynamics cubature, exactly as ``ffbuild`` does.

    Every build setting is a keyword argument named as in the config file (docs/config.md):
    ``modes=16``, ``material={"E": 5e6, "nu": 0.45}``, ``boundary={"held": [Region...]}``; a
    `config` file is read first and the keywords go on top of it. A bad setting raises
    FreeFormError with the config reader's message. `progress`: a callable
    ``(fraction, stage, message)`` (the last call has fraction 1.0), True for a tqdm bar, False for none; by default a bar when
    tqdm is installed and stderr is a terminal. The GIL is released while it builds.
    """
    text = _settings_json(input, settings)
    reporter = _StageProgress(progress)
    try:
        modes = _core.build(os.fspath(config or ""), text, reporter if reporter.active else None)
        reporter.finish()
        return modes
    finally:
        reporter.close()


def _input_path(path: Optional[str], suffix: str) -> str:
    if path is not None:
        return os.fspath(path)
    # the mode file records its input's path (ffsim deforms that surface, ffref meshes it)
    folder = tempfile.mkdtemp(prefix="freeform_input_")
    return os.path.join(folder, "input" + suffix)


def build_mesh(vertices: np.ndarray, faces: np.ndarray, *, path: Optional[str] = None, **kwargs: Any) -> ModeSet:
    """Builds the modes of a triangle mesh given as arrays (V x 3 floats, F x 3 vertex indices).

    The mesh is written to `path` as binary PLY (default: a new temporary folder) and built from
    there, so the mode file names a real file for ffsim's surfaces and ffref's mesh.
    """
    target = _input_path(path, ".ply")
    _core.write_mesh_input(target, np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int32))
    return build(target, **kwargs)


def build_point_cloud(points: np.ndarray, normals: Optional[np.ndarray] = None, *, path: Optional[str] = None,
                      **kwargs: Any) -> ModeSet:
    """Builds the modes of a point cloud (N x 3, optional N x 3 normals); see build_mesh for `path`."""
    target = _input_path(path, ".ply")
    n = np.zeros((0, 3)) if normals is None else np.asarray(normals, dtype=np.float64)
    _core.write_point_cloud_input(target, np.asarray(points, dtype=np.float64), n)
    return build(target, **kwargs)


def build_splats(centres: np.ndarray, scales: np.ndarray, rotations: np.ndarray, opacities: np.ndarray,
                 colours: Optional[np.ndarray] = None, *, path: Optional[str] = None, **kwargs: Any) -> ModeSet:
    """Builds the modes of 3D Gaussian splats: centres (N x 3), scales (N x 3 standard deviations,
    not logs), rotations (N x 4 quaternions w, x, y, z), opacities (N, in (0, 1), not logits),
    optional colours (N x 3 degree-0 SH coefficients). Written as a 3DGS PLY (see build_mesh)."""
    target = _input_path(path, ".ply")
    c = np.zeros((0, 3)) if colours is None else np.asarray(colours, dtype=np.float64)
    _core.write_splat_input(target, np.asarray(centres, dtype=np.float64), np.asarray(scales, dtype=np.float64),
                            np.asarray(rotations, dtype=np.float64),
                            np.asarray(opacities, dtype=np.float64).reshape(-1), c)
    return build(target, **kwargs)


def read_splats(path: str, scale: float = 1.0) -> dict:
    """A 3DGS splat file's Gaussians as FreeForm reads them (centres and scales times `scale`,
    quaternions w, x, y, z, opacities in (0, 1)): numpy arrays in a dict."""
    return _core.read_splats(os.fspath(path), scale)


def splat_centres(modes: ModeSet) -> np.ndarray:
    """The Gaussian centres of a splat build's input in the mode set's frame (input_scale
    applied), the object's only when the build cropped the capture."""
    if modes.input_kind != "splats":
        raise FreeFormError(f"the mode set was built from a {modes.input_kind}, not from splats")
    settings = modes.settings
    centres = read_splats(settings["input"], settings.get("input_scale", 1.0))["centres"]
    return centres[modes.object_points] if len(modes.object_points) else centres


def _mode_settings(self: ModeSet) -> dict:
    """The build's settings with every automatic value resolved (the config file's JSON)."""
    return json.loads(self.settings_json)


ModeSet.settings = property(_mode_settings)  # type: ignore[attr-defined]


@dataclass
class Trajectory:
    """One object's trajectory file as arrays (docs/formats.md)."""
    path: str
    time: np.ndarray                 # frames
    state: np.ndarray                # frames x 12n (empty for an FEM run)
    probes: np.ndarray               # frames x P x 3, world frame
    newton_iterations: np.ndarray    # frames
    contact_forces: np.ndarray       # frames x C x 3 (N), named by contact_bodies
    contact_bodies: list = field(default_factory=list)
    error_estimate: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))  # frames x 7
    error_estimate_columns: str = ""
    modes_choice: str = ""

    @property
    def frames(self) -> int:
        return len(self.time)

    def handle_state(self, frame: int = -1) -> np.ndarray:
        """Frame `frame`'s Z (3 x 4n, the layout of Simulator.state); the file stores
        z[12 j + 4 r + c] = Z_j(r, c)."""
        z = self.state[frame]
        n = z.size // 12
        return z.reshape(n, 3, 4).transpose(1, 0, 2).reshape(3, 4 * n)


def read_trajectory(path: str) -> Trajectory:
    """Reads a trajectory file (also one whose run was killed)."""
    return Trajectory(path=os.fspath(path), **_core.read_trajectory(os.fspath(path)))


@dataclass
class SceneResult:
    """What a scene run did and the trajectory of each object."""
    summary: dict
    trajectories: list


def run_scene(path: str, output: Optional[str] = None, *, modes: Optional[str] = None, use_modes: int = 0,
              estimate_error: bool = False) -> SceneResult:
    """Runs a scene file (docs/scene.md) exactly as ``ffsim`` does, writing every output into
    `output` (default: a new temporary folder); `modes`, `use_modes` and `estimate_error` are
    ffsim's --modes, --use-modes and --estimate-error. A step that does not converge is reported
    in summary["not_converged"], as ffsim reports it (ffsim then exits 1)."""
    out = os.fspath(output) if output is not None else tempfile.mkdtemp(prefix="freeform_scene_")
    summary = _core.run_scene(os.fspath(path), out, os.fspath(modes or ""), use_modes, estimate_error)
    return SceneResult(summary, [read_trajectory(p) for p in summary["trajectories"]])


def run_fem(path: str, output: Optional[str] = None, *, element_size: float = 0.0, tolerance: float = 1e-10) -> SceneResult:
    """Runs a scene file with the full-order FEM reference, as ``ffref`` does (docs/fem.md)."""
    out = os.fspath(output) if output is not None else tempfile.mkdtemp(prefix="freeform_fem_")
    summary = _core.run_fem(os.fspath(path), out, element_size, tolerance)
    return SceneResult(summary, [read_trajectory(p) for p in summary["trajectories"]])


def compare(test: Trajectory, reference: Trajectory, length: float, frame: int = -1) -> dict:
    """The error of ../shared/EVALUATION.md at the probes of one frame (the last by default),
    as ``ffcompare`` prints it: normalized MSE and max, N and L."""
    if test.probes.shape != reference.probes.shape:
        raise FreeFormError(f"the trajectories' probes differ in shape ({test.probes.shape} vs {reference.probes.shape}); "
                            "are they runs of the same scene?")
    return compare_positions(test.probes[frame], reference.probes[frame], length)
