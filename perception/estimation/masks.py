"""Detector masks fit for pose estimation: the table cut away, a neighbour's surface given back.

    off_table, for_pose = trim_masks(detections, depth, K)

INKL-Pose reads every depth pixel of a mask as the object's, and a few pixels
of something else move its pose far. What is left of a detector's mask after
the table is mostly a neighbour's surface that the detector's grouping gave to
this object: a strip along the outline where the two meet, or a thick piece of
the neighbour.

The depth tells them apart: where one object stands in front of another the
depth jumps at the outline between them, while the surface of one object does
not jump. So a mask is cut into its smooth parts at depth edges (a pixel with
no return, or a 4-neighbour more than ``depth_jump_m`` away in depth), and a
part is kept when

- it touches the mask's core (the mask eroded by ``core_px``: a strip of a
  neighbour is thinner than that), and
- the smooth region of the scene it lies in is not another detection's (one
  whose core holds more of that region, where this mask's core holds less
  than ``own_share`` of its own there), and
- it lies within ``max_gap_m`` (in 3D) of the part that holds most of the
  core (a piece of something far away that no detection claims).

Thin parts of the object itself stay where they join it smoothly (a mug's
handle, a laptop's lid edge), which eroding the whole mask took away. The
figures behind each setting: docs/decisions/masks-for-pose.md.

Written by hand: a few array operations on `scipy.ndimage` labels; no
library segments a mask by depth continuity against its neighbours' cores.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from perception.types import Detection


@dataclass(frozen=True)
class PoseMaskConfig:
    """How detector masks are trimmed before pose estimation (`trim_masks`)."""

    table_clearance_m: float = 0.005
    """Pixels less than this high above the table plane are the table's, not the object's."""
    depth_jump_m: float = 0.02
    """A depth step between 4-neighbours larger than this (m) is an outline, not a surface."""
    core_px: int = 4
    """The core is the mask eroded by this many pixels: what the mask surely covers."""
    own_share: float = 0.25
    """A smooth region holding less than this share of a mask's core, and more of another
    detection's core, is the other's."""
    max_gap_m: float = 0.08
    """A part farther than this (m) from the part holding most of the core is not the
    object's."""
    min_kept: float = 0.5
    """Where less than this share of a mask would be kept, its core is used instead."""


def trim_masks(detections: list[Detection], depth: np.ndarray, K: np.ndarray,
               config: PoseMaskConfig = PoseMaskConfig()
               ) -> tuple[list[Detection], list[Detection]]:
    """Each detection without the table's pixels, and that without its neighbours' surface.

    The first list is an object's outline as seen (what the grasp planner keeps clear of:
    trimming it further would make neighbours look thinner than they are); the second is
    what INKL-Pose reads (`own_surface`). Both are one for one with ``detections``.

    Args:
        detections: from `InstanceDetector.detect`; depth (H, W) metres; K (3, 3).
    """
    from perception.pose.preprocess import pixels_to_points
    from perception.table.plane import NoTablePlane, frame_table_plane

    try:
        plane = frame_table_plane(depth, K, [d.mask for d in detections],
                                  np.random.default_rng(0))
    except NoTablePlane:
        plane = None
    off_table = []
    for det in detections:
        mask = det.mask.copy()
        if plane is not None:
            v, u = np.nonzero(mask & (depth > 0) & np.isfinite(depth))
            low = plane.height(pixels_to_points(u, v, depth[v, u], K)) < config.table_clearance_m
            mask[v[low], u[low]] = False
        off_table.append(replace(det, mask=mask))
    own = own_surface([d.mask for d in off_table], depth, K, config)
    for_pose = [replace(d, mask=m) for m, d in zip(own, off_table, strict=True)]
    return off_table, for_pose


def masks_for_pose(detections: list[Detection], depth: np.ndarray, K: np.ndarray,
                   config: PoseMaskConfig = PoseMaskConfig()) -> list[Detection]:
    """The detections with masks trimmed for pose estimation, one for one (the second half
    of `trim_masks`)."""
    return trim_masks(detections, depth, K, config)[1]


