"""Table refinement: the network's pose, made to rest on the table it was seen on.

The network estimates each object alone, from its own points. It does not
know what the scene makes plain: every object stands or lies on the table,
whose plane the depth around the objects gives to a millimetre. Given that
plane (`perception.table.plane`), an estimate is corrected in these cases:

1. Upright (the estimated up axis within ``upright_deg`` of the table
   normal): the up axis is turned onto the normal, the smallest rotation
   that does it, and the centre moved along the normal to half the object's
   observed height, which becomes the height of its box.
2. Box-shaped categories (camera, laptop) upright: where a side of the
   points' footprint rectangle on the table lies within ``yaw_deg`` of the
   estimated canonical x, the yaw, the in-plane centre and the x and z
   extents are taken from the rectangle. The network chooses which side
   (the lens side, the hinge); the rectangle only sharpens the choice.
   Where no side is that near, the box is not where the network put it (in
   160 frames of ten-object val piles 14 cameras and 10 laptops, in 200
   spread val frames 4 and 2, none within 10 deg 5 cm), and the estimate is
   left as the network gave it.
   A laptop seen from behind its lid shows no base: where the rectangle is
   much shorter than the network's extent, the box keeps the network's
   extent, grown from the rectangle toward the network's centre.
3. Mugs upright: a circle of the estimated body radius is fitted to the
   points on the table plane; points well outside it, between the base and
   the rim, are the handle. Where the handle's direction lies within
   ``handle_deg`` of the estimated canonical x (handle toward +x), the yaw
   is taken from it and the centre from the circle. A hidden handle leaves
   the network's yaw.
4. Cans upright: a can is a cylinder, so its in-plane centre comes from a
   circle of the estimated radius fitted to the side between 20 and 80 % of
   its height (a bottle's shoulders and a bowl's open top do not fit one).
5. Lying (bottle, can, mug with the up axis within ``lying_deg`` of the
   plane, its seen top no higher than its body's diameter allows): the
   axis is laid flat and the body's axis put one radius above the table.
   One leaning on another in a pile rises higher, and keeps the network's
   tilt. A mug whose top is a strip as low as that lies too, whatever the
   network's tilt, where its points tell which end is the mouth: its axis
   is the strip's (`top_strip_axis`). A mug laid flat is rolled about its
   axis to the handle its points show (`lying_handle`).
6. Open vessels (bowl, mug) upright or upside down: which, the points say.
   Seen from above, an upright vessel's middle is its inside, well below
   its rim; an upside-down one's middle is its base, its highest part. (In
   a pile many land upside down, and the network, which sees the object
   alone, often calls them upright; a rim grasp of an upturned bowl closes
   on its foot.) Where the middle's points settle it, the up axis is turned
   onto the normal or against it; an upside-down vessel is boxed like an
   upright one. A mug must show a level top for either (`top_roundness`:
   its rim's ring or its base, not the strip of a body lying on its side or
   leaning on another, which the network often calls upright too), unless
   the image's edge cuts it.

An object whose mask reaches the image's edge is seen only in part: its seen
height bounds its height from below, so its box keeps the network's height
where that is larger. (Its footprint is cut too, but growing it toward the
network's extent, as for a laptop's hidden base, measured worse on val
frames: the network's in-plane extents and centre are further off than a cut
rectangle is.)

A laptop turned over onto its lid's back shows the same L from above as one
standing on its base, and the network often calls it upright; what tells them
apart is the part lying flat: a base is 12-20 mm thick, a lid 6-10 mm. A
laptop whose flat part lies less than ``turned_laptop_m`` above the table is
left as the network gave it (its lid grasps would pinch the standing base).

An estimate called upright or upside down must stand about as tall as the
network says: a bottle lying in a pile that the network calls upright shows
a third of its height above the table. Where the seen height is less than
the network's over ``seen_height_ratio``, the estimate is left as the
network gave it (for the categories that can lie so: ``height_categories``).

A bowl called upright that rises higher than three quarters of its width
leans against another: bowls are wider than tall. So does one that rises
higher than half its width with a top that is a sliver of its rim, not a
ring. Either is left as the network gave it (``wide_height_ratio``,
``sliver_height_ratio``).

An estimate outside these cases is left as the network gave it, and so is
an upright one with too few depth points to measure and every estimate of
a frame whose table plane cannot be fitted. So is an object that does not
rest on the table (one on top of others in a pile): where both its lowest
seen point and the bottom of the network's box are more than
``off_table_m`` above the plane, nothing is snapped to the table. (Either
alone is not enough: a pack's back row shows no bottom, and the network's
box may sink a little.) The refinement reads only the depth and the masks,
never ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from perception.pose.preprocess import MIN_POINTS, masked_points
from perception.table.categories import rules_of
from perception.table.fits import (
    TURN_OVER,
    angle_deg,
    cut_by_border,
    low_enough_to_lie,
    off_table,
    open_side_up,
    seen_top,
    top_roundness,
    top_strip_axis,
    turn_onto,
)
from perception.table.plane import TablePlane, footprint
from perception.types import PoseEstimate


@dataclass(frozen=True)
class TableRefineConfig:
    """When and how the table refinement corrects an estimate (thresholds; which category
    each applies to is its rules' in `perception.table.categories`, and the measurements
    behind each value are in docs/decisions/table-refinement.md)."""

    enabled: bool = True
    """Refine the network's estimates against the table plane (off: the network alone)."""
    upright_deg: float = 25.0
    """Estimated up axis within this of the table normal: the object stands upright."""
    lying_deg: float = 25.0
    """Up axis within this of the table plane: an object that may lie lies on its side."""
    yaw_deg: float = 25.0
    """Footprint side within this of the estimated x: take the yaw from the footprint."""
    hidden_side_ratio: float = 1.3
    """Network extent above this times the footprint's: that part of the footprint is hidden."""
    handle_deg: float = 45.0
    """Mug handle within this of the estimated x: take the yaw from the handle."""
    handle_margin_m: float = 0.012
    """Points this far outside the fitted mug body count as handle."""
    off_table_m: float = 0.015
    """An object whose lowest seen point and estimated bottom are both this far above the
    table rests on something else: it is left as the network gave it."""
    border_px: int = 2
    """A mask within this many pixels of the image's edge (at least 1: touching it) is cut
    off by it."""
    lying_margin: float = 0.3
    """A body whose seen top rises above its diameter times 1 + this is not lying on the
    table (in a pile it leans on another): it keeps the network's tilt."""
    open_depth: float = 0.3
    """An open vessel's middle lies this fraction of its height below its top (its inside);
    an upturned one's middle is its top."""
    level_top_ratio: float = 0.25
    """A top whose roundness (`top_roundness`) is below this is a strip or a sliver, not a
    level ring: the object lies or leans."""
    seen_height_ratio: float = 1.25
    """An estimate called upright whose seen height times this falls short of the network's
    height does not stand as called."""
    wide_height_ratio: float = 0.75
    """A bowl called upright whose points rise higher than this times its width leans on
    another (the generated bowls are at most 0.67 times as tall as wide)."""
    sliver_height_ratio: float = 0.5
    """A bowl called upright rising higher than this times its width with a sliver of a top
    (below ``level_top_ratio``) leans too."""
    turned_laptop_m: float = 0.011
    """A laptop whose flat part (the median height of its points within 3 cm of its lowest)
    lies lower than this above the table is a lid, not a base: turned over, it is left as
    the network gave it."""


