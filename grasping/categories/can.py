"""Can: top-down across the body, preferred; a side grasp. Both hold upside down."""

from grasping.categories import CategoryGrasps
from grasping.grasps import side_grasps, top_grasps


def can_grasps(size, points, table_up):
    sx, sy = float(size[0]), float(size[1])
    return top_grasps(sy / 2 - min(0.02, 0.25 * sy), sx, 1.0) + side_grasps(0.0, sx, 0.8)


GRASPS = CategoryGrasps("can", can_grasps, turned_over=(0, ("top", "side")))
