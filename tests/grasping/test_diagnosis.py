"""Where an attempt went wrong (grasping/diagnosis.py)."""

import pytest

from grasping.diagnosis import where_it_went_wrong


@pytest.mark.parametrize("diagnosis, verdict", [
    (None, ""),
    ({"first_contact": {"approach": "neighbour", "close": "target"}}, "neighbour in approach"),
    ({"first_contact": {"pregrasp": "target"}}, "target in pregrasp"),
    ({"first_contact": {"approach": "target"}, "tcp_error_at_close_m": 0.03},
     "target in approach, hand short"),
    ({"first_contact": {}, "tcp_error_at_close_m": 0.03}, "hand short"),
    ({"first_contact": {"close": "target"}, "tcp_error_at_close_m": 0.005}, ""),
    ({"first_contact": {"close": "table"}}, "table in close"),
    ({"first_contact": {"close": "target"}, "target_moved_before_close_m": 0.03},
     "target pushed before closing"),
    ({"first_contact": {"close": "target"}, "neighbours_moved": [3]}, "neighbour moved"),
    ({"first_contact": {"close": "target", "lift": "neighbour"}}, ""),
])
def test_the_first_trouble_of_an_attempt_is_named(diagnosis, verdict):
    assert where_it_went_wrong(diagnosis) == verdict


@pytest.mark.slow
def test_a_pick_records_what_the_hand_met_in_each_phase():
    from grasping.episode import Episode
    from grasping.perceive import OracleEstimator
    from sim.world import World, WorldConfig

    world = World.from_layout(0, 1, categories=("can",), config=WorldConfig(look_seed=0))
    episode = Episode(world, OracleEstimator(world), seed=0)
    (result,) = episode.run()
    episode.close()
    assert result.success
    contacts = result.diagnosis["first_contact"]
    assert contacts.get("close") == "target" and "transit" not in contacts
    assert result.diagnosis["target_moved_before_close_m"] < 0.01
    assert result.diagnosis["tcp_error_at_close_m"] < 0.01
    assert result.diagnosis["neighbours_moved"] == []
    assert result.to_json()["diagnosis"] == result.diagnosis
