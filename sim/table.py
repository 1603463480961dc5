"""The table top and the region of it the arm picks from: one definition for the pile that
must come to rest in it, the round that counts what is still on the table, and the push
that must leave an object where a grasp can reach it."""

from __future__ import annotations

import numpy as np

REACH_X = (0.26, 0.78)
REACH_Y = 0.40
"""The pick region (m): world x range and largest |y| within the Panda's reach from above
(the layouts' pick area and a little more)."""


def over_table(config, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Whether each point lies over the table top of a `sim.world.WorldConfig`, at least
    ``margin`` (m) inside its edges.

    Args:
        config: the world's `WorldConfig` (table centre and half extents).
        xy: (N, 2) or (2,) world positions (m); a z column, if given, is ignored.

    Returns:
        (N,) bool, or a bool for one point.
    """
    xy = np.asarray(xy, dtype=float)
    hx, hy, _ = config.table_half_extents
    inside = ((np.abs(xy[..., 0] - config.table_center_x) <= hx - margin)
              & (np.abs(xy[..., 1]) <= hy - margin))
    return inside if inside.ndim else bool(inside)


def in_reach(xy: np.ndarray) -> bool:
    """Whether a world position (2,) or (3,) (m) lies in the pick region."""
    x, y = float(xy[0]), float(xy[1])
    return REACH_X[0] <= x <= REACH_X[1] and abs(y) <= REACH_Y
