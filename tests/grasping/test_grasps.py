"""Canonical grasps: the laptop's lid grasps found from its observed points; the mug's rim
pinches approached across the rim."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from grasping.categories import canonical_grasps
from grasping.categories.laptop import laptop_grasps
from grasping.categories.mug import RIM_ACROSS_DEG
from grasping.grasps import RIM_DEPTH_M

SIZE = np.array([0.32, 0.22, 0.24])


def _laptop_points(lid_angle_deg: float, heading_error_deg: float, seed: int = 0):
    """Points of a base slab and an open lid (hinge along x at the base's back edge),
    in a canonical frame turned by ``heading_error_deg`` about y (a wrong estimate).
    Returns the points and, in the same frame, the lid's top-edge centre and normal."""
    rng = np.random.default_rng(seed)
    sx, sy, sz = SIZE
    base = np.column_stack([rng.uniform(-sx / 2, sx / 2, 800), np.full(800, -sy / 2 + 0.01),
                            rng.uniform(-sz / 2, sz / 2, 800)])
    tilt = np.deg2rad(lid_angle_deg - 90.0)  # 90 deg: upright; more leans back (-z)
    up = np.array([0.0, np.cos(tilt), -np.sin(tilt)])
    hinge = np.array([0.0, -sy / 2 + 0.02, -sz / 2 + 0.01])
    u, x = rng.uniform(0.0, 0.2, 1500), rng.uniform(-sx / 2, sx / 2, 1500)
    lid = hinge + u[:, None] * up + x[:, None] * np.array([1.0, 0.0, 0.0])
    turn = Rotation.from_euler("y", heading_error_deg, degrees=True).as_matrix()
    points = np.vstack([base, lid]) @ turn  # = turn.T applied to each point
    edge = (hinge + 0.2 * up) @ turn
    normal = np.cross([1.0, 0.0, 0.0], up) @ turn
    return points, edge, normal, up @ turn


def test_the_lid_grasp_closes_across_the_lid_at_its_top_edge_despite_a_heading_error():
    for angle, error in ((95.0, 0.0), (120.0, 25.0), (110.0, -40.0)):
        points, edge, normal, up = _laptop_points(angle, error)
        grasps = laptop_grasps(SIZE, points)
        assert [g.name for g in grasps] == ["lid"] * 3 + ["lid_side"] * 2
        for side in grasps[3:]:  # across the hinge, closing across the lid
            assert abs(side.T_obj_tcp[:3, 1] @ normal) > np.cos(np.deg2rad(3))
            assert abs(side.T_obj_tcp[:3, 2] @ up) < np.sin(np.deg2rad(3))
        middle = grasps[0].T_obj_tcp
        closing, approach = middle[:3, 1], middle[:3, 2]
        assert abs(closing @ normal) > np.cos(np.deg2rad(3)), (angle, error)
        assert approach @ up < -np.cos(np.deg2rad(3)), (angle, error)
        # The fingertip centre sits RIM_DEPTH_M below the edge, near the lid's middle.
        expected = edge - RIM_DEPTH_M * up
        assert np.linalg.norm(middle[:3, 3] - expected) < 0.01, (angle, error)


def test_a_closed_laptop_or_a_cloud_without_a_lid_has_no_lid_grasp():
    points, *_ = _laptop_points(100.0, 0.0)
    assert laptop_grasps(np.array([0.32, 0.03, 0.24]), points) == []
    base_only = points[points[:, 1] < -SIZE[1] / 2 + 0.02]
    assert laptop_grasps(SIZE, base_only) == []
    assert laptop_grasps(SIZE, None) == []


def test_a_laptop_turned_over_onto_its_lid_has_no_lid_grasp():
    points, *_ = _laptop_points(110.0, 0.0)
    assert laptop_grasps(SIZE, points, np.array([0.0, 1.0, 0.0]))
    turned_over = np.array([0.0, -0.6, 0.8])  # the canonical y axis 127 deg from the table's up
    assert laptop_grasps(SIZE, points, turned_over) == []


def test_a_mug_lying_on_its_side_gets_rim_pinches_from_above():
    size = np.array([0.115, 0.10, 0.08])
    assert "rim_across" not in {g.name for g in canonical_grasps("mug", size)}  # standing
    # On its side, the handle (+x) up, the axis (y) along the world x.
    lying = np.column_stack([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    grasps = canonical_grasps("mug", size, table_up=lying.T @ [0.0, 0.0, 1.0])
    rims = [g for g in grasps if g.name == "rim"]
    across = [g for g in grasps if g.name == "rim_across"]
    assert len(across) == len(rims) * len(RIM_ACROSS_DEG)
    for rim, turned in zip([r for r in rims for _ in RIM_ACROSS_DEG], across, strict=True):
        # The same pinch of the wall: the TCP and the closing axis kept, the approach turned.
        assert np.allclose(turned.T_obj_tcp[:3, 3], rim.T_obj_tcp[:3, 3])
        assert np.allclose(turned.T_obj_tcp[:3, 1], rim.T_obj_tcp[:3, 1])
        turn = np.degrees(np.arccos(np.clip(turned.T_obj_tcp[:3, 2] @ rim.T_obj_tcp[:3, 2],
                                            -1, 1)))
        assert min(abs(turn - abs(d)) for d in RIM_ACROSS_DEG) < 1e-6
        assert turned.prior < min(g.prior for g in grasps if g.name != "rim_across")
    # The rim's own pinches come in level; those turned across the rim come from above at
    # 45 deg, none straight down onto the wall (those never held in piles).
    assert all(abs((lying @ g.T_obj_tcp[:3, 2])[2]) < 0.01 for g in rims)
    downward = [(lying @ g.T_obj_tcp[:3, 2])[2] for g in across]
    assert min(downward) == pytest.approx(-np.sin(np.radians(45.0)), abs=0.01)
    assert min(downward) > -np.cos(np.radians(40.0))


def test_a_lying_mugs_rim_is_pinched_where_it_is_level():
    size = np.array([0.115, 0.10, 0.08])
    # On its side, the axis (y) along the world x, the handle (+x) 30 deg below level.
    lying = np.array([[0.0, 1.0, 0.0], [0.866, 0.0, -0.5], [-0.5, 0.0, -0.866]])
    grasps = canonical_grasps("mug", size, table_up=lying.T @ [0.0, 0.0, 1.0])
    rims = [lying @ g.T_obj_tcp[:3, :3] for g in grasps if g.name == "rim"]
    level = [R for R in rims if abs(R[2, 1]) < 1e-6 and abs(R[2, 2]) < 1e-6]
    # The level point beside the handle is left out (30 deg from it), the other one kept:
    # approached along the axis, closing across the wall level with the table.
    assert len(level) == 1 and len(rims) == 10
    assert abs(level[0][0, 2]) == pytest.approx(1.0)