def own_surface(masks: list[np.ndarray], depth: np.ndarray, K: np.ndarray,
                config: PoseMaskConfig = PoseMaskConfig()) -> list[np.ndarray]:
    """Each mask's smooth parts that are its object's own (module docstring), one for one.

    Args:
        masks: (H, W) bool each, the same frame's detections (the table already cut away).
        depth: (H, W) metres, 0 = no return; K (3, 3).
    """
    if not masks:
        return []
    edges = depth_edges(depth, config.depth_jump_m)
    cores = [eroded_core(m, config.core_px, config.min_kept) for m in masks]
    regions, n = ndimage.label(np.logical_or.reduce(masks) & ~edges)
    # (masks, regions + 1): how many core pixels of each mask lie in each smooth region.
    core_in_region = np.stack([np.bincount(regions[c & ~edges], minlength=n + 1)
                               for c in cores])
    core_in_region[:, 0] = 0
    out = []
    for i, mask in enumerate(masks):
        mine = core_in_region[i]
        others = np.delete(core_in_region, i, axis=0).max(0, initial=0)
        theirs = (others > mine) & (mine < config.own_share * max(1, mine.sum()))
        parts, n_parts = ndimage.label(mask & ~edges)
        core_in_part = np.bincount(parts[cores[i] & ~edges], minlength=n_parts + 1)
        core_in_part[0] = 0
        kept = near_parts(parts, np.nonzero(core_in_part)[0], int(core_in_part.argmax()),
                          depth, K, config.max_gap_m)
        keep = kept[parts] & ~theirs[regions]
        out.append(keep if keep.sum() >= config.min_kept * mask.sum() else cores[i])
    return out


def near_parts(parts: np.ndarray, candidates: np.ndarray, main: int, depth: np.ndarray,
               K: np.ndarray, max_gap_m: float, max_points: int = 3000) -> np.ndarray:
    """(n_parts + 1,) bool over the labels of ``parts`` (H, W) int: the ``candidates`` whose
    nearest point lies within ``max_gap_m`` of part ``main``'s points (each part's points
    thinned to ``max_points``); label 0 (no part) is never kept."""
    from scipy.spatial import cKDTree

    from perception.pose.preprocess import masked_points

    near = np.zeros(int(parts.max()) + 1, bool)
    if main <= 0:
        return near

    def points(label: int) -> np.ndarray:
        found = masked_points(depth, K, parts == label)
        return found[::max(1, len(found) // max_points)]

    tree = cKDTree(points(main))
    for label in candidates:
        near[label] = label == main or tree.query(points(label), k=1)[0].min() <= max_gap_m
    near[0] = False
    return near


def depth_edges(depth: np.ndarray, jump_m: float) -> np.ndarray:
    """(H, W) bool: the pixels with no depth return, or a 4-neighbour more than ``jump_m``
    nearer or farther."""
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got {depth.shape}")
    z = np.nan_to_num(depth.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    edges = ~(z > 0)
    across = np.abs(np.diff(z, axis=1)) > jump_m
    down = np.abs(np.diff(z, axis=0)) > jump_m
    edges[:, 1:] |= across
    edges[:, :-1] |= across
    edges[1:, :] |= down
    edges[:-1, :] |= down
    return edges


def eroded_core(mask: np.ndarray, px: int, min_kept: float) -> np.ndarray:
    """``mask`` eroded by up to ``px`` pixels, never below ``min_kept`` of its pixels.

    The image's edge is no outline (nothing spills over it): the erosion works from inside
    only, so a mask cut by the edge still reaches it.
    """
    floor = min_kept * mask.sum()
    for _ in range(px):
        eroded = ndimage.binary_erosion(mask, border_value=1)
        if eroded.sum() < floor:
            break
        mask = eroded
    return mask
