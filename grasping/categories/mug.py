"""Mug: rim pinches away from the handle; the handle, top-down; the body when narrow enough.

On its side (its axis over 45 deg from the table's up) a mug's rim stands up: the rim is
also pinched at its two level points, and approached across the rim from above
(`across_the_rim`). Turned about x a mug keeps its handle at +x (its rim on the table): the
handle and body grasps hold upside down.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from grasping.categories import CategoryGrasps
from grasping.grasps import (
    DOWN,
    GRIPPER_OPENING_M,
    CanonicalGrasp,
    rim_grasps,
    side_grasps,
    tcp_pose,
)

HANDLE_CLEAR_RAD = np.deg2rad(70.0)
"""Rim grasps stay this far around the rim from the handle (at +x)."""
RIM_ACROSS_DEG = (45.0, -45.0)
"""Turns (deg) of a rim pinch about its closing axis (`across_the_rim`); not 90
(docs/decisions/mug-rim-across.md)."""
RIM_ACROSS_COS = np.cos(np.radians(45.0))
"""A mug whose axis lies more than 45 deg from the table's up gets the pinches across its rim
(standing, its rim pinches from above take it, and the extra candidates would quadruple the
time spent filtering the grasps of one whose rim a neighbour blocks)."""
RIM_ACROSS_PRIOR = 0.1
"""Below every other grasp of a mug, the seen-top grasps' included
(docs/decisions/mug-rim-across.md)."""


def across_the_rim(grasp: CanonicalGrasp, deg: float) -> CanonicalGrasp:
    """A rim pinch approached across the rim rather than down the axis: the same TCP and
    closing direction (across the wall), the approach turned by ``deg`` about the closing
    axis. A mug lying on its side has its rim upright; the pinches that come down the axis
    come in sideways, level with the table, while one turned by 45 deg comes from above and
    beyond the opening, the palm clear of the body."""
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_euler("y", deg, degrees=True).as_matrix()  # the TCP's y: closing
    return CanonicalGrasp("rim_across", grasp.T_obj_tcp @ turn, grasp.width, RIM_ACROSS_PRIOR)


def level_rim_phis(table_up: np.ndarray) -> np.ndarray:
    """Angles (rad) about a lying mug's axis of its rim's two level points, where the rim's
    radial is square to ``table_up`` (3,), the table normal in the canonical frame, and
    `HANDLE_CLEAR_RAD` or more from the handle. Pinched there, approached along the axis into
    the mouth, the hand's long palm lies level above the table; the 9 evenly spaced angles
    lie up to 14 deg off them, and on three lying mugs of a pile every one of their pinches
    put the palm into the table."""
    phi = np.arctan2(-float(table_up[0]), float(table_up[2]))
    both = np.mod([phi, phi + np.pi], 2 * np.pi)
    return both[(both >= HANDLE_CLEAR_RAD) & (both <= 2 * np.pi - HANDLE_CLEAR_RAD)]


def mug_grasps(size, points, table_up):
    sx, sy, sz = (float(v) for v in size)
    diameter = sz
    axis_x = -sx / 2 + diameter / 2  # the handle widens the box toward +x
    phis = np.linspace(HANDLE_CLEAR_RAD, 2 * np.pi - HANDLE_CLEAR_RAD, 9)
    on_its_side = abs(float(table_up[1])) < RIM_ACROSS_COS  # its rim stands up
    if on_its_side:
        phis = np.concatenate([phis, level_rim_phis(table_up)])
    grasps = rim_grasps(diameter / 2, sy / 2, 0.0, 1.0, phis, centre=(axis_x, 0.0))
    if on_its_side:
        grasps += [across_the_rim(g, deg) for g in grasps for deg in RIM_ACROSS_DEG]
    handle_x = sx / 2 - 0.009  # the handle's outer upright
    grasps.append(CanonicalGrasp("handle", tcp_pose([handle_x, 0.0, 0.0], DOWN,
                                                    [0.0, 0.0, 1.0]), 0.014, 0.7))
    if diameter < GRIPPER_OPENING_M - 0.012:
        grasps += side_grasps(0.0, diameter, 0.5, n=8, centre=(axis_x, 0.0), name="body")
    return grasps


GRASPS = CategoryGrasps("mug", mug_grasps, turned_over=(0, ("handle", "body")))
