"""Laptop: a box like a camera, whose base may hide behind its lid; one turned over onto its
lid's back shows the same L from above as one on its base, and is told by its flat part (a
base is 12-20 mm thick, a lid 6-10 mm)."""

from perception.table.categories import TableRules, snap_box
from perception.table.fits import extend_hidden_sides, flat_part_height


def on_its_base(*, points, plane, config, **_) -> bool:
    """Whether its flat part lies high enough above the table to be a base, not a lid."""
    return flat_part_height(points, plane) >= config.turned_laptop_m


def snap_box_with_hidden_base(R, t, size, points, plane, box, estimate, config):
    """`snap_box`, the box grown toward the network's extent where the rectangle is much
    shorter (a base behind the lid, seen from behind)."""
    snapped = snap_box(R, t, size, points, plane, box, estimate, config)
    if snapped is None:
        return None
    R, t, size, refinement = snapped
    t, size = extend_hidden_sides(R, t, size, estimate.t, estimate.size,
                                  config.hidden_side_ratio)
    return R, t, size, refinement


RULES = TableRules("laptop", stands=on_its_base, snap=snap_box_with_hidden_base)
