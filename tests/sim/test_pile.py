import numpy as np
import pytest

from grasping.cli import main
from sim.pile import REST_SPEED, PileError
from sim.world import World, WorldConfig


@pytest.fixture(scope="module")
def pile():
    return World.from_layout(3, 10, layout="pile", config=WorldConfig(robot=False))


def test_a_pile_settles_on_the_table_with_objects_on_their_sides_and_on_each_other(pile):
    assert pile.max_object_speed() < REST_SPEED  # a pile may creep, slowly
    heights, tilted = [], 0
    for obj in pile.objects:
        T = pile.T_world_obj(obj)
        assert abs(T[0, 3] - pile.config.table_center_x) < pile.config.table_half_extents[0]
        assert T[2, 3] > 0  # above the table top, not on the floor
        tilted += abs(T[2, 1]) < np.cos(np.radians(30))  # canonical y no longer up
        # The object's lowest point: on the table, or on another object.
        corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5)
                            for sz in (-.5, .5)]) * obj.instance.size
        heights.append(float((corners @ T[:3, :3].T)[:, 2].min() + T[2, 3]))
    assert tilted >= 2
    assert max(heights) > 0.02  # at least one rests on something else


def test_the_layout_seed_reproduces_the_pile(pile):
    again = World.from_layout(3, 10, layout="pile", config=WorldConfig(robot=False))
    for a, b in zip(pile.objects, again.objects, strict=True):
        np.testing.assert_allclose(pile.T_world_obj(a), again.T_world_obj(b), atol=1e-9)


def test_a_pile_that_does_not_settle_is_refused_in_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr("sim.pile.PILE_SETTLE_S", 0.05)
    with pytest.raises(PileError, match="did not settle within"):
        World.from_layout(1, 4, layout="pile", config=WorldConfig(robot=False), retries=1)
    assert main(["render", "--layout", "pile", "--objects", "4", "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "did not settle" in err
    assert not (tmp_path / "out").exists()


def test_an_object_whose_drop_fails_is_dropped_again_not_the_whole_pile(monkeypatch):
    from dataclasses import replace

    from scenes.layout import sample_layout

    placements = sample_layout(3, 3, layout="pile")
    # The second object's own drop point lies beyond the table's edge: it falls off, is put
    # back as it was and dropped from a pose drawn afresh, and the pile stands.
    placements[1] = replace(placements[1], x=1.5)
    world = World.build(placements, WorldConfig(robot=False))
    for obj in world.objects:
        x, _, z = world.T_world_obj(obj)[:3, 3]
        assert abs(x - world.config.table_center_x) < world.config.table_half_extents[0]
        assert z > 0
    # Dropped from its own point, the same object falls off and, with no fresh drops left,
    # the pile is refused naming it.
    monkeypatch.setattr("sim.pile.REDROPS", 0)
    with pytest.raises(PileError, match="object 1 .* fell off the table"):
        World.build(placements, WorldConfig(robot=False))


@pytest.mark.slow
def test_every_ten_object_pile_of_the_benchmark_seeds_is_built():
    """Seeds 1 and 5 lost an object off the table on every one of their nine draws when a
    failed drop redrew the whole pile."""
    for seed in (1, 5):
        world = World.from_layout(seed, 10, layout="pile", config=WorldConfig(robot=False))
        assert len(world.objects) == 10
