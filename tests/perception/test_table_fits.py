import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.table import Footprint
from perception.table_fits import (
    cut_by_border,
    fit_circle_centre,
    flat_part_height,
    round_width,
    turn_onto,
)
from tests.perception.table_scene import TABLE, UP, in_plane_basis, table_centre


def test_turn_onto_is_the_smallest_rotation_between_two_directions():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        R = turn_onto(a, b)
        np.testing.assert_allclose(R @ a, b, atol=1e-9)
        np.testing.assert_allclose(R @ np.cross(a, b), np.cross(a, b), atol=1e-9)  # its axis
        angle = np.degrees(np.linalg.norm(Rotation.from_matrix(R).as_rotvec()))
        assert angle == pytest.approx(np.degrees(np.arccos(a @ b)), abs=1e-6)
    np.testing.assert_array_equal(turn_onto(UP, UP), np.eye(3))


def test_a_circle_of_known_radius_is_found_past_a_handle():
    rng = np.random.default_rng(1)
    angles = rng.uniform(-2.0, 2.0, 300)  # the seen side of the body
    body = 0.04 * np.stack([np.cos(angles), np.sin(angles)], axis=1) + [0.01, -0.005]
    handle = rng.normal([0.07, -0.005], 0.004, (40, 2))  # beyond 1.25 radii: left out
    centre = fit_circle_centre(np.concatenate([body, handle]), np.zeros(2), 0.04)
    np.testing.assert_allclose(centre, [0.01, -0.005], atol=1e-4)
    assert fit_circle_centre(body[:5], np.zeros(2), 0.04) is None  # too few to fit


def test_a_mask_is_cut_when_it_reaches_the_image_edge():
    mask = np.zeros((48, 64), bool)
    mask[10:20, 10:20] = True
    assert not cut_by_border(mask, 2)
    mask[10:20, 62] = True
    assert cut_by_border(mask, 2) and not cut_by_border(mask[:, :62], 1)


def test_a_laptops_flat_part_is_the_top_of_its_lowest_half():
    rng = np.random.default_rng(2)
    u, w = in_plane_basis(UP)
    centre = table_centre()
    flat = centre + rng.uniform(-0.1, 0.1, (500, 1)) * u + 0.016 * UP  # a base's top
    lid = centre + rng.uniform(-0.1, 0.1, (500, 1)) * u + 0.1 * w + \
        rng.uniform(0.02, 0.2, (500, 1)) * UP
    assert flat_part_height(np.concatenate([flat, lid]), TABLE) == pytest.approx(0.016, abs=1e-6)
    below = centre - 0.01 * UP
    assert flat_part_height(np.array([below]), TABLE) == np.inf  # nothing above the table


def test_a_round_width_is_never_shorter_than_its_footprint():
    box = Footprint(centre=np.zeros(3), axes=np.eye(3)[:2], extents=np.array([0.12, 0.08]),
                    top=0.05)
    assert round_width(np.array([0.10, 0.05, 0.10]), box) == pytest.approx(0.12)
    assert round_width(np.array([0.15, 0.05, 0.14]), box) == pytest.approx(0.14)
