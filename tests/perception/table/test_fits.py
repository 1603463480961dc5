import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.table.fits import (
    cut_by_border,
    fit_circle_centre,
    flat_part_height,
    lying_body,
    lying_handle,
    open_end,
    rolled_to,
    round_width,
    top_strip_axis,
    turn_onto,
)
from perception.table.plane import Footprint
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


def lying_cylinder_points(rng, axis_point, axis, radius, length, n=2000):
    """The upper half of a cylinder's side lying on the table, as a camera above sees it."""
    across = np.cross(UP, axis)
    phi = rng.uniform(0, np.pi, n)
    along = rng.uniform(-length / 2, length / 2, (n, 1))
    return (axis_point + along * axis + radius * (np.cos(phi)[:, None] * across
                                                   + np.sin(phi)[:, None] * UP))


def test_a_lying_body_is_read_off_its_ridge():
    rng = np.random.default_rng(3)
    u, w = in_plane_basis(UP)
    axis_point = table_centre() + 0.04 * UP
    points = lying_cylinder_points(rng, axis_point, u, 0.04, 0.1)
    # The network's axis 1 cm off to the side and 1 cm low, its diameter 1.6 cm short.
    centre, diameter = lying_body(points, TABLE, u, axis_point + 0.01 * w - 0.01 * UP,
                                  0.064, 0.1)
    assert diameter == pytest.approx(0.08, abs=0.002)
    assert abs((centre - axis_point) @ w) < 0.002  # moved across the axis, under the ridge
    assert (centre - axis_point) @ UP == pytest.approx(-0.01, abs=1e-9)  # not up or down


def test_a_handle_on_top_is_not_taken_for_the_body():
    rng = np.random.default_rng(4)
    u, w = in_plane_basis(UP)
    axis_point = table_centre() + 0.035 * UP
    body = lying_cylinder_points(rng, axis_point, u, 0.035, 0.1)
    # A handle standing up 2.5 cm over the body, 3 cm long along the axis.
    handle = axis_point + rng.uniform(-0.015, 0.015, (300, 1)) * u + \
        rng.uniform(0.035, 0.06, (300, 1)) * UP
    guess = axis_point + 0.01 * w
    centre, diameter = lying_body(np.concatenate([body, handle]), TABLE, u, guess, 0.07, 0.1)
    assert diameter == 0.07 and centre is guess
    assert lying_body(body[:5], TABLE, u, guess, 0.07, 0.1) == (guess, 0.07)  # too few


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_lying_mugs_handle_is_found_beside_its_body(side):
    rng = np.random.default_rng(6)
    u, w = in_plane_basis(UP)
    axis_point = table_centre() + 0.04 * UP
    body = lying_cylinder_points(rng, axis_point, u, 0.04, 0.1)
    # A handle sticking out 1.5-3 cm beside the body, level, 4 cm along the axis.
    handle = (axis_point + rng.uniform(-0.02, 0.02, (200, 1)) * u
              + side * rng.uniform(0.055, 0.07, (200, 1)) * w)
    found = lying_handle(np.concatenate([body, handle]), u, axis_point, 0.04, 0.1, 0.012)
    assert found @ (side * w) > 0.99 and abs(found @ u) < 1e-9
    assert lying_handle(body, u, axis_point, 0.04, 0.1, 0.012) is None  # hidden underneath
    # A neighbour's points beyond a handle's reach are not a handle.
    far = axis_point + side * rng.uniform(0.1, 0.12, (200, 1)) * w
    assert lying_handle(np.concatenate([body, far]), u, axis_point, 0.04, 0.1, 0.012) is None


def test_a_lying_bodys_top_runs_along_its_axis():
    rng = np.random.default_rng(7)
    u, _ = in_plane_basis(UP)
    points = lying_cylinder_points(rng, table_centre() + 0.04 * UP, u, 0.04, 0.1)
    assert abs(top_strip_axis(points, TABLE) @ u) > 0.99
    assert top_strip_axis(points[:5], TABLE) is None


@pytest.mark.parametrize("deg", [30.0, 180.0])
def test_rolled_to_turns_x_about_y_even_by_a_half_turn(deg):
    R = Rotation.from_euler("xyz", [20, 50, -10], degrees=True).as_matrix()
    target = Rotation.from_rotvec(np.radians(deg) * R[:, 1]).as_matrix() @ R[:, 0]
    out = rolled_to(R, target)
    np.testing.assert_allclose(out[:, 0], target, atol=1e-9)
    np.testing.assert_allclose(out[:, 1], R[:, 1], atol=1e-9)


def lying_mug_points(rng, axis, mouth, radius=0.04, length=0.1):
    """A mug on its side along ``axis`` (3,), its mouth at ``mouth`` (+1 or -1) along it, as
    the camera at the origin sees it: the top of its side, and the face of the end toward
    the camera, or, where that end is the mouth, its rim and the inside of its bottom."""
    centre = table_centre() + radius * UP
    side = lying_cylinder_points(rng, centre, axis, radius, length)
    toward_camera = -np.sign(centre @ axis)
    across = np.cross(UP, axis)
    phi = rng.uniform(0, 2 * np.pi, 800)
    ring = np.cos(phi)[:, None] * across + np.sin(phi)[:, None] * UP
    if mouth == toward_camera:  # the rim, and the bottom inside at the far end
        d = np.concatenate([rng.uniform(0.035, 0.04, 400), rng.uniform(0.0, 0.03, 400)])
        at = np.where(np.arange(800) < 400, toward_camera * length / 2,
                      -toward_camera * (length / 2 - 0.008))
    else:  # the base's face, a disc at the near end
        d = radius * np.sqrt(rng.uniform(0, 1, 800))
        at = np.full(800, toward_camera * length / 2)
    end = centre + at[:, None] * axis + d[:, None] * ring
    return np.concatenate([side, end]), centre


@pytest.mark.parametrize("mouth", [1.0, -1.0])
def test_a_lying_mugs_mouth_is_told_from_its_base(mouth):
    rng = np.random.default_rng(6)
    u, w = in_plane_basis(UP)  # u runs toward the camera, w square to its line of sight
    points, centre = lying_mug_points(rng, u, mouth)
    assert open_end(points, u, centre + 0.01 * u, 0.04) == mouth  # the centre a bit off
    assert open_end(points, -u, centre, 0.04) == -mouth
    side_on, centre = lying_mug_points(rng, w, mouth)
    assert open_end(side_on, w, centre, 0.04) is None  # neither end shows
