"""What the table refinement knows of each category, one module per category.

    rules_of("mug").lies      # a mug may lie on its side, and is laid flat when it does

Every module of this package holds one category's `TableRules` as ``RULES``:
whether it may lie on its side and how its body is read then, whether it is
open at the top, what must hold for it to stand as the network called it, and
how an upright one is sharpened against its points. The refinement itself
(`perception.table.refine`) names no category. A seventh category adds one
module here.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from scenes.registry import each_module


def plain_body(size: np.ndarray) -> tuple[float, np.ndarray]:
    """A revolved body filling its box: diameter ``size[0]``, its axis through the centre."""
    return float(size[0]), np.zeros(3)


def always_stands(**_) -> bool:
    return True


@dataclass(frozen=True)
class TableRules:
    """The table refinement's knowledge of one category."""

    category: str
    lies: bool = False
    """May lie on its side: laid flat where its axis is near level and its seen top low."""
    strip_lies: bool = False
    """Also laid flat along its top's strip whatever the network's tilt, where that strip is
    as low as a lying body's (`perception.table.fits.top_strip_axis`)."""
    open_top: bool = False
    """Open at the top: upright or upside down is read from the points."""
    body: Callable[[np.ndarray], tuple[float, np.ndarray]] = plain_body
    """``size -> (diameter, canonical offset from the box centre to the body's axis)``."""
    lay_flat: Callable | None = None
    """Reads a lying body off its points: ``(points, plane, R, on_axis, diameter, size,
    config, along_strip) -> (R, on_axis, diameter, size)``, or None to leave the estimate."""
    stands: Callable[..., bool] = always_stands
    """Whether the points let an estimate called upright (or upside down) stand so (keyword
    arguments: estimate, points, plane, box, size, upside_down, cut, config)."""
    snap: Callable | None = None
    """Sharpens a levelled upright estimate: ``(R, t, size, points, plane, box, estimate,
    config) -> (R, t, size, refinement)``, or None to leave the network's estimate."""


@functools.cache
def _registry() -> dict:
    return {spec.category: spec for spec in each_module(__name__, "RULES")}


def rules_of(category: str) -> TableRules:
    """The rules of ``category`` (a category no module describes gets none: plain rules)."""
    return _registry().get(category) or TableRules(category)


def shows_its_height(*, estimate, box, cut, config, **_) -> bool:
    """Whether an estimate called upright stands about as tall as the network says: its seen
    height (its points' top above the table) times ``seen_height_ratio`` reaches the
    network's (a bottle lying in a pile that the network calls upright shows a third of its
    height). Not tested where the image's edge cuts it."""
    return cut or box.top * config.seen_height_ratio >= estimate.size[1]


def snap_box(R, t, size, points, plane, box, estimate, config):
    """A box's yaw, in-plane centre and x and z extents from its points' footprint rectangle,
    where one of its sides lies within ``yaw_deg`` of the estimated canonical x (the network
    chooses which side: the lens side, the hinge); None where none does (the box is not where
    the network put it)."""
    from perception.table.fits import snap_to_footprint

    snapped = snap_to_footprint(R, box, config.yaw_deg)
    if snapped is None:
        return None
    R, (size[0], size[2]) = snapped
    return R, box.centre + size[1] / 2 * plane.normal, size, "upright+footprint"
