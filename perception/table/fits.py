"""Measurements of one object's depth points against the table it rests on.

What `perception.table.refine` decides with: the footprint's sides, circles
fitted to a can's side or a mug's body and handle, whether a vessel shows its
inside or its base, how round its top is, a laptop's flat half, and whether a
mask is cut by the image's edge. Each takes (N, 3) camera-frame points and a
`TablePlane`; none reads ground truth. Written with numpy: every fit is a few
lines on a few hundred points (Gauss-Newton on a circle of known radius, a
2x2 covariance), which no geometry library offers in this form.
"""

from __future__ import annotations

import numpy as np

from perception.metrics.nocs import box_corners
from perception.pose.preprocess import MIN_POINTS
from perception.table.plane import Footprint, TablePlane
from perception.types import PoseEstimate

TURN_OVER = np.diag([1.0, -1.0, -1.0])
"""Half a turn about the canonical x axis: upright <-> upside down, the handle kept at +x."""
MIDDLE_FRACTION = 0.4
"""The middle of a footprint: within this fraction of its half width of the centre."""
BASE_SHARE = 0.05
"""An upturned vessel's base holds at least this share of its seen points."""
MIN_PART_POINTS = 10
"""Fewer points than this on a mug's body or handle: that part is taken as unseen."""
MAX_CIRCLE_SHIFT_M = 0.03
"""A circle fit that moves a can's centre further than this has fitted something else."""


def turn_onto(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) smallest rotation that turns unit vector ``a`` onto unit vector ``b``."""
    axis = np.cross(a, b)
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        return np.eye(3)  # parallel; the upright test rules out antiparallel
    angle = np.arctan2(norm, float(a @ b))
    # Imported here: scipy.spatial costs 0.4 s, which loading a checkpoint need not pay.
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(axis / norm * angle).as_matrix()


def rolled_to(R: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(3, 3) rotation ``R`` turned about its own y axis until its x axis points along unit
    ``direction`` (3,), which lies square to that axis (either way round: the turn may be a
    half turn, which `turn_onto` cannot make)."""
    y = R[:, 1]
    roll = np.arctan2(float(y @ np.cross(R[:, 0], direction)), float(R[:, 0] @ direction))
    from scipy.spatial.transform import Rotation  # lazily, as in `turn_onto`

    return Rotation.from_rotvec(roll * y).as_matrix() @ R


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def snap_to_footprint(R: np.ndarray, box: Footprint, yaw_deg: float):
    """The rectangle side nearest the estimated x, or None when none is within ``yaw_deg``.

    Returns (R turned about the table normal onto that side, the x and z extents).
    """
    x = R[:, 0]
    candidates = [(sign * box.axes[i], i) for i in (0, 1) for sign in (1.0, -1.0)]
    side, i = min(candidates, key=lambda c: angle_deg(x, c[0]))
    if angle_deg(x, side) > yaw_deg:
        return None
    return turn_onto(x, side) @ R, (box.extents[i], box.extents[1 - i])


def extend_hidden_sides(R: np.ndarray, t: np.ndarray, size: np.ndarray, t_network: np.ndarray,
                         size_network: np.ndarray, ratio: float):
    """(t, size) of a footprint box grown along x and z to the network's extent where the
    footprint is ``ratio`` times shorter, toward the network's centre."""
    t, size = t.copy(), size.copy()
    for k in (0, 2):
        if size_network[k] > ratio * size[k]:
            axis = R[:, k]
            toward = np.sign((t_network - t) @ axis)
            t += toward * (size_network[k] - size[k]) / 2 * axis
            size[k] = size_network[k]
    return t, size


def in_table_plane(points: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 2) coordinates of ``points`` (N, 3) along an upright box's x and z, from its centre."""
    return (points - t) @ R[:, [0, 2]]


def fit_circle_centre(points: np.ndarray, centre: np.ndarray, radius: float,
                       iterations: int = 8) -> np.ndarray | None:
    """Centre (2,) of a circle of known ``radius`` through 2D ``points`` (N, 2), by Gauss-Newton
    from ``centre``; points beyond 1.25 radii (the handle) are left out of each step."""
    for _ in range(iterations):
        offset = points - centre
        dist = np.linalg.norm(offset, axis=1) + 1e-9
        body = dist < 1.25 * radius
        if body.sum() < MIN_PART_POINTS:
            return None
        jacobian = -offset[body] / dist[body, None]
        centre = centre - np.linalg.lstsq(jacobian, dist[body] - radius, rcond=None)[0]
    return centre


