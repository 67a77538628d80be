#!/usr/bin/env python3
"""Writes the bundled arm scene (data/scenes/): a table, a two-link arm and its keyframes.

The arm turns about a vertical shoulder axis beside the table and bends at its elbow; each
link is a box mesh in its own frame, and its keyframes (every 0.05 s) are the forward
kinematics of the two joints, so the links stay jointed to within the interpolation between
keyframes. Rerun after changing a dimension: python3 scripts/make_arm_scene.py
"""
import json
import math
import os

from obj_mesh import write_obj

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "scenes")


def box_obj(path, lo, hi):
    """A closed box [lo, hi] as 12 triangles, outward faces."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    f = [(1, 3, 2), (1, 4, 3), (5, 6, 7), (5, 7, 8), (1, 2, 6), (1, 6, 5), (4, 8, 7), (4, 7, 3), (1, 5, 8), (1, 8, 4),
         (2, 3, 7), (2, 7, 6)]
    write_obj(path, v, f, "scripts/make_arm_scene.py")


def rot_y(angle):
    c, s = math.cos(angle), math.sin(angle)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def apply(R, p):
    return [sum(R[i][k] * p[k] for k in range(3)) for i in range(3)]


def main():
    shoulder = [0.0, 0.0, -1.0]
    link1, link2 = 0.7, 0.8             # lengths along the arm (m)
    # links: boxes along +z of their own frame, from the joint; 8 cm thick, 2..32 cm above the table
    box_obj(os.path.join(HERE, "arm_link1.obj"), (-0.04, 0.02, 0.0), (0.04, 0.32, link1))
    box_obj(os.path.join(HERE, "arm_link2.obj"), (-0.04, 0.02, 0.0), (0.04, 0.32, link2))
    box_obj(os.path.join(HERE, "table.obj"), (-0.8, -0.1, -0.6), (0.8, 0.0, 0.6))
    keys1, keys2 = [], []
    duration = 2.0
    for k in range(int(duration / 0.05) + 1):
        t = 0.05 * k
        # the shoulder turns from -70 to +70 degrees (smoothstep), the elbow bends up to 15 degrees
        s = t / duration
        theta = math.radians(-70 + 140 * (3 * s * s - 2 * s * s * s))
        phi = math.radians(15 * math.sin(math.pi * s))
        R1, R2 = rot_y(theta), rot_y(theta + phi)
        elbow = [shoulder[i] + apply(R1, [0, 0, link1])[i] for i in range(3)]
        axis_angle = lambda a: {"axis": [0, 1, 0], "angle_deg": round(math.degrees(a), 6)}
        keys1.append({"time": round(t, 6), "translation": [round(c, 6) for c in shoulder], "rotation": axis_angle(theta)})
        keys2.append({"time": round(t, 6), "translation": [round(c, 6) for c in elbow], "rotation": axis_angle(theta + phi)})
    scene = {
        "integrator": "implicit_euler",
        "time_step": 1.0 / 60,
        "duration": 3.0,
        "gravity": [0, -9.81, 0],
        "ground": {"normal": [0, 1, 0], "offset": -1.0, "friction": 0.5},
        "contact": {"friction": 0.3},
        # the landing after the fall takes more Newton iterations than the default 60
        "solver": {"max_iterations": 200},
        "colliders": [
            {"mesh": "table.obj", "friction": 0.4},
            {"mesh": "arm_link1.obj", "keyframes": keys1},
            {"mesh": "arm_link2.obj", "keyframes": keys2},
        ],
        "objects": [{
            "modes": "../../out/spot_small_modes.h5",
            # spot's feet (y = -0.2210352 after the build's 0.3 scale) 0.2 mm above the table
            "rest_transform": {"translation": [0, 0.2212352, 0]},
        }],
        "output": {"trajectory": "arm_sweep.h5", "mesh_format": "obj", "vtu": True, "every": 5,
                   "png_frames": [0, 60, 120, -1]},
    }
    with open(os.path.join(HERE, "arm_sweep.json"), "w") as out:
        json.dump(scene, out, indent=1)
        out.write("\n")
    build = {"input": "../meshes/spot.obj", "input_scale": 0.3, "modes": 16,
             "material": {"E": 1e6, "nu": 0.4, "rho": 1000}}
    with open(os.path.join(HERE, "spot_small_modes.json"), "w") as out:
        json.dump(build, out, indent=1)
        out.write("\n")


if __name__ == "__main__":
    main()
