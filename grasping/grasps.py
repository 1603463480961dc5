"""Canonical grasp primitives: TCP poses in an object's canonical frame, scaled by its size.

A canonical grasp is a TCP pose in the canonical (NOCS) frame: +y up, origin at
the box centre, metric. TCP frame (docs/design.md): origin between the fingertip
pads, +z the approach direction, +y the closing direction. The primitives here
(top-down, side and rim grasps) are what each category's grasps are built of;
which a category uses, and why, is its module's in `grasping.categories` (from
the measurements in docs/grasp-physics.md: what held each category 5/5).

Symmetric objects are expanded over rotations about y. Rim and edge grasps aim
a few millimetres below the estimated top (a 2 cm upward pose error closed the
fingers above the rim in the measurements).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRIPPER_OPENING_M = 0.08
RIM_DEPTH_M = 0.012
"""How far below the estimated rim top the fingertip centre aims."""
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


DOWN = np.array([0.0, -1.0, 0.0])
Y_UP = np.array([0.0, 1.0, 0.0])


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