def centre_on_cylinder(R, t, size, points, plane: TablePlane, top: float):
    """t of an upright cylinder (top ``top`` m above the table) moved in the table plane onto the
    circle its side ``points`` lie on, or None."""
    height = plane.height(points)
    side = points[(height > 0.2 * top) & (height < 0.8 * top)]
    centre = fit_circle_centre(in_table_plane(side, R, t), np.zeros(2), size[2] / 2)
    if centre is None or np.linalg.norm(centre) > MAX_CIRCLE_SHIFT_M:
        return None
    return t + R[:, [0, 2]] @ centre


def snap_to_handle(R, t, size, points, plane: TablePlane, top: float, margin_m: float,
                   max_deg: float):
    """(R, t) of an upright mug (rim ``top`` m above the table) turned to the handle seen in
    ``points``: those more than ``margin_m`` outside its body's circle; None where there is
    no such handle within ``max_deg`` of the estimated x."""
    x, z = R[:, 0], R[:, 2]
    planar = in_table_plane(points, R, t)
    radius = size[2] / 2  # the body's diameter is the box's z extent
    body_axis = np.array([-(size[0] - size[2]) / 2, 0.0])  # the handle shifts the box to +x
    centre = fit_circle_centre(planar, body_axis, radius)
    if centre is None:
        return None
    offset = planar - centre
    height = plane.height(points)
    handle = ((np.linalg.norm(offset, axis=1) > radius + margin_m)
              & (height > 0.15 * top) & (height < 0.9 * top))
    if handle.sum() < MIN_PART_POINTS:
        return None
    direction = offset[handle].mean(axis=0)
    angle = np.arctan2(direction[1], direction[0])
    if np.degrees(abs(angle)) > max_deg:
        return None
    x_handle = np.cos(angle) * x + np.sin(angle) * z
    body = t + centre[0] * x + centre[1] * z
    return turn_onto(x, x_handle) @ R, body + (size[0] - size[2]) / 2 * x_handle


def open_side_up(points: np.ndarray, plane: TablePlane, box: Footprint, diameter: float,
                 depth: float) -> bool | None:
    """Whether an open vessel on the table shows its inside (True: upright) or its base
    (False: upside down) from above; None when the points do not settle it.

    Upright takes most of the points over the footprint's middle low (inside); upside
    down, nearly all of them high (a foot or a base) and a base's share of all the points.
    (Over an upright mug's cavity the sensor's mixed pixels between the rim and the far
    wall float at the rim's height, a few per cent of its points.) A footprint narrower
    than half the estimated ``diameter`` (a vessel mostly hidden or cut off) settles
    nothing.

    Args:
        points: (N, 3) its masked depth points; box: their footprint.
        depth: the inside lies this fraction of the height below the top.
    """
    if float(min(box.extents)) < 0.5 * diameter:
        return None
    radius = MIDDLE_FRACTION * 0.5 * float(min(box.extents))
    offset = points - box.centre
    offset -= np.outer(offset @ plane.normal, plane.normal)
    middle = plane.height(points[np.linalg.norm(offset, axis=1) < radius])
    if len(middle) < MIN_PART_POINTS:
        return None
    inside = (1.0 - depth) * box.top
    if np.median(middle) < inside:
        return True
    if np.percentile(middle, 10) > inside and len(middle) >= BASE_SHARE * len(points):
        return False
    return None


VESSEL_TOP_M = 0.005
"""A vessel's top: its points within this of the highest (98th percentile). (A mug on its
side shows a strip of its body this deep about 4 cm wide and as long as the mug is tall.)"""


