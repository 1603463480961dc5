"""The table top and the pick region (sim/table.py)."""

import numpy as np

from sim.table import REACH_X, REACH_Y, in_reach, over_table
from sim.world import WorldConfig


def test_points_over_the_table_are_told_from_points_beyond_its_edges():
    config = WorldConfig(table_half_extents=(0.5, 0.4, 0.02), table_center_x=0.3)
    xy = np.array([[0.3, 0.0], [0.79, 0.0], [0.81, 0.0], [0.3, -0.39], [0.3, 0.41],
                   [-0.21, 0.0]])
    assert over_table(config, xy).tolist() == [True, True, False, True, False, False]
    # Kept 2 cm inside the edges, the point 1 cm from one is refused.
    assert over_table(config, xy, margin=0.02).tolist() == [True] + [False] * 5
    assert over_table(config, np.array([0.3, 0.0, -5.0])) is True  # z is ignored


def test_the_pick_region_is_the_arms_reach_from_above():
    assert in_reach((np.mean(REACH_X), 0.0)) and in_reach((REACH_X[0], REACH_Y))
    assert not in_reach((REACH_X[1] + 0.01, 0.0))
    assert not in_reach((REACH_X[0] - 0.01, 0.0))
    assert not in_reach((0.5, -REACH_Y - 0.01, 0.1))
