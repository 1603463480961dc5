import numpy as np
import pytest

from scenes.footprints import canonical_footprint, placed_footprint, polygon_gap
from scenes.instance import CATEGORIES
from scenes.layout import LayoutError, PickArea, sample_layout
from scenes.registry import make_instance
from scenes.splits import INSTANCE_SEEDS, split_of_instance


def _footprints(placements):
    return [placed_footprint(canonical_footprint(make_instance(p.category, p.instance_seed),
                                                 p.lying), p.x, p.y, p.yaw) for p in placements]


def _nearest_gaps(placements):
    polygons = _footprints(placements)
    return [min(polygon_gap(a, b) for j, b in enumerate(polygons) if j != i)
            for i, a in enumerate(polygons)]


def test_six_objects_cover_all_categories_apart():
    placements = sample_layout(3, 6)
    assert sorted(p.category for p in placements) == sorted(CATEGORIES)
    assert min(_nearest_gaps(placements)) >= PickArea().gap


def test_layouts_draw_from_the_requested_split_and_categories():
    placements = sample_layout(0, 4, ("mug", "bowl"), split="val")
    assert {p.category for p in placements} <= {"mug", "bowl"}
    assert all(split_of_instance(p.instance_seed) == "val" for p in placements)
    assert sample_layout(0, 4) == sample_layout(0, 4)


def test_only_bottles_and_cans_lie_down():
    lying = [p for s in range(40) for p in sample_layout(s, 6) if p.lying]
    assert lying and {p.category for p in lying} <= {"bottle", "can"}


def test_splits_are_disjoint():
    names = list(INSTANCE_SEEDS)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ra, rb = INSTANCE_SEEDS[a], INSTANCE_SEEDS[b]
            assert ra.stop <= rb.start or rb.stop <= ra.start


@pytest.mark.parametrize("count", [0, -1, 13])
def test_impossible_counts_are_rejected(count):
    with pytest.raises(LayoutError, match="object count"):
        sample_layout(0, count)


def test_a_layout_that_cannot_be_placed_says_so():
    with pytest.raises(LayoutError, match="without overlap"):
        sample_layout(0, 5, ("laptop",))


@pytest.mark.parametrize("n", [5, 10])
def test_packed_objects_stand_upright_within_about_a_centimetre_of_a_neighbour(n):
    gaps = []
    for seed in range(8):
        placements = sample_layout(seed, n, layout="packed")
        assert placements == sample_layout(seed, n, layout="packed")  # the seed reproduces it
        assert not any(p.lying or p.dropped for p in placements)
        gaps += _nearest_gaps(placements)
    gaps = np.array(gaps)
    assert gaps.min() >= 0.0029  # never touching
    assert np.mean(gaps <= 0.012) >= 0.9 and np.median(gaps) <= 0.008


def test_packed_objects_stay_within_the_packed_area():
    # Seeds 1 and 11 once slid an object at a row's end past the corner of the one before
    # it, 14 cm toward the robot and out of the pick area, where no detection is acted on.
    area = PickArea()
    (x0, x1), (y0, y1) = area.packed_x_range, area.y_range
    for seed in range(20):
        for polygon in _footprints(sample_layout(seed, 5, layout="packed")):
            assert polygon[:, 0].min() >= x0 - 1e-6 and polygon[:, 0].max() <= x1 + 1e-6
            assert polygon[:, 1].min() >= y0 - 1e-6 and polygon[:, 1].max() <= y1 + 1e-6


def test_a_pile_is_dropped_from_ten_to_thirty_centimetres_in_its_region():
    area = PickArea()
    for seed in range(5):
        placements = sample_layout(seed, 10, layout="pile")
        assert placements == sample_layout(seed, 10, layout="pile")
        assert placements != sample_layout(seed, 10, layout="pile", retry=1)
        for p in placements:
            assert p.dropped and 0.10 <= p.drop_height <= 0.30
            assert abs(p.x - area.pile_centre[0]) <= area.pile_side / 2
            assert abs(p.y - area.pile_centre[1]) <= area.pile_side / 2
            assert abs(np.linalg.norm(p.drop_quat) - 1) < 1e-9


def test_twelve_objects_fit_every_layout_with_one_laptop_at_most():
    for layout in ("spread", "packed", "pile"):
        placements = sample_layout(0, 12, layout=layout)
        assert len(placements) == 12
        assert sum(p.category == "laptop" for p in placements) == 1
    assert min(_nearest_gaps(sample_layout(5, 12))) >= PickArea().gap


def test_an_unknown_layout_is_named():
    with pytest.raises(LayoutError, match="unknown layout 'heap'"):
        sample_layout(0, 3, layout="heap")