def _top_spread(points: np.ndarray, plane: TablePlane
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """Eigenvalues (3,) ascending and eigenvectors (3, 3, columns) of the covariance of the
    top of ``points`` (N, 3; those within `VESSEL_TOP_M` of the highest) projected onto the
    table plane (the first eigenvalue, the normal's, is 0); None with fewer than
    `MIN_PART_POINTS` top points."""
    height = plane.height(points)
    top = points[height > np.percentile(height, 98) - VESSEL_TOP_M]
    if len(top) < MIN_PART_POINTS:
        return None
    flat = top - top.mean(axis=0)
    flat -= np.outer(flat @ plane.normal, plane.normal)
    return np.linalg.eigh(np.cov(flat.T))


def top_roundness(points: np.ndarray, plane: TablePlane) -> float:
    """How round the top of ``points`` (N, 3) looks from above: the smaller over the larger
    variance of the top's (`VESSEL_TOP_M`) footprint along its principal axes, in [0, 1].

    A level vessel's top, its rim's ring or its base, spreads in both directions on the
    table (near 1, less where part of it is hidden); the top of a mug on its side or
    leaning on another is the highest strip of its body: a sliver (near 0). 0 with fewer
    than `MIN_PART_POINTS` top points.
    """
    spread = _top_spread(points, plane)
    if spread is None:
        return 0.0
    variances = spread[0][1:]  # the normal's is 0
    return float(variances[0] / max(variances[1], 1e-12))


def top_strip_axis(points: np.ndarray, plane: TablePlane) -> np.ndarray | None:
    """(3,) unit direction, in the table plane, along which the top of ``points`` (N, 3; its
    points within `VESSEL_TOP_M` of the highest, as `top_roundness` takes them) runs longest:
    for a revolved body lying on its side, its axis (either way round). None with fewer than
    `MIN_PART_POINTS` top points."""
    spread = _top_spread(points, plane)
    return None if spread is None else spread[1][:, -1]


def off_table(estimate: PoseEstimate, points: np.ndarray, plane: TablePlane,
               margin: float) -> bool:
    """Whether the estimate and its points both say the object is ``margin`` above the table."""
    if len(points) < MIN_POINTS:
        return False
    seen_bottom = float(np.percentile(plane.height(points), 2))
    box_bottom = float(plane.height(box_corners(estimate.R, estimate.t, estimate.size)).min())
    return seen_bottom > margin and box_bottom > margin


def seen_top(points: np.ndarray, plane: TablePlane) -> float:
    """Height (m) of the top of ``points`` (N, 3, at least one) above the table: their 98th
    percentile, above the depth noise's outliers."""
    return float(np.percentile(plane.height(points), 98))


def low_enough_to_lie(points: np.ndarray, plane: TablePlane, diameter: float,
                       margin: float) -> bool:
    """Whether the seen points stay below what a cylinder of ``diameter`` lying on the table
    reaches (times 1 + ``margin``); a bottle leaning on another rises above it. Too few
    points to tell: True."""
    if len(points) < MIN_POINTS:
        return True
    return seen_top(points, plane) <= (1.0 + margin) * diameter


BODY_RIDGE_SHARE = 0.5
"""A lying mug's ridge (its top's points, `VESSEL_TOP_M`) runs along this share of its length
or more where it is the body's: a handle standing up tops it over a few centimetres."""


def lying_body(points: np.ndarray, plane: TablePlane, axis: np.ndarray, centre: np.ndarray,
               diameter: float, length: float) -> tuple[np.ndarray, float]:
    """(centre (3,), diameter) of a revolved body lying on the table along ``axis`` (3,),
    in the table plane, read off its seen ridge: a cylinder on its side rises its diameter
    above the table, with its ridge over its axis. ``centre`` (3,) is a point of the axis,
    moved across it to under the ridge. Where the ridge is not the body's (shorter than
    `BODY_RIDGE_SHARE` of ``length``: a mug's handle standing up), or too few points show,
    ``centre`` and ``diameter`` are returned as given.
    """
    if len(points) < MIN_POINTS:
        return centre, diameter
    height = plane.height(points)
    ridge = points[height > np.percentile(height, 98) - VESSEL_TOP_M]
    along = (ridge - centre) @ axis
    if len(ridge) < MIN_PART_POINTS or np.ptp(along) < BODY_RIDGE_SHARE * length:
        return centre, diameter
    across = np.cross(plane.normal, axis)
    across /= np.linalg.norm(across)
    return (centre + float(np.median((ridge - centre) @ across)) * across,
            float(np.percentile(height, 98)))


HANDLE_REACH_M = 0.045
"""A mug's handle reaches at most this far outside its body (`lying_handle`)."""


def lying_handle(points: np.ndarray, axis: np.ndarray, centre: np.ndarray, radius: float,
                 length: float, margin_m: float) -> np.ndarray | None:
    """(3,) unit direction, square to ``axis`` (3,), from the axis of a mug lying on its side
    (through ``centre`` (3,), its body ``radius`` and ``length``) to its handle: the mean
    of its ``points`` (N, 3) that lie more than ``margin_m`` (and less than
    `HANDLE_REACH_M`) outside the body, along its middle 90 %; None where fewer than
    `MIN_PART_POINTS` do (the handle underneath or hidden)."""
    rel = points - centre
    along = rel @ axis
    radial = rel - np.outer(along, axis)
    distance = np.linalg.norm(radial, axis=1)
    handle = ((distance > radius + margin_m) & (distance < radius + HANDLE_REACH_M)
              & (np.abs(along) < 0.45 * length))
    if handle.sum() < MIN_PART_POINTS:
        return None
    direction = radial[handle].mean(axis=0)
    return direction / max(float(np.linalg.norm(direction)), 1e-12)


INSIDE_SHARE = 0.6
"""A lying vessel's points nearer its axis than this share of its radius lie inside its
side: its base's face, or its inside seen through its mouth (`open_end`)."""
END_ON_COS = 0.2
"""A lying vessel's axis within asin(this) of square to the line of sight shows neither end."""
END_SHARE = 0.75
"""`open_end` decides where at least this share of the inside points lie on one side."""


def open_end(points: np.ndarray, axis: np.ndarray, centre: np.ndarray, radius: float
             ) -> float | None:
    """Which way along ``axis`` (3,) from ``centre`` (3,) the mouth of a vessel lying on its
    side opens, +1 or -1, read off its camera-frame ``points`` (N, 3); None where they do
    not tell.

    Of the end toward the camera, the camera sees the face: the base's face is a disc at
    that end, inside the side's radius; a mouth shows none, but through it the inside of the
    far end, the vessel's bottom. So the points inside the radius (`INSIDE_SHARE`) lie on the
    camera's half where the base faces it, on the far half where the mouth does. The
    network, which sees a vessel on its side far less often than standing, puts its mouth at
    the base about as often as not.
    """
    sight = centre / np.linalg.norm(centre)  # the camera is the frame's origin
    toward_camera = -float(np.sign(sight @ axis))
    if abs(float(sight @ axis)) < END_ON_COS:
        return None
    rel = points - centre
    along = rel @ axis
    radial = np.linalg.norm(rel - np.outer(along, axis), axis=1)
    inside = along[radial < INSIDE_SHARE * radius]
    if len(inside) < MIN_PART_POINTS:
        return None
    near = float(np.mean(np.sign(inside) == toward_camera))
    if near >= END_SHARE:
        return -toward_camera  # the base's face: the mouth is the far end
    if near <= 1.0 - END_SHARE:
        return toward_camera
    return None


FLAT_PART_M = 0.03
"""A laptop's flat part: its points within this of its lowest (a standing lid or base
rises above it)."""


def flat_part_height(points: np.ndarray, plane: TablePlane) -> float:
    """Median height (m) above the table of the flat part of a laptop's (N, 3) ``points``:
    the top of whichever half, base or lid, lies on the table; inf without points above it."""
    height = plane.height(points)
    height = height[height > 0.0]  # mixed pixels on the table or beyond it are not the laptop's
    if len(height) == 0:
        return float("inf")
    return float(np.median(height[height <= np.percentile(height, 1) + FLAT_PART_M]))


def cut_by_border(mask: np.ndarray, border_px: int) -> bool:
    """Whether (H, W) ``mask`` reaches within ``border_px`` pixels of the image's edge."""
    b = max(1, border_px)
    return bool(mask[:b].any() or mask[-b:].any() or mask[:, :b].any() or mask[:, -b:].any())


def round_width(size: np.ndarray, box: Footprint) -> float:
    """A round object's width (m): the network's, or its footprint's longer side where that
    is longer (the network often makes a bowl too narrow; a footprint is cut short where the
    object is hidden, never made longer)."""
    return max(float(min(size[0], size[2])), float(max(box.extents)))
