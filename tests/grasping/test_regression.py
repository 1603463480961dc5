"""Headless grasp-success regression: fixed seeds covering all six categories.

Physics is not bit-identical across machines, so this asserts a success-rate
floor, not trajectories. The floors sit below the rates measured on these
seeds by one or two episodes, so a real regression (a broken planner or
estimator picks a few at most) fails them and noise does not.
"""

import pytest

from grasping.episode import Episode
from grasping.perceive import OracleEstimator
from perception.estimation.registry import load_estimator, shared_detector
from scenes.instance import CATEGORIES
from scenes.layout import sample_layout
from sim.world import World, WorldConfig

SEEDS = (0, 3)
ORACLE_FLOOR = 10  # of 12 single-object episodes
# Of 12 with the shipped estimator (+ table refinement) on the shipped detector's masks;
# measured 12/12.
LEARNED_FLOOR = 10  # two below: estimates differ a little across CPUs, and physics with them


def _run(seed: int, categories, estimator_for, detector=None):
    # The world users see: textured, each seed its own table and lights, the sensor on,
    # the learned detector's masks (the oracle needs none).
    world = World.build(sample_layout(seed, 1, categories), WorldConfig(look_seed=seed))
    episode = Episode(world, estimator_for(world), seed=seed, detector=detector)
    try:
        return episode.run()
    finally:
        episode.close()


def _check_floor(name: str, estimator_for, floor: int, detector=None) -> None:
    results = [r for c in CATEGORIES for s in SEEDS
               for r in _run(s, (c,), estimator_for, detector)]
    assert len(results) == len(CATEGORIES) * len(SEEDS)
    succeeded = sum(r.success for r in results)
    failures = [(r.category, r.reason) for r in results if not r.success]
    print(f"{name} regression: {succeeded}/{len(results)} picked; failures {failures}")
    assert succeeded >= floor, failures
    assert all(r.reason for r in results if not r.success)  # every failure is named


CLUTTER_SEEDS = (0, 1)
CLUTTER_FLOOR = 6  # removed of 8 (two packed rounds of 4), shipped estimator and detector;
# measured 8/8


@pytest.mark.slow
def test_the_shipped_checkpoint_clears_packed_scenes_above_its_floor():
    """Clutter as the field measures it: clearing rounds of packed scenes, estimated poses."""
    from grasping.episode import Episode

    estimator = load_estimator("inkl-pose", None)
    removed, attempts = 0, 0
    for seed in CLUTTER_SEEDS:
        world = World.from_layout(seed, 4, layout="packed", config=WorldConfig(look_seed=seed))
        episode = Episode(world, estimator, seed=seed, detector=shared_detector())
        cleared = episode.clear()
        episode.close()
        removed, attempts = removed + cleared.removed, attempts + len(cleared.attempts)
    print(f"packed clearing regression: {removed}/8 removed in {attempts} attempts")
    assert removed >= CLUTTER_FLOOR


@pytest.mark.slow
def test_oracle_picks_every_category():
    _check_floor("oracle", OracleEstimator, ORACLE_FLOOR)


@pytest.mark.slow
def test_the_shipped_checkpoint_picks_above_its_floor():
    """The demo's own path: estimated poses from the shipped checkpoint drive the grasps."""
    estimator = load_estimator("inkl-pose", None)
    _check_floor("inkl-pose", lambda world: estimator, LEARNED_FLOOR, shared_detector())


@pytest.mark.slow
def test_a_lone_mug_wider_than_the_hand_is_taken_by_its_rim(tmp_path):
    """A user's mug whose 9.5 cm body the 8 cm hand cannot close around (a scene-file mesh
    in a look the detector never saw) is picked by its rim, not refused."""
    import json

    import trimesh

    from scenes.foreign_looks import write_foreign_object

    path = write_foreign_object("mug", 1, tmp_path, placement={"x": 0.5, "y": 0.0, "yaw": 1.0})
    scene = json.loads(path.read_text())
    body = trimesh.load(tmp_path / "object.glb", force="mesh").extents[2]  # canonical z
    scene["objects"][0]["scale"] = 0.095 / body
    path.write_text(json.dumps(scene))
    world = World.from_scene_file(path, 1, WorldConfig(look_seed=1))
    assert world.objects[0].instance.size[2] == pytest.approx(0.095, abs=1e-3)
    episode = Episode(world, load_estimator("inkl-pose", None), seed=1,
                      detector=shared_detector())
    try:
        cleared = episode.clear()
    finally:
        episode.close()
    assert cleared.removed == 1, cleared.summary()
    assert cleared.attempts[-1].grasp["source"] in ("rim", "rim_across", "handle")
