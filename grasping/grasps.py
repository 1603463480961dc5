"""Canonical grasps per category, in the object's canonical frame, scaled by its size.

A canonical grasp is a TCP pose in the canonical (NOCS) frame: +y up, origin at
the box centre, metric. TCP frame (DESIGN.md): origin between the fingertip
pads, +z the approach direction, +y the closing direction. Grasps come from
the GRASP-NOTES.md measurements (what held each category 5/5):

- bottle: top-down on the neck, preferred (scene seeds 0-19, side grasp first:
  learned estimate 15/20, ground truth 19/20, the misses never lifted the
  bottle; neck first: 19/20 and 20/20); side grasp across the body (~30% up);
- can: top-down across the body; side grasp;
- bowl: rim pinch, tilted to close along the wall normal (wall slope ~28 deg);
- mug: rim pinch away from the handle; the handle, top-down; the body when
  narrow enough; last, the rim pinch approached across the rim, which takes a
  mug lying on its side (`across_the_rim`); on its side, the rim is pinched at
  its level points too (`level_rim_phis`);
- camera: top-down across the body depth, beside the lens (a centred grasp
  hits the lens);
- laptop: the lid's top edge, or its side edges, closing across the lid (a
  plane fitted to the observed points above the base; a closed laptop lying
  flat in the middle of the table has no grasp).

Symmetric objects are expanded over rotations about y. Rim and edge grasps aim
a few millimetres below the estimated top (a 2 cm upward pose error closed the
fingers above the rim in the measurements).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

GRIPPER_OPENING_M = 0.08
RIM_DEPTH_M = 0.012
"""How far below the estimated rim top the fingertip centre aims."""
BOWL_WALL_SLOPE_RAD = np.deg2rad(28.0)
MUG_HANDLE_CLEAR_RAD = np.deg2rad(70.0)
"""Rim grasps stay this far around the rim from the handle (at +x)."""


@dataclass(frozen=True)
class CanonicalGrasp:
    """One grasp of an object, in its canonical frame."""

    name: str
    """Which canonical grasp of the category produced it (e.g. 'rim', 'handle')."""
    T_obj_tcp: np.ndarray
    """(4, 4) TCP pose in the canonical frame."""
    width: float
    """Estimated width of the feature the fingers close across (m)."""
    prior: float
    """Preference among a category's grasps, from the measured success (0-1)."""


def tcp_pose(position, approach, closing) -> np.ndarray:
    """(4, 4) TCP frame from a position, an approach (+z) and a closing (+y) direction."""
    z = np.asarray(approach, float)
    z = z / np.linalg.norm(z)
    y = np.asarray(closing, float)
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([np.cross(y, z), y, z], axis=1)
    pose[:3, 3] = position
    return pose


def _radial(phi: float) -> np.ndarray:
    return np.array([np.cos(phi), 0.0, np.sin(phi)])


def _tangent(phi: float) -> np.ndarray:
    return np.array([-np.sin(phi), 0.0, np.cos(phi)])


TURNED_OVER = {"can": (0, ("top", "side")), "mug": (0, ("handle", "body")),
               "camera": (2, ("body",))}
"""Categories whose grasped features look the same turned upside down: (the canonical axis
of the half turn, the grasps that still hold). The mug turns about x, which keeps its handle
at +x (its rim is on the table then); the camera about z, which keeps the lens at +z (the
body's bottom is as wide as its top, the hump left aside). An upside-down bowl has no grasp
for an 8 cm hand (its rim is on the table, its foot ring is a dome), a bottle no neck."""


def turned_over(category: str) -> tuple[np.ndarray, tuple[str, ...]] | None:
    """(4, 4) half turn that maps the ``category``'s canonical frame onto itself turned upside
    down, and the grasps valid in the turned frame; None where the category has none."""
    if category not in TURNED_OVER:
        return None
    axis, names = TURNED_OVER[category]
    turn = np.eye(4)
    turn[:3, :3] = np.diag([-1.0 if i != axis else 1.0 for i in range(3)])
    return turn, names


DOWN = np.array([0.0, -1.0, 0.0])
Y_UP = np.array([0.0, 1.0, 0.0])
LID_ABOVE_BASE_M = 0.03
"""Laptop points this high above the cloud's lowest are the lid (bases are <= 2 cm)."""


def side_grasps(y: float, width: float, prior: float, n: int = 16, centre=(0.0, 0.0),
                name: str = "side") -> list[CanonicalGrasp]:
    """Horizontal approaches toward the y axis (at ``centre`` in x, z), closing across it."""
    out = []
    for phi in np.linspace(0, 2 * np.pi, n, endpoint=False):
        pos = np.array([centre[0], y, centre[1]])
        out.append(CanonicalGrasp(name, tcp_pose(pos, -_radial(phi), _tangent(phi)), width,
                                  prior))
    return out


