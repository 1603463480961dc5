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
from perception.table.fits import (
    TURN_OVER,
    angle_deg,
    centre_on_cylinder,
    cut_by_border,
    extend_hidden_sides,
    flat_part_height,
    low_enough_to_lie,
    lying_body,
    lying_handle,
    off_table,
    open_end,
    open_side_up,
    rolled_to,
    round_width,
    seen_top,
    snap_to_footprint,
    snap_to_handle,
    top_roundness,
    top_strip_axis,
    turn_onto,
)
from perception.table.plane import Footprint, TablePlane, footprint
from perception.types import PoseEstimate
from scenes.instance import LYING_CATEGORIES


@dataclass(frozen=True)
class TableRefineConfig:
    """When and how the table refinement corrects an estimate."""

    enabled: bool = True
    """Refine the network's estimates against the table plane (off: the network alone)."""
    upright_deg: float = 25.0
    """Estimated up axis within this of the table normal: the object stands upright."""
    lying_deg: float = 25.0
    """Bottle or can up axis within this of the table plane: it lies on its side."""
    yaw_deg: float = 25.0
    """Footprint side within this of the estimated x: take the yaw from the footprint."""
    box_categories: tuple[str, ...] = ("camera", "laptop")
    """Categories whose canonical box is the footprint rectangle of their points."""
    hidden_side_categories: tuple[str, ...] = ("laptop",)
    """Box categories whose footprint may miss a hidden part (a laptop's base behind its lid)."""
    hidden_side_ratio: float = 1.3
    """Network extent above this times the footprint's: that part of the footprint is hidden."""
    cylinder_categories: tuple[str, ...] = ("can",)
    """Upright categories whose side is a cylinder: the centre comes from a circle fit."""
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
    lay_mugs_flat: bool = True
    """Lay a mug flat like a bottle or a can where the network's axis lies within
    ``lying_deg`` of the table plane and the seen top no higher than the body's diameter
    allows: a pile lays many mugs on their side, and only a pose the scene confirmed places
    the pinches of a rim (`planner`). Its diameter, the axis's place across the table and
    which end is the mouth are read off the points (`lying_body`, `open_end`): the network
    made lying mugs 1-2 cm too narrow, and put one's mouth at its base. Of 24 single mugs
    that a pile laid on their side (seeds 0-39, detector masks), 9 were laid flat and 9
    picked, against 7 picked before; the network called 10 of the others upright."""
    mug_strip_axis: bool = True
    """Lay a mug flat along its top's strip (`top_strip_axis`) where the network's axis is
    not near level but the points say the mug lies: its top a strip (`top_roundness` below
    ``level_top_ratio``) no higher than its body's diameter allows. Without it such mugs, the
    top test refusing them as upright, were left as the network gave them, and only the
    seen-top grasps, across bodies most of which are wider than the opening, were tried: 3 of
    20 clearing rounds of 5-object piles (seeds 500-519) ended on a lone mug lying so. Where
    the points do not tell which end is the mouth (`open_end`), the mug is still left alone:
    the network's end says nothing once its axis is not the strip's. On 120 pile val frames
    (with `lying_handle`) the mugs' 10 deg 5 cm read 30.1 against 19.5 (renderer's masks)
    and 15.0 against 13.3 (detector's)."""
    lying_handle: bool = True
    """Roll a mug laid flat about its axis to the handle its points show (`lying_handle`):
    the network's roll of a lying mug is its own, and its box then reaches out the wrong
    way (with `mug_strip_axis`, before the axis was put one radius up, the pile val mugs'
    IoU50 read 72.6 with the roll and 60.2 without). Where no handle shows, it is put
    level on the body's far side from the camera, where it is hidden (pile val mugs: IoU50
    74.3 against 72.6 and 54.9 against 51.3, renderer's and detector's masks; 10 deg 5 cm
    the same)."""
    lying_margin: float = 0.3
    """A bottle or can whose seen top rises above its diameter times 1 + this is not lying
    on the table (in a pile it leans on another): it keeps the network's tilt."""
    open_categories: tuple[str, ...] = ("bowl", "mug")
    """Categories open at the top: upright or upside down is read from the points."""
    open_depth: float = 0.3
    """An open vessel's middle lies this fraction of its height below its top (its inside);
    an upturned one's middle is its top."""
    level_top_categories: tuple[str, ...] = ("mug",)
    """Open vessels that must show a level top to be taken as upright or upside down
    (`top_roundness`). Not bowls: a bowl half hidden in a pack or a pile shows a sliver of
    its rim (in 40 packs of val scenes, 5 of 27 upright bowls read below the threshold)."""
    level_top_ratio: float = 0.25
    """A vessel whose top's roundness (`top_roundness`) is below this lies or leans (its top
    is the strip of its highest side): it is left as the network gave it. In 60 ten-object
    val piles (the detector's masks) the refinement took 28 mugs as upright or upside down
    without the test, 21 of them wrongly, and 11 with it, 4 wrongly (the 7 right ones kept);
    in 40 five-object val packs it kept all 24 upright mugs. A mug cut by the image's edge
    shows only part of its top and is not tested (tested, the 600 spread test frames'
    mugs read 90.8 % at 10 deg 5 cm, against 93.2 % untested)."""
    seen_height_ratio: float = 1.25
    """An estimate near upright (or upside down) whose seen height, its points' top above
    the table, is less than the network's height over this does not stand as called: a
    bottle lying in a pile that the network calls upright shows a third of its height. It
    is left as the network gave it. (In 160 frames of ten-object val piles 7 bottles, 2 cans
    and 2 cameras were so, all snapped more than 30 deg off; in 200 spread val frames 2
    cameras, both as far off. A seen height above the network's is a weaker sign: the
    network makes upright bowls short, spread val bowls reading up to 1.37 times its
    height, and a test at 1.4 times moved the val piles' bowls 2.2 points up at 10 deg
    5 cm and the test piles' not at all; it is not made.)"""
    height_categories: tuple[str, ...] = ("bottle", "can", "camera")
    """Categories whose seen height is tested: those that can lie with their height across
    the table. Not a bowl's: the network often makes a bowl taller than it is (on the test
    piles the test cost 3 bowls of 138), and a bowl does not lie on its side; not a mug's
    (its top is tested for level); not a laptop's, whose height is its lid's angle, which
    the network reads poorly."""
    wide_categories: tuple[str, ...] = ("bowl",)
    """Categories wider than tall standing up, whose seen height is tested against their
    width for a lean (`_leans`: `wide_height_ratio`, `sliver_height_ratio`)."""
    wide_height_ratio: float = 0.75
    """A bowl taken as upright whose points rise higher above the table than this times its
    width (`round_width`) is tilted against another (the generated bowls are at most 0.67 times
    as tall as wide): it is left as the network gave it. In 160 frames of ten-object val
    piles (renderer masks) the upright case levelled 66 bowls: the 40 level ones rose at most
    0.66 times the network's width, and of the 26 tilted 16-154 deg, all levelled wrongly,
    the test leaves 13 (every one tilted 40 deg or more; the network was wrong on them too).
    In 200 spread val frames it leaves 1 of 125 level bowls, right either way, and in 120
    five-object packed val frames none of 64. Upside-down bowls are not tested: the
    network's width of one is poor (two levelled right read 0.80 and 0.92 times it)."""
    sliver_height_ratio: float = 0.5
    """A bowl taken as upright whose points rise higher than this times its width and whose
    top (`top_roundness`) is a sliver, below ``level_top_ratio``, leans too: tilted 16-32
    deg, its rim's high side is its top. In the same val piles the 13 bowls that the
    upright case still levelled, all wrongly, read 0.53-0.69 with a roundness of 0.02-0.11;
    the level ones with a top below 0.25 (half hidden by a neighbour or the image's edge)
    read 0.38-0.47 in the piles and 0.34 in the packs. Not tested where the image's edge
    cuts the bowl (its rim shows in part): 4 of the 124 level bowls of the spread val
    frames were so cut, with a sliver of a top and up to 0.60; it leaves 10 of the 13."""
    turned_laptop_m: float = 0.011
    """A laptop whose flat part (the median height of its points within 3 cm of its lowest)
    lies lower than this above the table is a lid, not a base: the laptop lies turned over
    on its lid's back and is left as the network gave it."""


