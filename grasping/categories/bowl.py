"""Bowl: rim pinches all round, tilted to close along the wall normal (wall slope ~28 deg).

Upside down its rim is on the table and its foot ring is a dome: no grasp for an 8 cm hand.
"""

import numpy as np

from grasping.categories import CategoryGrasps
from grasping.grasps import rim_grasps

WALL_SLOPE_RAD = np.deg2rad(28.0)


def bowl_grasps(size, points, table_up):
    sx, sy = float(size[0]), float(size[1])
    return rim_grasps(sx / 2, sy / 2, WALL_SLOPE_RAD, 1.0,
                      np.linspace(0, 2 * np.pi, 16, endpoint=False))


GRASPS = CategoryGrasps("bowl", bowl_grasps)