def top_grasps(y: float, width: float, prior: float, n: int = 16, position=(0.0, 0.0),
               name: str = "top") -> list[CanonicalGrasp]:
    """Top-down approaches, the closing direction turned in steps about y."""
    pos = np.array([position[0], y, position[1]])
    return [CanonicalGrasp(name, tcp_pose(pos, DOWN, _radial(phi)), width, prior)
            for phi in np.linspace(0, np.pi, n, endpoint=False)]


def rim_grasps(rim_radius: float, y_top: float, slope: float, prior: float,
               phis: np.ndarray, centre=(0.0, 0.0), name: str = "rim") -> list[CanonicalGrasp]:
    """Pinches of a revolved wall at its rim, closing along the wall normal."""
    out = []
    for phi in phis:
        r = _radial(phi)
        along_wall_up = np.sin(slope) * r + np.cos(slope) * np.array([0.0, 1.0, 0.0])
        normal = np.cos(slope) * r - np.sin(slope) * np.array([0.0, 1.0, 0.0])
        rim = np.array([centre[0], y_top, centre[1]]) + rim_radius * r
        pos = rim - RIM_DEPTH_M * along_wall_up - 0.003 * normal  # on the wall's mid-line
        out.append(CanonicalGrasp(name, tcp_pose(pos, -along_wall_up, normal), 0.006, prior))
    return out


RIM_ACROSS_DEG = (45.0, -45.0)
"""Turns (deg) of a mug's rim pinch about its closing axis (`across_the_rim`). Not 90: in
the 5- and 10-object pile rounds of seeds 0-19 and 100-119 (oracle and learned) and
500-519 (learned), the pinches turned by 90 deg, straight down onto the wall beside the
opening, held 0 times of 16 (13 missed, 2 collisions, 1 slipped), those turned by 45 deg
23 of 24."""
RIM_ACROSS_COS = np.cos(np.radians(45.0))
"""A mug whose axis lies more than 45 deg from the table's up gets the pinches across its rim
(standing, its rim pinches from above take it, and the extra candidates would quadruple the
time spent filtering the grasps of one whose rim a neighbour blocks)."""
RIM_ACROSS_PRIOR = 0.1
"""Below every other grasp of a mug, the seen-top grasps' included: single mugs dropped as a
pile (seeds 0-39, ground-truth poses), 26 lying on their side, were picked 9 times before and
16 times with these (7 of their 10 attempts held); ranked first (prior 0.6), they were tried
before the body grasps that held narrow mugs and missed 4 of those."""


def across_the_rim(grasp: CanonicalGrasp, deg: float) -> CanonicalGrasp:
    """A rim pinch approached across the rim rather than down the axis: the same TCP and
    closing direction (across the wall), the approach turned by ``deg`` about the closing
    axis. A mug lying on its side has its rim upright; the pinches that come down the axis
    come in sideways, level with the table, while one turned by 45 deg comes from above and
    beyond the opening, the palm clear of the body (one turned by 90 deg, straight down onto
    the wall beside the opening, never held in piles: `RIM_ACROSS_DEG`)."""
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_euler("y", deg, degrees=True).as_matrix()  # the TCP's y: closing
    return CanonicalGrasp("rim_across", grasp.T_obj_tcp @ turn, grasp.width, RIM_ACROSS_PRIOR)


def level_rim_phis(table_up: np.ndarray) -> np.ndarray:
    """Angles (rad) about a lying mug's axis of its rim's two level points, where the rim's
    radial is square to ``table_up`` (3,), the table normal in the canonical frame, and
    `MUG_HANDLE_CLEAR_RAD` or more from the handle. Pinched there, approached along the
    axis into the mouth, the hand's long palm lies level above the table; the 9 evenly spaced
    angles lie up to 14 deg off them, and on three lying mugs of a pile every one of their
    pinches put the palm into the table."""
    phi = np.arctan2(-float(table_up[0]), float(table_up[2]))
    both = np.mod([phi, phi + np.pi], 2 * np.pi)
    return both[(both >= MUG_HANDLE_CLEAR_RAD) & (both <= 2 * np.pi - MUG_HANDLE_CLEAR_RAD)]


