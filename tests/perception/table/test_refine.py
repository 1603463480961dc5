from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.metrics.nocs import box_corners, rotation_error_deg
from perception.table.fits import top_roundness
from perception.table.refine import TableRefineConfig, refine_estimate
from perception.types import PoseEstimate, invalid_estimate
from tests.perception.table_scene import (
    TABLE,
    UP,
    box_surface_points,
    in_plane_basis,
    resting_box,
    table_centre,
)

CONFIG = TableRefineConfig()


def turn(axis, deg):
    return Rotation.from_rotvec(np.asarray(axis) / np.linalg.norm(axis)
                                * np.radians(deg)).as_matrix()


def camera_scene(rng):
    size = np.array([0.13, 0.08, 0.07])
    R, t = resting_box(25, size, table_centre())
    return R, t, size, box_surface_points(R, t, size, rng)


def test_an_upright_box_snaps_to_the_table_and_its_footprint():
    R, t, size, points = camera_scene(np.random.default_rng(0))
    # The network's kind of error: tilted 6 deg, yawed 9 deg, 2.5 cm off, boxes 10 % large.
    R_net = turn(UP, 9) @ turn(R[:, 0], 6) @ R
    net = PoseEstimate("camera", R_net, t + [0.01, -0.015, 0.017], size * 1.1, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert out.refinement == "upright+footprint"
    assert rotation_error_deg(out.R, R, symmetric=False) < 0.5
    assert np.linalg.norm(out.t - t) < 0.003
    np.testing.assert_allclose(out.size, size, atol=0.003)
    assert net.R is R_net and np.allclose(net.size, size * 1.1)  # the input is not changed


def test_the_network_keeps_the_side_the_footprint_cannot_tell():
    R, t, size, points = camera_scene(np.random.default_rng(1))
    flipped = turn(UP, 180 + 8) @ R  # lens the other way: the rectangle looks the same
    out = refine_estimate(PoseEstimate("camera", flipped, t, size, 1.0), points, TABLE, CONFIG)
    assert rotation_error_deg(out.R, turn(UP, 180) @ R, symmetric=False) < 0.5


def test_a_box_whose_footprint_has_no_side_near_its_yaw_is_left_alone():
    R, t, size, points = camera_scene(np.random.default_rng(2))
    far = turn(UP, 40) @ turn(R[:, 0], 6) @ R  # 40 deg from every side (they are 90 apart)
    net = PoseEstimate("camera", far, t + 0.01 * UP, size, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert out is net  # not even levelled: the scene did not confirm the pose


def test_other_categories_keep_the_network_yaw():
    R, t, size, points = camera_scene(np.random.default_rng(2))
    bottle = refine_estimate(PoseEstimate("bottle", turn(UP, 9) @ R, t, size, 1.0), points,
                             TABLE, CONFIG)
    assert bottle.refinement == "upright"
    assert rotation_error_deg(bottle.R, turn(UP, 9) @ R, symmetric=False) < 1e-3


def test_a_strongly_tilted_estimate_is_left_alone():
    R, t, size, points = camera_scene(np.random.default_rng(3))
    tilted = turn(R[:, 0], 40) @ R
    net = PoseEstimate("camera", tilted, t, size, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert out.refinement == "" and out.R is tilted and out.t is net.t


def test_a_lying_can_is_laid_flat_one_radius_above_the_table():
    size = np.array([0.07, 0.12, 0.07])
    u, w = in_plane_basis(UP)
    R = np.stack([UP, u, np.cross(UP, u)], axis=1)  # symmetry axis (y) along the table
    t = table_centre() + 0.035 * UP
    R_net = turn(np.cross(R[:, 1], UP), 12) @ R  # axis tipped 12 deg out of the table
    out = refine_estimate(PoseEstimate("can", R_net, t + 0.02 * UP + 0.01 * u, size, 1.0),
                          np.zeros((0, 3)), TABLE, CONFIG)
    assert out.refinement == "lying"
    assert rotation_error_deg(out.R, R, symmetric=True) < 0.5
    assert TABLE.height(out.t) == pytest.approx(0.035, abs=1e-6)
    # A camera (which never lies on its side) tipped so is left as the network gave it.
    camera = refine_estimate(PoseEstimate("camera", R_net, t, size, 1.0), np.zeros((0, 3)),
                             TABLE, CONFIG)
    assert camera.refinement == "" and camera.R is R_net


def test_a_lying_mug_is_laid_flat_with_its_body_on_the_table():
    # Handle toward +x; the body 8 cm across, its axis (y) along the table, the handle level.
    size = np.array([0.11, 0.1, 0.08])
    u, w = in_plane_basis(UP)
    R = np.stack([w, u, np.cross(w, u)], axis=1)
    axis_point = table_centre() + 0.04 * UP
    t = axis_point + R @ np.array([0.015, 0.0, 0.0])  # the box reaches out to the handle
    rng = np.random.default_rng(5)
    phi = rng.uniform(-1.2, np.pi, 3000)  # the camera sees down its near side
    along = rng.uniform(-0.05, 0.05, (3000, 1))
    points = axis_point + along * u + 0.04 * (np.cos(phi)[:, None] * w
                                               + np.sin(phi)[:, None] * UP)
    # The network's kind of error on one: tipped 10 deg, 1 cm aside, 1.5 cm too narrow.
    R_net = turn(np.cross(R[:, 1], UP), 10) @ R
    net = PoseEstimate("mug", R_net, t + 0.01 * R[:, 0], size - [0.015, 0, 0.015], 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert out.refinement == "lying"
    assert abs(out.R[:, 1] @ UP) < 1e-9
    assert out.size[2] == pytest.approx(0.08, abs=0.002)
    assert out.size[0] - out.size[2] == pytest.approx(0.03, abs=1e-9)  # the handle's reach
    body_axis = out.t + out.R @ np.array([(out.size[2] - out.size[0]) / 2, 0.0, 0.0])
    assert np.linalg.norm((body_axis - axis_point) - ((body_axis - axis_point) @ u) * u) < 0.003


def test_a_lying_mug_is_rolled_to_the_handle_its_points_show():
    size = np.array([0.11, 0.1, 0.08])
    u, w = in_plane_basis(UP)
    R = np.stack([w, u, np.cross(w, u)], axis=1)  # the handle toward +w, level
    axis_point = table_centre() + 0.04 * UP
    rng = np.random.default_rng(9)
    phi = rng.uniform(-1.2, np.pi, 3000)
    along = rng.uniform(-0.05, 0.05, (3000, 1))
    body = axis_point + along * u + 0.04 * (np.cos(phi)[:, None] * w
                                            + np.sin(phi)[:, None] * UP)
    handle = (axis_point + rng.uniform(-0.02, 0.02, (200, 1)) * u
              + rng.uniform(0.055, 0.068, (200, 1)) * w)
    points = np.concatenate([body, handle])
    # The network's roll about the axis is off by 90 deg (its handle points up), and its
    # centre 1.5 cm too high.
    R_net = turn(u, 90) @ R
    t = axis_point + R_net @ np.array([0.015, 0.0, 0.0]) + 0.015 * UP
    out = refine_estimate(PoseEstimate("mug", R_net, t, size, 1.0), points, TABLE, CONFIG)
    assert out.refinement == "lying" and out.R[:, 0] @ w > 0.99
    body_axis = out.t + out.R @ np.array([(out.size[2] - out.size[0]) / 2, 0.0, 0.0])
    assert np.linalg.norm((body_axis - axis_point) - ((body_axis - axis_point) @ u) * u) < 0.003


def test_a_lying_mugs_unseen_handle_is_put_level_on_its_far_side():
    # Lying across the line of sight (along w), its handle nowhere among the points: it is
    # not on the side the camera (the origin) sees, so it goes level on the far side, not up
    # where the network put it.
    size = np.array([0.11, 0.1, 0.08])
    u, w = in_plane_basis(UP)  # u runs toward the camera
    axis_point = table_centre() + 0.04 * UP
    rng = np.random.default_rng(10)
    phi = rng.uniform(0.0, np.pi, 3000)
    body = axis_point + rng.uniform(-0.05, 0.05, (3000, 1)) * w + 0.04 * (
        np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * UP)
    R_up = np.stack([UP, w, np.cross(UP, w)], axis=1)  # lying along w, the handle up
    t = axis_point + R_up @ np.array([0.015, 0.0, 0.0])
    out = refine_estimate(PoseEstimate("mug", R_up, t, size, 1.0), body, TABLE, CONFIG)
    far = axis_point - (axis_point @ w) * w - (axis_point @ UP) * UP
    assert out.refinement == "lying" and out.R[:, 0] @ (far / np.linalg.norm(far)) > 0.99


def test_a_bottle_leaning_on_another_keeps_its_tilt():
    size = np.array([0.07, 0.2, 0.07])
    u, w = in_plane_basis(UP)
    R = turn(w, 20) @ np.stack([UP, u, np.cross(UP, u)], axis=1)  # one end 7 cm up
    t = table_centre() + (0.035 + 0.1 * np.sin(np.radians(20))) * UP
    rng = np.random.default_rng(8)
    along = rng.uniform(-0.1, 0.1, 3000)
    phi = rng.uniform(0, np.pi, 3000)  # the upper half of its side, as a camera sees it
    local = np.stack([0.035 * np.cos(phi), along, 0.035 * np.sin(phi)], axis=1)
    points = local @ R.T + t
    out = refine_estimate(PoseEstimate("bottle", R, t, size, 1.0), points, TABLE, CONFIG)
    assert out.refinement == "" and out.R is R
    # Laid on the table, the same bottle is laid flat.
    flat = np.stack([UP, u, np.cross(UP, u)], axis=1)
    t_flat = table_centre() + 0.035 * UP
    lying = refine_estimate(PoseEstimate("bottle", turn(w, 12) @ flat, t_flat, size, 1.0),
                            local @ flat.T + t_flat, TABLE, CONFIG)
    assert lying.refinement == "lying"


@pytest.mark.parametrize("seen_height, snapped", [(0.07, False), (0.17, True), (0.26, True)])
def test_an_upright_estimate_must_stand_about_as_tall_as_the_network_says(seen_height, snapped):
    # A bottle the network calls upright and 20 cm tall: lying in a pile it shows 7 cm
    # above the table. 17 and 26 cm are within the network's size error.
    rng = np.random.default_rng(9)
    size = np.array([0.07, seen_height, 0.07])
    R, t = resting_box(0, size, table_centre())
    points = box_surface_points(R, t, size, rng)
    net = PoseEstimate("bottle", turn(R[:, 0], 6) @ R, t, np.array([0.07, 0.2, 0.07]), 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert (out.refinement == "upright") is snapped
    if not snapped:
        assert out is net
    else:
        assert out.size[1] == pytest.approx(seen_height, abs=0.003)


def test_invalid_estimates_pass_through():
    bad = invalid_estimate("mug", "empty mask")
    assert refine_estimate(bad, np.zeros((0, 3)), TABLE, CONFIG) is bad


def mug_scene(rng, handle=True):
    """An upright mug (body radius 4 cm, handle 2.5 cm beyond it toward +x) on the table."""
    radius, height, reach = 0.04, 0.09, 0.025
    size = np.array([2 * radius + reach, height, 2 * radius])
    R, t = resting_box(-35, size, table_centre())
    axis_x = -reach / 2  # the box centre sits between the body axis and the handle's end
    theta = rng.uniform(0, 2 * np.pi, 2000)
    body = np.stack([axis_x + radius * np.cos(theta), rng.uniform(-height / 2, height / 2, 2000),
                     radius * np.sin(theta)], axis=1)
    parts = [body]
    if handle:
        parts.append(np.stack([rng.uniform(axis_x + radius + 0.006, size[0] / 2, 300),
                               rng.uniform(-0.03, 0.03, 300), rng.uniform(-0.006, 0.006, 300)],
                              axis=1))
    return R, t, size, np.concatenate(parts) @ R.T + t


def test_an_upright_mug_turns_to_its_handle():
    R, t, size, points = mug_scene(np.random.default_rng(4))
    net = PoseEstimate("mug", turn(UP, 20) @ R, t + 0.01 * R[:, 2], size, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert out.refinement == "upright+handle"
    assert rotation_error_deg(out.R, R, symmetric=False) < 2
    assert np.linalg.norm(out.t - t) < 0.003


def test_a_hidden_handle_keeps_the_network_yaw():
    R, t, size, points = mug_scene(np.random.default_rng(5), handle=False)
    net_R = turn(UP, 20) @ R
    out = refine_estimate(PoseEstimate("mug", net_R, t, size, 1.0), points, TABLE, CONFIG)
    assert out.refinement == "upright"
    assert rotation_error_deg(out.R, net_R, symmetric=False) < 1e-3


def test_a_mug_on_its_side_taken_as_upright_is_laid_flat_along_its_top():
    rng = np.random.default_rng(8)
    radius, length = 0.039, 0.0975  # the middle of the procedural mugs' sizes
    u, v = in_plane_basis(UP)
    axial = rng.uniform(-length / 2, length / 2, 3000)
    phi = rng.uniform(0.0, np.pi, 3000)  # the upper half, which the camera sees
    centre = table_centre() + radius * UP
    points = (centre + axial[:, None] * u + radius * (np.cos(phi)[:, None] * v
                                                      + np.sin(phi)[:, None] * UP))
    size = np.array([0.11, 0.09, 0.08])
    R, t = resting_box(30, size, table_centre())
    net = PoseEstimate("mug", R, t, size, 1.0)
    assert top_roundness(points, TABLE) < CONFIG.level_top_ratio
    # Neither end shows (its axis runs across the line of sight): which end opens, nothing
    # says, so it is left as the network gave it.
    assert refine_estimate(net, points, TABLE, CONFIG) is net
    # Its base's face, a disc at the end toward the camera (at the origin), tells the mouth.
    toward = -np.sign(centre @ u)
    across = np.cross(UP, u)
    ring = rng.uniform(0, 2 * np.pi, 800)
    d = radius * np.sqrt(rng.uniform(0, 1, 800))
    base = (centre + toward * length / 2 * u
            + d[:, None] * (np.cos(ring)[:, None] * across + np.sin(ring)[:, None] * UP))
    points = np.concatenate([points, base])
    # Its top is a strip no higher than its body: it lies along the strip, whatever the
    # network's tilt, its mouth away from the camera; without that rule, the level-top test
    # leaves it alone.
    flat = refine_estimate(net, points, TABLE, CONFIG)
    assert flat.refinement == "lying" and abs(flat.R[:, 1] @ UP) < 1e-9
    assert flat.R[:, 1] @ (-toward * u) > 0.99
    assert flat.size[2] == pytest.approx(2 * radius, abs=0.003)
    # Leaning on another, the same strip rises higher than a lying body would: left alone.
    assert refine_estimate(net, points + 0.05 * UP, TABLE, CONFIG) is net
    # As high as halfway up from the network's diameter to its height (a mug standing, its
    # rim half hidden, can show such a strip): left alone.
    stretched = points + np.outer((points - table_centre()) @ UP * 0.2, UP)
    assert refine_estimate(net, stretched, TABLE, CONFIG) is net
    # Cut by the image's edge, its top may be part of a rim: the test is not made.
    assert refine_estimate(net, points, TABLE, CONFIG, cut=True).refinement != ""
    # Standing, the same mug's rim shows a ring: refined as before.
    _, _, _, standing = mug_scene(np.random.default_rng(8))
    assert top_roundness(standing, TABLE) > 2 * CONFIG.level_top_ratio


def bowl_scene(rng, upside_down: bool):
    """A bowl (radius 7 cm, 6 cm tall) on the table, as the camera sees it: from above, its
    inside and rim when upright, its outside dome when upside down."""
    radius, height = 0.07, 0.06
    size = np.array([2 * radius, height, 2 * radius])
    R, t = resting_box(10, size, table_centre())
    rho = radius * np.sqrt(rng.uniform(0, 1, 3000))
    theta = rng.uniform(0, 2 * np.pi, 3000)
    bowl_y = -height / 2 + 0.006 + (height - 0.006) * (rho / radius) ** 2  # the inside
    if upside_down:
        bowl_y = height / 2 - height * (rho / radius) ** 2  # the outside, turned over
    local = np.stack([rho * np.cos(theta), bowl_y, rho * np.sin(theta)], axis=1)
    return R, t, size, local @ R.T + t


@pytest.mark.parametrize("upside_down", [False, True])
def test_a_bowl_is_turned_the_way_its_seen_inside_or_base_says(upside_down):
    R, t, size, points = bowl_scene(np.random.default_rng(7), upside_down)
    truth = R @ np.diag([1.0, -1.0, -1.0]) if upside_down else R
    # The network's mistake: the other way up, tilted 8 deg.
    wrong = turn(R[:, 0], 8) @ (R if upside_down else R @ np.diag([1.0, -1.0, -1.0]))
    out = refine_estimate(PoseEstimate("bowl", wrong, t + 0.01 * UP, size, 1.0), points, TABLE,
                          CONFIG)
    assert out.refinement == ("upside-down" if upside_down else "upright")
    assert rotation_error_deg(out.R, truth, symmetric=True) < 1.0
    assert np.linalg.norm(out.t - t) < 0.004
    # Left alone, the points agree with the network: only the tilt is taken out.
    right = refine_estimate(PoseEstimate("bowl", turn(R[:, 0], 8) @ truth, t, size, 1.0), points,
                            TABLE, CONFIG)
    assert rotation_error_deg(right.R, truth, symmetric=True) < 1.0


@pytest.mark.parametrize("tilt_deg, levelled", [(0.0, True), (20.0, False), (40.0, False)])
def test_a_bowl_leaning_on_another_is_not_levelled(tilt_deg, levelled):
    # The bowl leans against a neighbour, its lowest edge on the table; the network calls it
    # upright, as it often does in a pile. At 40 deg its rim's high side rises 13.6 cm, more
    # than three quarters of its 14 cm width; at 20 deg 10.4 cm, more than half of it, with
    # a top that is a sliver of the rim.
    R, t, size, points = bowl_scene(np.random.default_rng(7), upside_down=False)
    lean = turn(R[:, 0], tilt_deg)
    points = (points - t) @ lean.T + t
    points = points - float(np.min(TABLE.height(box_corners(lean @ R, t, size)))) * UP
    net = PoseEstimate("bowl", R, t, size, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert (out.refinement == "upright") is levelled
    if not levelled:
        assert out is net


def test_a_level_bowl_half_hidden_by_a_neighbour_is_levelled():
    # Only a third of its rim shows, a sliver of a top; but it rises only 6 cm of 14.
    R, t, size, points = bowl_scene(np.random.default_rng(7), upside_down=False)
    local = (points - t) @ R
    seen = points[np.arctan2(local[:, 2], local[:, 0]) < -np.pi / 3]
    assert top_roundness(seen, TABLE) < CONFIG.level_top_ratio
    net = PoseEstimate("bowl", turn(R[:, 0], 8) @ R, t, size, 1.0)
    assert refine_estimate(net, seen, TABLE, CONFIG).refinement == "upright"


def test_too_few_points_to_measure_leave_an_upright_estimate_alone():
    R, t, size, points = camera_scene(np.random.default_rng(6))
    net = PoseEstimate("camera", turn(UP, 9) @ R, t, size, 1.0)
    out = refine_estimate(net, points[:5], TABLE, CONFIG)
    assert out is net


def test_a_laptop_seen_from_behind_its_lid_keeps_the_network_depth():
    rng = np.random.default_rng(7)
    size = np.array([0.32, 0.2, 0.22])
    R, t = resting_box(15, size, table_centre())
    # Only the lid, a 1.5 cm slab at the back (-z) of the box, is seen: the footprint is a strip.
    local = rng.uniform(-0.5, 0.5, (3000, 3)) * size
    local[:, 2] = rng.uniform(-0.11, -0.095, 3000)
    points = local @ R.T + t
    net = PoseEstimate("laptop", turn(UP, 7) @ R, t + 0.012 * R[:, 0], size * 0.95, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    assert out.refinement == "upright+footprint"
    assert rotation_error_deg(out.R, R, symmetric=False) < 0.5
    assert out.size[2] == pytest.approx(0.95 * size[2])  # the network's depth, not the strip's
    assert out.size[0] == pytest.approx(size[0], abs=0.003)  # the width the footprint saw
    assert np.linalg.norm(out.t - t) < 0.01
    # A camera keeps its footprint: its box is all in view.
    camera = refine_estimate(PoseEstimate("camera", net.R, net.t, net.size, 1.0), points, TABLE,
                             CONFIG)
    assert camera.size[2] == pytest.approx(0.015, abs=0.003)


def test_an_object_cut_by_the_image_edge_keeps_the_network_height_it_cannot_see():
    rng = np.random.default_rng(8)
    size = np.array([0.07, 0.2, 0.07])
    R, t = resting_box(0, size, table_centre())
    # The image's top edge cuts a bottle: only its lower 12 cm is seen.
    points = box_surface_points(R, t, size, rng)
    points = points[(points - t) @ R[:, 1] < 0.02]
    net = PoseEstimate("bottle", turn(R[:, 0], 6) @ R, t + 0.01 * UP, size * 1.04, 1.0)
    whole = refine_estimate(net, points, TABLE, CONFIG)
    cut = refine_estimate(net, points, TABLE, CONFIG, cut=True)
    # Taken as all there is, 12 seen cm of a bottle called 21 cm tall is not the upright
    # bottle it was called; taken as cut, the network's height stands and the centre sits
    # half of it above the table.
    assert whole is net
    assert cut.refinement == "upright"
    assert cut.size[1] == pytest.approx(1.04 * size[1])
    assert TABLE.height(cut.t) == pytest.approx(0.52 * size[1], abs=1e-6)
    # Where the network's box is the lower one, the seen height stands.
    short = replace(net, size=size * 0.5)
    assert refine_estimate(short, points, TABLE, CONFIG, cut=True).size[1] == pytest.approx(
        0.12, abs=0.005)


def test_an_upright_can_is_centred_on_the_circle_of_its_side():
    rng = np.random.default_rng(8)
    radius, height = 0.033, 0.12
    size = np.array([2 * radius, height, 2 * radius])
    R, t = resting_box(0, size, table_centre())
    theta = rng.uniform(0, np.pi, 2000)  # the half of the side that faces the camera
    local = np.stack([radius * np.cos(theta), rng.uniform(-height / 2, height / 2, 2000),
                      -radius * np.sin(theta)], axis=1)
    points = local @ R.T + t
    off = 0.012 * R[:, 0] - 0.008 * R[:, 2]
    out = refine_estimate(PoseEstimate("can", R, t + off, size, 1.0), points, TABLE, CONFIG)
    assert out.refinement == "upright+circle"
    assert np.linalg.norm(out.t - t) < 0.002
    bottle = refine_estimate(PoseEstimate("bottle", R, t + off, size, 1.0), points, TABLE, CONFIG)
    assert bottle.refinement == "upright"
    moved = bottle.t - (t + off)
    assert np.linalg.norm(moved - (moved @ UP) * UP) < 1e-9  # it moves along the normal only


def test_an_object_resting_on_another_is_not_pulled_down_to_the_table():
    """In a pile: the box stands 6 cm up (on something); both its seen bottom and the
    network's box say so, and the network's estimate is kept."""
    R, t, size, points = camera_scene(np.random.default_rng(4))
    lift = 0.06 * UP
    net = PoseEstimate("camera", turn(UP, 5) @ R, t + lift + 0.005, size, 1.0)
    out = refine_estimate(net, points + lift, TABLE, CONFIG)
    assert out.refinement == "" and np.array_equal(out.t, net.t)
    # A back-row object whose bottom is hidden still rests on the table: refined.
    hidden = points[TABLE.height(points) > 0.03]
    on_table = refine_estimate(PoseEstimate("camera", turn(UP, 5) @ R, t, size, 1.0), hidden,
                               TABLE, CONFIG)
    assert on_table.refinement.startswith("upright")


def open_laptop_points(rng, flat_top_m, size=np.array([0.32, 0.2, 0.22])):
    """(R, t, size, points) of an open laptop standing upright: its flat half's top
    ``flat_top_m`` above the table, the other half standing at its back edge (-z)."""
    R, t = resting_box(10, size, table_centre())
    flat = rng.uniform(-0.5, 0.5, (2000, 3)) * size
    flat[:, 1] = flat_top_m - size[1] / 2
    standing = rng.uniform(-0.5, 0.5, (2000, 3)) * size
    standing[:, 1] = rng.uniform(flat_top_m, size[1], 2000) - size[1] / 2
    standing[:, 2] = -size[2] / 2
    return R, t, size, np.concatenate([flat, standing]) @ R.T + t


@pytest.mark.parametrize("flat_top_m, turned_over", [(0.016, False), (0.008, True)])
def test_a_laptop_lying_on_its_lid_is_told_from_one_on_its_base_by_the_flat_half(
        flat_top_m, turned_over):
    # From above both show a flat half and a standing one; a base is 12-20 mm thick, a lid
    # 6-10 mm. Turned over onto its lid, its upright grasps would pinch the standing base.
    R, t, size, points = open_laptop_points(np.random.default_rng(11), flat_top_m)
    net = PoseEstimate("laptop", turn(UP, 6) @ R, t, size, 1.0)
    out = refine_estimate(net, points, TABLE, CONFIG)
    if turned_over:
        assert out.refinement == "" and out is net
    else:
        assert out.refinement.startswith("upright")
        assert rotation_error_deg(out.R, R, symmetric=False) < 1.0
