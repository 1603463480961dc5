"""Laptop: a base and a lid hinged along x at the back edge, open 0-130 degrees.

Laptops are light mock-ups (0.30-0.45 kg): a rigid 1.3 kg laptop held by an edge
turns 24-29 deg in a parallel gripper (GRASP-NOTES.md).
"""

import numpy as np
from scipy.spatial.transform import Rotation

from scenes.instance import ObjectInstance, Part, centred, instance_rng
from scenes.shapes import box_mesh, box_prim, colour

SIZE_RANGE = {"width": (0.28, 0.36), "depth": (0.19, 0.25), "angle_deg": (0.0, 130.0)}

SIZE_BOUNDS = ((0.28, 0.02, 0.19), (0.36, 0.26, 0.41))
"""Bounds (m) of the canonical box extents (x, y, z): household sizes."""


def grasp_width(p: dict) -> float:
    """Width (m) the 8 cm gripper closes across on its easiest feature.

    That is the lid top edge (open) or the front edge (closed).
    """
    return float(p["lid_t"] if p["angle_deg"] > 30 else p["base_t"] + p["lid_t"])


def make_laptop(seed: int) -> ObjectInstance:
    rng = instance_rng("laptop", seed)
    w = rng.uniform(*SIZE_RANGE["width"])
    depth = rng.uniform(*SIZE_RANGE["depth"])
    base_t = rng.uniform(0.012, 0.02)
    lid_t = rng.uniform(0.006, 0.01)
    # Mostly open: a laptop closed flat in the middle of a table offers the
    # gripper no edge, so nearly-closed ones are rare (1 in 10 draws any angle).
    lo, hi = SIZE_RANGE["angle_deg"]
    angle = np.deg2rad(rng.uniform(lo, hi) if rng.random() < 0.1 else rng.uniform(25.0, hi))
    shell = colour(rng, saturation=(0.0, 0.25), value=(0.25, 0.85))
    base_half = np.array([w / 2, base_t / 2, depth / 2])
    base_pos = np.array([0.0, base_t / 2, 0.0])
    # Closed, the lid lies on the base; opening turns its front edge (+z) up
    # about the hinge line at the back edge (y = base_t, z = -depth / 2).
    lid_half = np.array([w / 2, lid_t / 2, depth / 2 * 0.98])
    hinge = np.array([0.0, base_t, -depth / 2])
    rot = Rotation.from_rotvec([-angle, 0.0, 0.0]).as_matrix()
    lid_pos = hinge + rot @ np.array([0.0, lid_t / 2, lid_half[2]])
    parts = [
        Part("base", box_mesh(base_half, base_pos), shell),
        Part("lid", box_mesh(lid_half, lid_pos, rot), shell),
    ]
    collision = [box_prim(base_half, base_pos), box_prim(lid_half, lid_pos, rot)]
    return centred(
        "laptop",
        seed,
        parts,
        collision,
        mass_kg=float(rng.uniform(0.30, 0.45)),
        friction=float(rng.uniform(0.7, 1.0)),
        shininess=float(rng.uniform(0.2, 0.7)),
        params=dict(w=w, depth=depth, base_t=base_t, lid_t=lid_t, angle_deg=np.rad2deg(angle)),
    )
