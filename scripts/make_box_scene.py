#!/usr/bin/env python3
"""Writes the bundled box scene (data/scenes/): an open box and two copies each of the
bundled splat (udon) and the small cow, dropped into it.

The box is a floor and four walls (inward faces, no lid) as one OBJ collider. The objects
start apart, above the floor, in the box's footprint: the two splats side by side at the
bottom, the two cows above them, one turned a quarter turn, so they land on the splats, on
each other and on the floor. Rerun after changing a dimension: python3 scripts/make_box_scene.py
"""
import json
import math
import os

from obj_mesh import write_obj

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "scenes")

HALF = 0.9      # inner half-width of the box (m), x and z
HEIGHT = 1.0    # wall height (m)
# bounding boxes of the objects' rest surfaces (their mode files' frames)
UDON_LO, UDON_HI = (-0.596, -1.172, 3.084), (0.513, -0.363, 3.685)
COW_LO, COW_HI = (-0.1415, -0.2210, -0.2007), (0.1415, 0.2861, 0.3147)


def open_box(path):
    """Floor y = 0 and four walls up to HEIGHT, faces towards the inside."""
    h, t = HALF, HEIGHT
    v = [(-h, 0, -h), (h, 0, -h), (h, 0, h), (-h, 0, h), (-h, t, -h), (h, t, -h), (h, t, h), (-h, t, h)]
    f = [(1, 3, 2), (1, 4, 3),   # floor, normal +y
         (1, 2, 6), (1, 6, 5),   # z = -h wall, normal +z
         (3, 4, 8), (3, 8, 7),   # z = +h wall, normal -z
         (4, 1, 5), (4, 5, 8),   # x = -h wall, normal +x
         (2, 3, 7), (2, 7, 6)]   # x = +h wall, normal -x
    write_obj(path, v, f, "scripts/make_box_scene.py")


def placed(lo, hi, centre_xz, bottom, angle_deg=0.0):
    """The rest transform that puts the object's box centre at centre_xz and its lowest point at
    `bottom`, after turning it by angle_deg about the vertical axis."""
    cx, cy, cz = [(a + b) / 2 for a, b in zip(lo, hi)]
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    # R (x - centre) + t, with R about y: the centre goes to t
    t = [centre_xz[0], bottom + (cy - lo[1]), centre_xz[1]]
    out = {"translation": [round(t[0] - (c * cx + s * cz), 6), round(t[1] - cy, 6), round(t[2] - (-s * cx + c * cz), 6)]}
    if angle_deg:
        out["rotation"] = {"axis": [0, 1, 0], "angle_deg": angle_deg}
    return out


def main():
    open_box(os.path.join(HERE, "open_box.obj"))
    udon = "../../out/udon_free_modes.h5"
    cow = "../../out/spot_small_modes.h5"
    # the first 8 of each file's 16 modes: four objects in one solve (docs/benchmarks.md)
    objects = [
        {"modes": udon, "use_modes": 8, "rest_transform": placed(UDON_LO, UDON_HI, (0.0, -0.5), 0.02)},
        {"modes": udon, "use_modes": 8, "rest_transform": placed(UDON_LO, UDON_HI, (0.0, 0.5), 0.15, 8.0)},
        {"modes": cow, "use_modes": 8, "rest_transform": placed(COW_LO, COW_HI, (-0.3, -0.25), 1.05)},
        {"modes": cow, "use_modes": 8, "rest_transform": placed(COW_LO, COW_HI, (0.3, 0.3), 1.4, 90.0)},
    ]
    scene = {
        "integrator": "implicit_euler",
        "time_step": 1.0 / 60,
        "duration": 2.0,
        "gravity": [0, -9.81, 0],
        "contact": {"friction": 0.4},
        "solver": {"max_iterations": 200},
        "colliders": [{"mesh": "open_box.obj"}],
        "objects": objects,
        "output": {"trajectory": "box_drop.h5", "mesh_format": "obj", "vtu": True, "points": True, "every": 10,
                   "png_frames": [0, 40, -1]},
    }
    with open(os.path.join(HERE, "box_drop.json"), "w") as out:
        json.dump(scene, out, indent=1)
        out.write("\n")


if __name__ == "__main__":
    main()
