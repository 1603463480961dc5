import numpy as np
import pytest

from scenes.instance import CATEGORIES
from scenes.layout import LayoutError, footprint_radius, sample_layout
from scenes.registry import make_instance
from scenes.splits import INSTANCE_SEEDS, split_of_instance


def test_six_objects_cover_all_categories_without_overlap():
    placements = sample_layout(3, 6)
    assert sorted(p.category for p in placements) == sorted(CATEGORIES)
    for i, a in enumerate(placements):
        ra = footprint_radius(a.category, make_instance(a.category, a.instance_seed).size, a.lying)
        for b in placements[i + 1:]:
            rb = footprint_radius(b.category, make_instance(b.category, b.instance_seed).size,
                                  b.lying)
            assert np.hypot(a.x - b.x, a.y - b.y) >= ra + rb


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