def refine_estimate(estimate: PoseEstimate, points: np.ndarray, plane: TablePlane,
                    config: TableRefineConfig, cut: bool = False) -> PoseEstimate:
    """One estimate refined against the table; ``points`` (N, 3) are its masked depth points,
    ``cut`` whether its mask reaches the image's edge (`cut_by_border`)."""
    if not estimate.valid:
        return estimate
    rules = rules_of(estimate.category)
    n = plane.normal
    R, t, size = estimate.R, estimate.t, estimate.size.copy()
    if off_table(estimate, points, plane, config.off_table_m):
        return estimate
    tilt = angle_deg(R[:, 1], n)
    diameter = rules.body(size)[0]
    low = rules.lies and low_enough_to_lie(points, plane, diameter, config.lying_margin)
    axis, along_strip = None, False
    if low and abs(90.0 - tilt) < config.lying_deg:
        axis = R[:, 1] - (R[:, 1] @ n) * n
    elif (low and rules.strip_lies and not cut and len(points) >= MIN_POINTS
          and seen_top(points, plane) < (size[1] + diameter) / 2
          and top_roundness(points, plane) < config.level_top_ratio):
        # Lower than halfway from the network's diameter up to its height: an object standing
        # shows its height.
        axis, along_strip = top_strip_axis(points, plane), True  # whatever the network's tilt
        if axis is not None and axis @ R[:, 1] < 0:
            axis = -axis  # the nearer way round; only the points tell the mouth
    if axis is not None:
        R = turn_onto(R[:, 1], axis / np.linalg.norm(axis)) @ R
        on_axis = t + R @ rules.body(size)[1]  # the body's axis (a mug's box reaches out)
        if rules.lay_flat is not None:
            laid = rules.lay_flat(points, plane, R, on_axis, diameter, size, config,
                                  along_strip)
            if laid is None:
                return estimate
            R, on_axis, diameter, size = laid
        t = on_axis - R @ rules.body(size)[1] + (diameter / 2 - plane.height(on_axis)) * n
        return replace(estimate, R=R, t=t, size=size, refinement="lying")
    estimated_upside_down = rules.open_top and 180.0 - tilt <= config.upright_deg
    if (tilt > config.upright_deg and not estimated_upside_down) or len(points) < MIN_POINTS:
        return estimate
    box = footprint(points, plane)
    upside_down = estimated_upside_down
    if rules.open_top:
        upright = open_side_up(points, plane, box, float(min(size[0], size[2])),
                               config.open_depth)
        upside_down = upside_down if upright is None else not upright
    if not rules.stands(estimate=estimate, points=points, plane=plane, box=box, size=size,
                        upside_down=upside_down, cut=cut, config=config):
        return estimate  # lying, leaning or turned over: not what it was called
    if upside_down != estimated_upside_down:
        R = R @ TURN_OVER
    size[1] = max(box.top, estimate.size[1]) if cut else box.top
    R = turn_onto(R[:, 1], -n if upside_down else n) @ R
    t = t + (size[1] / 2 - plane.height(t)) * n
    if upside_down:  # boxed as an upright one is, turned over
        return replace(estimate, R=R, t=t, size=size, refinement="upside-down")
    refinement = "upright"
    if rules.snap is not None:
        snapped = rules.snap(R, t, size, points, plane, box, estimate, config)
        if snapped is None:
            return estimate  # no side of the footprint where the box should have one
        R, t, size, refinement = snapped
    return replace(estimate, R=R, t=t, size=size, refinement=refinement)


def refine_on_table(estimates: list[PoseEstimate], depth: np.ndarray, K: np.ndarray,
                    masks: list[np.ndarray], plane: TablePlane,
                    config: TableRefineConfig) -> list[PoseEstimate]:
    """Every estimate of a frame refined against its table ``plane`` (masks in the same order)."""
    return [refine_estimate(e, masked_points(depth, K, m & np.isfinite(depth)), plane, config,
                            cut_by_border(m, config.border_px))
            if e.valid else e for e, m in zip(estimates, masks, strict=True)]