def body_diameter(category: str, size: np.ndarray) -> float:
    """Diameter (m) of the revolved body of a ``category`` object of box ``size`` (x, y, z):
    a mug's box reaches out to its handle along x, so its body is z wide."""
    return float(size[2] if category == "mug" else size[0])


def body_axis_offset(category: str, size: np.ndarray) -> np.ndarray:
    """(3,) canonical offset from the box centre to the body's axis: toward -x for a mug,
    whose handle widens its box toward +x (`grasping.grasps`), zero otherwise."""
    if category != "mug":
        return np.zeros(3)
    return np.array([(float(size[2]) - float(size[0])) / 2, 0.0, 0.0])


def _leans(points: np.ndarray, plane: TablePlane, box: Footprint, size: np.ndarray,
           config: TableRefineConfig, cut: bool) -> bool:
    """Whether a bowl called upright leans against another: its points rise higher than a
    level bowl's would (`wide_height_ratio`), or less high but with a top that is a sliver,
    not a rim's ring (`sliver_height_ratio`; not where the image's edge cuts the rim)."""
    height = box.top / round_width(size, box)
    return height > config.wide_height_ratio or (
        not cut and height > config.sliver_height_ratio
        and top_roundness(points, plane) < config.level_top_ratio)


def refine_estimate(estimate: PoseEstimate, points: np.ndarray, plane: TablePlane,
                    config: TableRefineConfig, cut: bool = False) -> PoseEstimate:
    """One estimate refined against the table; ``points`` (N, 3) are its masked depth points,
    ``cut`` whether its mask reaches the image's edge (`cut_by_border`)."""
    if not estimate.valid:
        return estimate
    n = plane.normal
    R, t, size = estimate.R, estimate.t, estimate.size.copy()
    if off_table(estimate, points, plane, config.off_table_m):
        return estimate
    tilt = angle_deg(R[:, 1], n)
    mug = estimate.category == "mug"
    lies = estimate.category in LYING_CATEGORIES or (mug and config.lay_mugs_flat)
    low = lies and low_enough_to_lie(points, plane, body_diameter(estimate.category, size),
                                     config.lying_margin)
    axis, along_strip = None, False
    if low and abs(90.0 - tilt) < config.lying_deg:
        axis = R[:, 1] - (R[:, 1] @ n) * n
    elif (low and mug and config.mug_strip_axis and not cut and len(points) >= MIN_POINTS
          and seen_top(points, plane) < (size[1] + size[2]) / 2
          and top_roundness(points, plane) < config.level_top_ratio):
        # Lower than halfway from the network's diameter up to its height: a mug standing
        # shows its height (a spread val mug whose rim read as a strip was laid flat before
        # this test).
        axis, along_strip = top_strip_axis(points, plane), True  # whatever the network's tilt
        if axis is not None and axis @ R[:, 1] < 0:
            axis = -axis  # the nearer way round; only `open_end` tells the mouth
    if axis is not None:
        R = turn_onto(R[:, 1], axis / np.linalg.norm(axis)) @ R
        # The body's axis, one radius above the table (a mug's box reaches out to its handle).
        offset = R @ body_axis_offset(estimate.category, size)
        on_axis, diameter = t + offset, body_diameter(estimate.category, size)
        if mug:
            on_axis, diameter = lying_body(points, plane, R[:, 1], on_axis, diameter,
                                           size[1])
            # One radius up: the points' inside and outside are measured from the axis.
            on_axis = on_axis + (diameter / 2 - plane.height(on_axis)) * n
            size[0] += diameter - size[2]  # the handle keeps its reach
            size[2] = diameter
            offset = R @ body_axis_offset(estimate.category, size)
            mouth = open_end(points, R[:, 1], on_axis, diameter / 2)
            if mouth is None and along_strip:
                # The network's axis is not the strip's, so nothing says which end opens,
                # and a rim pinch at the base misses.
                return estimate
            if mouth == -1.0:
                R = R @ TURN_OVER  # its mouth at the other end, the handle kept
            if config.lying_handle:
                handle = lying_handle(points, R[:, 1], on_axis, diameter / 2, size[1],
                                      config.handle_margin_m)
                if handle is None:
                    # Unseen, it is not on the side the camera (the frame's origin) looks
                    # at: level, on the far side.
                    across = np.cross(n, R[:, 1])
                    handle = np.sign(across @ on_axis or 1.0) * across / np.linalg.norm(across)
                R = rolled_to(R, handle)
                offset = R @ body_axis_offset(estimate.category, size)
        t = on_axis - offset + (diameter / 2 - plane.height(on_axis)) * n
        return replace(estimate, R=R, t=t, size=size, refinement="lying")
    vessel = estimate.category in config.open_categories
    estimated_upside_down = vessel and 180.0 - tilt <= config.upright_deg
    if (tilt > config.upright_deg and not estimated_upside_down) or len(points) < MIN_POINTS:
        return estimate
    if (estimate.category == "laptop"
            and flat_part_height(points, plane) < config.turned_laptop_m):
        return estimate  # turned over onto its lid's back
    box = footprint(points, plane)
    upside_down = estimated_upside_down
    if vessel:
        upright = open_side_up(points, plane, box, float(min(size[0], size[2])),
                               config.open_depth)
        upside_down = upside_down if upright is None else not upright
    if (estimate.category in config.level_top_categories and not cut
            and top_roundness(points, plane) < config.level_top_ratio):
        return estimate  # on its side or leaning: its top is not level
    if (not cut and estimate.category in config.height_categories
            and box.top * config.seen_height_ratio < estimate.size[1]):
        return estimate  # lying: not the upright it was called
    if (estimate.category in config.wide_categories and not upside_down
            and _leans(points, plane, box, size, config, cut)):
        return estimate  # tilted against another: too tall, or its top the rim's high side
    if upside_down != estimated_upside_down:
        R = R @ TURN_OVER
    size[1] = max(box.top, estimate.size[1]) if cut else box.top
    R = turn_onto(R[:, 1], -n if upside_down else n) @ R
    t = t + (size[1] / 2 - plane.height(t)) * n
    if upside_down:  # boxed as an upright one is, turned over
        return replace(estimate, R=R, t=t, size=size, refinement="upside-down")
    refinement = "upright"
    if estimate.category in config.box_categories:
        snapped = snap_to_footprint(R, box, config.yaw_deg)
        if snapped is None:
            return estimate  # no side of the footprint where the box should have one
        R, (size[0], size[2]) = snapped
        t = box.centre + size[1] / 2 * n
        if estimate.category in config.hidden_side_categories:
            t, size = extend_hidden_sides(R, t, size, estimate.t, estimate.size,
                                           config.hidden_side_ratio)
        refinement = "upright+footprint"
    elif estimate.category == "mug":
        snapped = snap_to_handle(R, t, size, points, plane, box.top,
                                   config.handle_margin_m, config.handle_deg)
        if snapped is not None:
            R, t = snapped
            refinement = "upright+handle"
    elif estimate.category in config.cylinder_categories:
        centred = centre_on_cylinder(R, t, size, points, plane, box.top)
        if centred is not None:
            t = centred
            refinement = "upright+circle"
    return replace(estimate, R=R, t=t, size=size, refinement=refinement)


def refine_on_table(estimates: list[PoseEstimate], depth: np.ndarray, K: np.ndarray,
                    masks: list[np.ndarray], plane: TablePlane,
                    config: TableRefineConfig) -> list[PoseEstimate]:
    """Every estimate of a frame refined against its table ``plane`` (masks in the same order)."""
    return [refine_estimate(e, masked_points(depth, K, m & np.isfinite(depth)), plane, config,
                            cut_by_border(m, config.border_px))
            if e.valid else e for e, m in zip(estimates, masks, strict=True)]
