import numpy as np
import pytest

from perception.table.plane import NoTablePlane, fit_table_plane, footprint
from tests.perception.table_scene import (
    TABLE,
    UP,
    box_surface_points,
    in_plane_basis,
    resting_box,
    table_centre,
)


def test_fit_table_plane_ignores_objects_and_faces_the_camera():
    rng = np.random.default_rng(0)
    u, w = in_plane_basis(UP)
    grid = rng.uniform(-0.4, 0.4, (4000, 2))
    table = table_centre() + grid[:, :1] * u + grid[:, 1:] * w
    table += rng.normal(0, 0.001, table.shape)  # 1 mm depth noise
    clutter = table_centre() + rng.uniform(-0.1, 0.1, (800, 3)) + 0.05 * UP  # off-plane points
    plane = fit_table_plane(np.concatenate([table, clutter]), rng)
    assert np.degrees(np.arccos(plane.normal @ UP)) < 0.5
    assert plane.offset == pytest.approx(0.6, abs=0.002)
    assert plane.height(np.zeros(3)) > 0  # the camera is above the table


def test_fit_table_plane_needs_enough_points():
    with pytest.raises(NoTablePlane, match="only 10 background depth points"):
        fit_table_plane(np.zeros((10, 3)), np.random.default_rng(0))


def test_footprint_of_a_resting_box():
    rng = np.random.default_rng(1)
    size = np.array([0.14, 0.09, 0.06])
    R, t = resting_box(30, size, table_centre())
    box = footprint(box_surface_points(R, t, size, rng), TABLE)
    long_side = int(box.extents[1] > box.extents[0])
    assert abs(box.axes[long_side] @ R[:, 0]) == pytest.approx(1, abs=1e-4)
    assert np.sort(box.extents) == pytest.approx([0.06, 0.14], abs=1e-3)
    assert box.top == pytest.approx(0.09, abs=1e-3)
    np.testing.assert_allclose(box.centre, table_centre(), atol=1e-3)
    assert TABLE.height(box.centre) == pytest.approx(0, abs=1e-9)
