"""Top-down grasps read off an object's observed points alone.

The canonical grasps of `grasping.grasps` assume an object standing up or
lying as the spread layout lays it; in a pile a mug lies on its side, a
camera on its back, a bowl upside down, and their canonical grasps all come
from below or through the table. What any parallel gripper can still try is
the top of what it sees: straight down over the highest part of the object,
closing across it in one of several horizontal directions, with the fingers
2 cm below the top, centred on the top's ridge (then, ranked below, on the
middle of its top layer: `OFF_RIDGE_PENALTY`; for a camera, last, 1 cm below
the top, which takes a short lens standing up off a camera on its back:
`SHALLOW_DEPTH_M`). The planner runs these through
the same width, collision and reachability checks as the canonical grasps and
ranks them below those (`SEEN_PRIOR`), so they matter where the category's
grasps find nothing.

From a detector's mask the top is read off the points less any patch that
rises above the object's main surface (`spill_free`): a mask that spills
over its edge onto a taller neighbour brings a patch of the neighbour's
surface with it, whose top would win. (An exact mask needs no such care.)
"""

from __future__ import annotations

from itertools import product

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from grasping.grasps import tcp_pose

SEEN_TOP = "seen-top"
"""The grasps' source name (`planner.Grasp.source`)."""
SEEN_PRIOR = 0.4
"""Preference of a seen-points grasp: below every canonical grasp's."""
RIDGE_M = 0.005
"""The ridge: observed points within this of the highest one; the grasps centre on it."""
TOP_LAYER_M = 0.03
"""The top layer: observed points within this of the highest one; grasps centred on it are
tried after the ridge's (`OFF_RIDGE_PENALTY`)."""
OFF_RIDGE_PENALTY = 0.3
"""Prior lost by a grasp centred on the top layer rather than the ridge: on a round top (a
mug or a can on its side) the layer's middle lies toward the camera, whose side of the
object it sees more of, and the far finger lands on the hidden far flank
(docs/decisions/seen-top-grasps.md)."""
DEPTH_M = 0.02
"""How far below the seen top the TCP goes."""
SHALLOW_DEPTH_M = 0.01
"""A second depth below the seen top, for a short protrusion on a wide body (a camera on its
back, its lens up): at `DEPTH_M` the fingers' sweep takes in the body under it, wider than the
opening."""
SHALLOW_PENALTY = 1.0
"""Prior lost by a grasp at `SHALLOW_DEPTH_M`: it ranks below every grasp at the full depth, a
fallback, tried only where a category says so
(`grasping.categories.CategoryGrasps.shallow_seen_top`)."""
MIN_POINTS = 30
"""Fewer observed points than this give no grasp."""
ALONG_VIEW_PENALTY = 0.3
"""Prior lost by a grasp closing along the camera's line of sight (x |cos| of the angle):
the object's far side is hidden there, so the seen width is too small."""
SURFACE_LINK_M = 0.006
"""Observed points closer than this lie on one surface (`spill_free`)."""
SPILL_RISE_M = 0.01
"""A patch cut off from the main surface that rises more than this above its top is a
neighbour's (`spill_free`)."""


def spill_free(points: np.ndarray, link_m: float = SURFACE_LINK_M,
               rise_m: float = SPILL_RISE_M) -> np.ndarray:
    """``points`` (N, 3), world frame, less the patches that rise above the object's main
    surface: (M, 3).

    The points are split into surfaces joined by steps shorter than ``link_m``; the largest
    is the object's. A patch of a taller neighbour seen through a mask's spill is cut from
    it by a depth jump wider than the sensor's point spacing (1-3 mm at the table), and
    rises above its top. Patches that do not (a vessel's inner wall, beyond a depth jump at
    the near rim; a piece an occluder cuts off) do not move the top and are kept.
    """
    pairs = cKDTree(points).query_pairs(link_m, output_type="ndarray")
    n = len(points)
    links = coo_matrix((np.ones(len(pairs), bool), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, label = connected_components(links, directed=False)
    main = np.bincount(label).argmax()
    top = float(np.percentile(points[label == main, 2], 98))
    patch_top = np.full(count, -np.inf)
    np.maximum.at(patch_top, label, points[:, 2])
    return points[(label == main) | (patch_top[label] <= top + rise_m)]


def seen_top_grasps(points_world: np.ndarray | None, seen_from: np.ndarray | None = None,
                    directions: int = 12, drop_spill: bool = False, shallow: bool = False
                    ) -> list[tuple[str, np.ndarray, float]]:
    """(name, world TCP pose (4, 4), prior) of top-down grasps over the observed top.

    Args:
        points_world: (N, 3) the object's observed points, world frame (z up).
        seen_from: (3,) the camera position they were seen from; grasps closing across
            its line of sight rank first (`ALONG_VIEW_PENALTY`).
        drop_spill: read the top off `spill_free` points (they come from a mask that may
            spill onto a neighbour).
        shallow: each grasp at `SHALLOW_DEPTH_M` too, ranked below (`SHALLOW_PENALTY`).
    """
    if points_world is None or len(points_world) < MIN_POINTS:
        return []
    if drop_spill:
        points_world = spill_free(points_world)
        if len(points_world) < MIN_POINTS:
            return []
    z = points_world[:, 2]
    top = float(np.percentile(z, 98))
    height = top - float(np.percentile(z, 2))
    ridge = np.median(points_world[z > top - RIDGE_M, :2], axis=0)
    layer = np.median(points_world[z > top - TOP_LAYER_M, :2], axis=0)
    centres = [(ridge, 0.0)]
    if np.linalg.norm(layer - ridge) > RIDGE_M:
        centres.append((layer, OFF_RIDGE_PENALTY))
    depths = [(DEPTH_M, 0.0)] + [(SHALLOW_DEPTH_M, SHALLOW_PENALTY)] * shallow
    down = np.array([0.0, 0.0, -1.0])
    out = []
    for (centre, off_ridge), (depth, shallower) in product(centres, depths):
        penalty = off_ridge + shallower
        position = np.array([*centre, top - min(depth, 0.5 * height)])
        view = np.zeros(2)
        if seen_from is not None:
            view = position[:2] - np.asarray(seen_from, float)[:2]
            view /= max(float(np.linalg.norm(view)), 1e-9)
        for a in np.linspace(0, np.pi, directions, endpoint=False):
            closing = np.array([np.cos(a), np.sin(a)])
            prior = SEEN_PRIOR - penalty - ALONG_VIEW_PENALTY * abs(float(closing @ view))
            out.append((SEEN_TOP, tcp_pose(position, down, [*closing, 0.0]), prior))
    return out