def canonical_grasps(category: str, size: np.ndarray, points: np.ndarray | None = None,
                     table_up: np.ndarray = Y_UP) -> list[CanonicalGrasp]:
    """Every canonical grasp of a ``category`` object of extents ``size`` (x, y, z).

    Args:
        points: (N, 3) observed points in the canonical frame; the laptop's lid
            grasp is found from them, and the camera gets more places to try.
        table_up: (3,) the table normal in the canonical frame; it tells a laptop
            turned over and a mug lying on its side.
    """
    sx, sy, sz = (float(v) for v in size)
    top, bottom = sy / 2, -sy / 2
    if category == "bottle":
        return (side_grasps(bottom + 0.3 * sy, sx, 1.0)
                + top_grasps(top - 0.015, 0.35 * sx, 1.1, name="neck"))
    if category == "can":
        return (top_grasps(top - min(0.02, 0.25 * sy), sx, 1.0)
                + side_grasps(0.0, sx, 0.8))
    if category == "bowl":
        return rim_grasps(sx / 2, top, BOWL_WALL_SLOPE_RAD, 1.0,
                          np.linspace(0, 2 * np.pi, 16, endpoint=False))
    if category == "mug":
        diameter = sz
        axis_x = -sx / 2 + diameter / 2  # the handle widens the box toward +x
        phis = np.linspace(MUG_HANDLE_CLEAR_RAD, 2 * np.pi - MUG_HANDLE_CLEAR_RAD, 9)
        on_its_side = abs(float(table_up[1])) < RIM_ACROSS_COS  # its rim stands up
        if on_its_side:
            phis = np.concatenate([phis, level_rim_phis(table_up)])
        grasps = rim_grasps(diameter / 2, top, 0.0, 1.0, phis, centre=(axis_x, 0.0))
        if on_its_side:
            grasps += [across_the_rim(g, deg) for g in grasps for deg in RIM_ACROSS_DEG]
        handle_x = sx / 2 - 0.009  # the handle's outer upright
        grasps.append(CanonicalGrasp("handle", tcp_pose([handle_x, 0.0, 0.0], DOWN,
                                                        [0.0, 0.0, 1.0]), 0.014, 0.7))
        if diameter < GRIPPER_OPENING_M - 0.012:
            grasps += side_grasps(0.0, diameter, 0.5, n=8, centre=(axis_x, 0.0), name="body")
        return grasps
    if category == "camera":
        body_depth = min(0.045, sz)
        z_body = -sz / 2 + body_depth / 2  # the lens sticks out toward +z
        # Beside the lens, and nearer the middle the better (less torque about the
        # closing axis). Seen points let the planner find where the lens and grip
        # leave room; without them, 0.35 of the width clears most lenses.
        offsets = (np.linspace(-0.4, 0.4, 9) if points is not None else np.array([-0.35, 0.35]))
        # The prism hump stands ~1 cm above the body: reach 3.5 cm below the top.
        return [CanonicalGrasp("body", tcp_pose([f * sx, top - 0.035, z_body], DOWN,
                                                [0.0, 0.0, 1.0]), body_depth,
                               1.0 - 0.5 * abs(f))
                for f in offsets]
    if category == "laptop":
        return laptop_lid_grasps(size, points, table_up)
    raise ValueError(f"no grasps for category {category!r}")


def laptop_lid_grasps(size: np.ndarray, points: np.ndarray | None,
                      table_up: np.ndarray = Y_UP) -> list[CanonicalGrasp]:
    """Pinches of the lid's top edge, closing across the lid, from the observed points.

    The lid is the part of the cloud more than `LID_ABOVE_BASE_M` above its
    lowest points (the base on the table). A plane fitted to it (3D PCA: the
    least direction is its normal) gives the closing direction; the in-plane
    direction nearest to the table's up runs from the hinge to the top edge.
    Measuring from the table and the cloud rather than the estimated pose keeps
    the grasp on the lid when the estimate is off (a 20 deg heading error
    turned the old y-z projection of the lid, and the fingers closed on its face).

    Args:
        table_up: (3,) the table normal in the canonical frame (the estimate's y
            axis may be tilted by 20 deg).
    """
    if points is None or float(size[1]) < 0.05:
        return []  # closed: a flat slab with no edge the fingers can reach
    if float(table_up[1]) < 0.0:
        # Turned over onto the lid's back, the base stands up instead; pinched by its front
        # edge, far from the centre of mass, it held 2 times of 14 in five- and ten-object
        # piles (the oracle's poses among them), where grasps over the seen top held 4 of 6.
        return []
    height = points @ table_up
    lid = points[height > np.percentile(height, 1) + LID_ABOVE_BASE_M]
    if len(lid) < 20:
        return []
    centre = lid.mean(axis=0)
    normal = np.linalg.svd(lid - centre, full_matrices=False)[2][2]
    up = table_up - (table_up @ normal) * normal
    if np.linalg.norm(up) < 0.25:
        return []  # the fitted plane lies within 15 deg of flat: no lid standing up
    up /= np.linalg.norm(up)
    hinge = np.cross(up, normal)
    local = lid - centre
    extent = float(np.percentile(local @ up, 98))
    lo, hi = np.percentile(local @ hinge, [2, 98])
    edge = centre + (extent - RIM_DEPTH_M) * up + 0.5 * (lo + hi) * hinge
    grasps = [CanonicalGrasp("lid", tcp_pose(edge + f * (hi - lo) * hinge, -up, normal), 0.01,
                             1.0) for f in (0.0, -0.2, 0.2)]
    # The lid's side edges, approached across the hinge: a lid leaning back far
    # from the base puts its top edge out of the arm's reach.
    middle = centre + 0.5 * (lo + hi) * hinge
    for side, end in ((1.0, hi), (-1.0, lo)):
        position = middle + (end - 0.5 * (lo + hi) - side * RIM_DEPTH_M) * hinge
        grasps.append(CanonicalGrasp("lid_side", tcp_pose(position, -side * hinge, normal),
                                     0.01, 0.6))
    return grasps
