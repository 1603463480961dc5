import numpy as np
import pytest

from perception.estimation.masks import (
    PoseMaskConfig,
    depth_edges,
    eroded_core,
    masks_for_pose,
    own_surface,
    trim_masks,
)
from perception.types import Detection

# A camera looking straight down on a table 0.6 m away.
H, W = 120, 160
K = np.array([[200.0, 0, 80], [0, 200.0, 60], [0, 0, 1]])


def _table() -> np.ndarray:
    return np.full((H, W), 0.6, np.float32)


def _box(r0, r1, c0, c1) -> np.ndarray:
    mask = np.zeros((H, W), bool)
    mask[r0:r1, c0:c1] = True
    return mask


def test_the_table_leaves_both_masks_and_the_outline_only_the_pose_one():
    depth = _table()
    block = _box(40, 80, 60, 100)  # 10 cm tall
    depth[block] = 0.5
    spilled = _box(37, 83, 57, 103)  # a detection 3 px past the block, onto the table
    off_table, for_pose = trim_masks([Detection(spilled, "can", 0.9)], depth, K)
    assert (off_table[0].mask == block).all()
    # The pose mask loses the block's own 1 px rim on the depth step, nothing more.
    assert (for_pose[0].mask == _box(41, 79, 61, 99)).all()
    assert (for_pose[0].category, for_pose[0].score) == ("can", 0.9)
    assert (masks_for_pose([Detection(spilled, "can", 0.9)], depth, K)[0].mask
            == for_pose[0].mask).all()


def test_a_strip_of_a_neighbour_behind_the_outline_is_given_back():
    depth = _table()
    front, behind = _box(40, 80, 40, 80), _box(40, 80, 80, 120)
    depth[front], depth[behind] = 0.45, 0.5
    grabbed = front | _box(40, 80, 80, 83)  # 3 px of the neighbour
    mine, theirs = own_surface([grabbed, behind & ~grabbed], depth, K)
    assert not (mine & behind).any()
    assert mine[45:75, 45:75].all()
    assert theirs[45:75, 85:115].all()


def test_a_thick_piece_of_a_neighbour_is_the_neighbours_by_its_core():
    depth = _table()
    front, behind = _box(40, 80, 40, 80), _box(40, 80, 80, 120)
    depth[front], depth[behind] = 0.45, 0.5
    grabbed = front | _box(40, 80, 80, 90)  # 10 px deep: past the core's 4 px
    mine, _ = own_surface([grabbed, behind & ~grabbed], depth, K)
    assert not (mine & behind).any()
    # Alone in the frame, nothing says whose the piece is: it stays.
    (alone,) = own_surface([grabbed], depth, K)
    assert alone[45:75, 85:89].all()


def test_a_thin_part_joined_smoothly_stays_where_an_erosion_would_take_it():
    depth = _table()
    body = _box(40, 80, 40, 80)
    handle = _box(55, 58, 80, 95)  # 3 px wide, at the body's depth
    depth[body | handle] = 0.5
    (mask,) = own_surface([body | handle], depth, K)
    assert mask[56, 80:94].all()
    assert not eroded_core(body | handle, 4, 0.5)[56, 82:95].any()


def test_touching_neighbours_at_one_depth_keep_their_own_pixels():
    depth = _table()
    a, b = _box(40, 80, 40, 80), _box(40, 80, 80, 120)
    depth[a | b] = 0.5  # no depth step between them
    mine, theirs = own_surface([a, b], depth, K)
    # Each loses only its outer rim on the step to the table.
    assert (mine == _box(41, 79, 41, 80)).all() and (theirs == _box(41, 79, 80, 119)).all()


def test_a_mask_cut_by_the_image_edge_still_reaches_it():
    depth = _table()
    block = _box(40, 80, 130, W)
    depth[block] = 0.5
    (for_pose,) = masks_for_pose([Detection(block, "laptop", 0.9)], depth, K)
    assert for_pose.mask[50:70, -1].all()  # kept at the edge of the image ...
    assert not for_pose.mask[:, 130].any()  # ... trimmed at the object's own edge
    assert eroded_core(block, 4, 0.5)[50:70, -1].all()


def test_a_mask_that_would_lose_most_of_itself_falls_back_to_its_core():
    depth = _table()
    block = _box(40, 80, 40, 80)
    depth[block] = 0.5
    depth[40:80:2, 40:80] = 0.0  # every other row without a return: all edges
    (mask,) = own_surface([block], depth, K)
    assert (mask == eroded_core(block, 4, 0.5)).all()


def test_depth_edges_mark_steps_and_missing_returns_only():
    depth = _table()
    depth[40:80, 40:80] = 0.55
    depth[10, 10] = 0.0
    depth[100, 100] = np.nan
    edges = depth_edges(depth, PoseMaskConfig().depth_jump_m)
    assert edges[10, 10] and edges[100, 100]
    assert edges[40, 60] and edges[39, 60] and not edges[41, 60] and not edges[38, 60]
    depth[40:80, 40:80] = 0.61  # a 1 cm step is a surface
    assert not depth_edges(depth, 0.02)[40, 60]
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        depth_edges(depth[None], 0.02)


def test_no_detections_give_no_masks():
    assert own_surface([], _table(), K) == []
    assert trim_masks([], _table(), K) == ([], [])


@pytest.mark.parametrize("piece_depth, kept", [(0.35, False), (0.42, True)])
def test_a_part_far_from_the_main_one_is_not_the_objects(piece_depth, kept):
    depth = _table()
    body, piece = _box(40, 80, 40, 80), _box(40, 80, 80, 100)
    depth[body], depth[piece] = 0.45, piece_depth  # a step of 10 cm, or of 3 cm
    (mask,) = own_surface([body | piece], depth, K)
    assert mask[45:75, 45:75].all()
    assert mask[45:75, 85:95].all() == kept and mask[45:75, 85:95].any() == kept
