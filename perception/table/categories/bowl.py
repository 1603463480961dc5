"""Bowl: open at the top (upright or upside down read from its points); one called upright
that rises too high for a bowl, or shows a sliver of its rim for a top, leans on another."""

from perception.table.categories import TableRules
from perception.table.fits import round_width, top_roundness


def stands_level(*, points, plane, box, size, upside_down, cut, config, **_) -> bool:
    """Not leaning: its points rise no higher than a level bowl's would (``wide_height_ratio``
    of its width), and where higher than ``sliver_height_ratio`` its top is a rim's ring,
    not a sliver (not tested where the image's edge cuts the rim). Upside down: not tested."""
    if upside_down:
        return True
    height = box.top / round_width(size, box)
    return not (height > config.wide_height_ratio or (
        not cut and height > config.sliver_height_ratio
        and top_roundness(points, plane) < config.level_top_ratio))


RULES = TableRules("bowl", open_top=True, stands=stands_level)
