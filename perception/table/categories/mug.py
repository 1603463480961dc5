"""Mug: open at the top, may lie on its side; its box reaches out to the handle along +x.

Lying, its diameter, the axis's place across the table, which end is the mouth and which way
the handle points are read off its points (`lying_body`, `open_end`, `lying_handle`): the
network made lying mugs 1-2 cm too narrow, put one's mouth at its base, and rolls them at
random. A mug whose top is a strip as low as a lying body's is laid flat along it, whatever
the network's tilt, where its points tell which end is the mouth. Standing or upside down, it
must show a level top (its rim's ring or its base), and the handle, where its points show
it, gives the yaw. The measurements behind each rule: docs/decisions/table-refinement.md.
"""

import numpy as np

from perception.table.categories import TableRules
from perception.table.fits import (
    TURN_OVER,
    lying_body,
    lying_handle,
    open_end,
    rolled_to,
    snap_to_handle,
    top_roundness,
)


def mug_body(size: np.ndarray) -> tuple[float, np.ndarray]:
    """The body is ``size[2]`` across, its axis toward -x of the box centre by half the
    handle's reach."""
    return float(size[2]), np.array([(float(size[2]) - float(size[0])) / 2, 0.0, 0.0])


def lay_mug_flat(points, plane, R, on_axis, diameter, size, config, along_strip):
    """The lying body read off the points; None where they do not tell the mouth of a mug
    laid along its top's strip (the network's axis is not the strip's, so its end says
    nothing, and a rim pinch at the base misses)."""
    n = plane.normal
    on_axis, diameter = lying_body(points, plane, R[:, 1], on_axis, diameter, size[1])
    # One radius up: the points' inside and outside are measured from the axis.
    on_axis = on_axis + (diameter / 2 - plane.height(on_axis)) * n
    size[0] += diameter - size[2]  # the handle keeps its reach
    size[2] = diameter
    mouth = open_end(points, R[:, 1], on_axis, diameter / 2)
    if mouth is None and along_strip:
        return None
    if mouth == -1.0:
        R = R @ TURN_OVER  # its mouth at the other end, the handle kept
    handle = lying_handle(points, R[:, 1], on_axis, diameter / 2, size[1],
                          config.handle_margin_m)
    if handle is None:
        # Unseen, it is not on the side the camera (the frame's origin) looks at: level, on
        # the far side.
        across = np.cross(n, R[:, 1])
        handle = np.sign(across @ on_axis or 1.0) * across / np.linalg.norm(across)
    return rolled_to(R, handle), on_axis, diameter, size


def shows_a_level_top(*, points, plane, cut, config, **_) -> bool:
    """Its top is level (`top_roundness` at least ``level_top_ratio``), not the strip of a
    body lying on its side or leaning on another; not tested where the image's edge cuts it."""
    return cut or top_roundness(points, plane) >= config.level_top_ratio


def snap_yaw_to_handle(R, t, size, points, plane, box, estimate, config):
    """The yaw from the handle (points well outside a circle of the body's radius), where it
    lies within ``handle_deg`` of the estimated +x; a hidden handle leaves the yaw."""
    snapped = snap_to_handle(R, t, size, points, plane, box.top, config.handle_margin_m,
                             config.handle_deg)
    return (R, t, size, "upright") if snapped is None else (*snapped, size, "upright+handle")


RULES = TableRules("mug", lies=True, strip_lies=True, open_top=True, body=mug_body,
                   lay_flat=lay_mug_flat, stands=shows_a_level_top, snap=snap_yaw_to_handle)
