from benchmarks.grasp_ceiling import ceiling_table, ideal_round


def test_the_ceiling_counts_objects_with_no_grasp_even_alone_and_names_unbuilt_seeds():
    scenes = [{"objects": [{"category": "mug", "pose": "lying", "alone": False, "among": False},
                           {"category": "can", "pose": "upright", "alone": True,
                            "among": False}],
               "ideal": {"removed": 1, "stopped": "no grasp found",
                         "left": [{"category": "mug", "seen": True}]},
               "ideal_moves": {"removed": 2, "pushes": 3, "stopped": "table clear",
                               "left": []}},
              {"objects": [{"hidden": True}],
               "ideal": {"removed": 0, "stopped": "no grasp found",
                         "left": [{"category": "bowl", "seen": False}]},
               "ideal_moves": {"removed": 0, "pushes": 0, "stopped": "no grasp found",
                               "left": [{"category": "bowl", "seen": False}]}}]
    table = ceiling_table({("pile", 10): scenes}, {("pile", 10): [1, 5]})
    # 3 objects, 1 never graspable (the hidden one counts as graspable): 66.7 %; the ideal
    # rounds remove 1 of 3 and leave a seen mug and an unseen bowl; with 3 pushes, 2 of 3.
    assert table.splitlines()[-1] == ("| pile, 10 | 2 (seeds 1, 5 not built) | 3 | 1 | 1 | 2 |"
                                      " 66.7 | mug lying 1 | 33.3 | mug 1, bowl 1 (1 unseen) |"
                                      " 66.7 (3) |")


def test_an_ideal_round_takes_away_every_object_it_plans_a_grasp_for():
    from grasping.episode import Episode
    from grasping.perceive import OracleEstimator
    from sim.world import World, WorldConfig

    world = World.from_layout(2, 3, layout="packed", config=WorldConfig(look_seed=2))
    episode = Episode(world, OracleEstimator(world), seed=2)
    try:
        cleared = ideal_round(episode)
        assert cleared == {"removed": 3, "pushes": 0, "stopped": "table clear", "left": []}
        assert episode.on_table() == [] and len(episode.parked) == 3
    finally:
        episode.close()


def test_an_ideal_round_stops_where_no_object_left_has_a_grasp():
    from dataclasses import replace

    from grasping.episode import Episode, EpisodeConfig
    from grasping.perceive import OracleEstimator
    from grasping.planner import PlannerConfig
    from sim.world import World, WorldConfig

    world = World.from_layout(2, 2, layout="packed", config=WorldConfig(look_seed=2))
    # A margin wider than the opening: no feature fits, so nothing is taken away.
    config = EpisodeConfig(planner=replace(PlannerConfig(), width_margin_m=0.08))
    episode = Episode(world, OracleEstimator(world), config=config, seed=2)
    try:
        cleared = ideal_round(episode)
        assert cleared["removed"] == 0 and cleared["stopped"] == "no grasp found"
        assert sorted(o["category"] for o in cleared["left"]) == sorted(
            o.category for o in world.objects)
        assert all(o["seen"] for o in cleared["left"]) and episode.parked == set()
    finally:
        episode.close()
