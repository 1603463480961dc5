import numpy as np
import pytest

from perception.metrics.nocs import (
    accuracies,
    box_iou,
    evaluate_object,
    legacy_nocs_iou,
    oriented_iou,
    rotation_error_deg,
    summarise,
)


def rot_y(deg):
    a = np.deg2rad(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def rot_z(deg):
    a = np.deg2rad(deg)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


SIZE = np.array([0.08, 0.2, 0.08])
T = np.array([0.1, 0.0, 0.7])


def test_bottle_rotated_about_its_axis_scores_zero_degrees():
    r = evaluate_object("bottle", (rot_y(73), T, SIZE), (np.eye(3), T, SIZE))
    assert r.rotation_deg == pytest.approx(0.0, abs=1e-6)
    # IoU takes the best of rotations in 10 deg steps about y: 70 deg maps exactly.
    r = evaluate_object("bottle", (rot_y(70), T, SIZE), (np.eye(3), T, SIZE))
    assert r.iou == pytest.approx(1.0, abs=1e-6)


def test_mug_symmetry_depends_on_handle_visibility():
    size = np.array([0.12, 0.1, 0.09])
    pred, gt = (rot_y(90), T, size), (np.eye(3), T, size)
    hidden = evaluate_object("mug", pred, gt, handle_visible=False)
    visible = evaluate_object("mug", pred, gt, handle_visible=True)
    assert hidden.rotation_deg == pytest.approx(0.0, abs=1e-6)
    assert visible.rotation_deg == pytest.approx(90.0)


def test_camera_is_never_symmetric():
    assert rotation_error_deg(rot_y(30), np.eye(3), symmetric=False) == pytest.approx(30.0)


def test_exact_iou_of_hand_worked_boxes():
    unit = np.ones(3)
    assert oriented_iou(np.eye(3), np.zeros(3), unit, np.eye(3), np.zeros(3), unit) == \
        pytest.approx(1.0)
    # Shifted by half a side: overlap 0.5, union 1.5.
    assert oriented_iou(np.eye(3), np.zeros(3), unit, np.eye(3), [0.5, 0, 0], unit) == \
        pytest.approx(1 / 3)
    # A unit cube turned 45 deg about z inside itself: overlap is the octagon prism.
    octagon = 2 * (np.sqrt(2) - 1)  # area of a unit square intersected with its 45 deg turn
    expected = octagon / (2 - octagon)
    assert oriented_iou(rot_z(45), np.zeros(3), unit, np.eye(3), np.zeros(3), unit) == \
        pytest.approx(expected, rel=1e-6)
    assert oriented_iou(np.eye(3), np.zeros(3), unit, np.eye(3), [2, 0, 0], unit) == 0.0


def test_legacy_and_corrected_iou_differ_on_a_known_pair():
    size = np.array([0.3, 0.05, 0.2])
    pred, gt = (np.eye(3), T + [0, 0.02, 0], size), (np.eye(3), T, size)
    corrected = oriented_iou(*pred, *gt)
    legacy = legacy_nocs_iou(*pred, *gt)
    assert corrected == pytest.approx(3 / 7)  # y overlap 0.03 of 0.05, union 0.07
    # The axis=0 bounds mix the coordinates of each corner: the 5 cm box's
    # height barely enters, and a 2 cm shift of it looks small.
    assert legacy > 0.8


def test_symmetric_iou_takes_the_best_rotation():
    size = np.array([0.1, 0.2, 0.05])  # not round: turning it about y matters
    pred, gt = (rot_y(90), T, size), (np.eye(3), T, size)
    assert box_iou(pred, gt, symmetric=False) < 0.6
    assert box_iou(pred, gt, symmetric=True) == pytest.approx(1.0, abs=1e-6)


def test_accuracies_and_summary():
    gt = (np.eye(3), T, SIZE)
    good = evaluate_object("camera", gt, gt)
    bad = evaluate_object("camera", (rot_y(20), T + [0.03, 0, 0], SIZE), gt)
    acc = accuracies([good, bad])
    assert acc["5deg2cm"] == 50.0 and acc["10deg5cm"] == 50.0 and acc["iou25"] == 100.0
    summary = summarise([good, bad, evaluate_object("can", gt, gt)])
    assert summary["n_objects"] == 3
    assert summary["mean"]["5deg2cm"] == pytest.approx(75.0)  # mean of camera 50, can 100
    assert set(summary["per_category"]) == {"camera", "can"}
