import numpy as np
import pytest

from grasping.belief import ObjectBelief
from grasping.grasps import tcp_pose
from grasping.hand import FINGER_HALF, boxes_overlap, hand_boxes, hits, lowest_z, observed_width
from tests.grasping.shapes import cylinder_points, upright


def test_boxes_overlap_is_the_separating_axis_test():
    eye, half = np.eye(3), np.full(3, 0.05)
    assert boxes_overlap(np.zeros(3), eye, half, np.array([0.09, 0, 0]), eye, half)
    assert not boxes_overlap(np.zeros(3), eye, half, np.array([0.11, 0, 0]), eye, half)
    # Turned 45 deg about z, a cube's corner reaches 0.05 * sqrt(2) = 7.1 cm along x.
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    turned = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert boxes_overlap(np.zeros(3), eye, half, np.array([0.115, 0, 0]), turned, half)
    assert not boxes_overlap(np.zeros(3), eye, half, np.array([0.125, 0, 0]), turned, half)


def test_the_fingers_stand_at_the_opening_and_the_palm_behind_the_tcp():
    down = tcp_pose([0.5, 0.0, 0.1], [0, 0, -1], [0, 1, 0])
    palm, left, right = hand_boxes(down, opening=0.06)
    assert palm[0][2] > 0.1 and lowest_z(palm) > 0.1  # wholly behind the TCP
    gap = abs(left[0][1] - right[0][1]) - 2 * FINGER_HALF[1]
    assert gap == pytest.approx(0.06)
    # The fingertips reach 1.2 cm beyond the TCP, which sits between the pads.
    assert lowest_z(left) == pytest.approx(0.1 - (FINGER_HALF[2] - 0.017))


def test_a_box_hits_an_object_by_its_points_where_seen_else_by_its_box():
    finger = (np.array([0.5, 0.05, 0.05]), np.eye(3), FINGER_HALF)
    size = np.array([0.06, 0.10, 0.06])
    can = cylinder_points([0.5, 0.0, 0.0], 0.03, 0.10)  # its side reaches y = 0.03
    seen = ObjectBelief(0, "can", upright(0.5, 0.0, 0, 0.05), size, can)
    assert not hits(finger, seen, 0.0)  # the finger's near face at y = 0.044
    assert hits(finger, seen, 0.015)
    # A box 12 cm wide, with no points: the box decides.
    wide = ObjectBelief(1, "can", upright(0.5, 0.0, 0, 0.05), np.array([0.12, 0.10, 0.12]))
    assert hits(finger, wide, 0.0)


def test_observed_width_is_the_opening_the_points_need():
    points = cylinder_points([0.5, 0.0, 0.0], 0.027, 0.12)
    top = tcp_pose([0.5, 0.0, 0.10], [0, 0, -1], [0, 1, 0])
    assert observed_width(top, points) == pytest.approx(0.054, abs=2e-3)
    # 1.5 cm off-centre along the closing axis: one finger must open 1.5 cm further.
    off = tcp_pose([0.5, 0.015, 0.10], [0, 0, -1], [0, 1, 0])
    assert observed_width(off, points) == pytest.approx(0.084, abs=3e-3)
    # ... across it, the sweep sees a slightly narrower chord.
    across = tcp_pose([0.515, 0.0, 0.10], [0, 0, -1], [0, 1, 0])
    assert observed_width(across, points) < 0.054
    assert observed_width(top, points[:5]) is None  # too few points to tell
