import json
from types import SimpleNamespace

import numpy as np
import pytest

from benchmarks.clutter import (
    by_source,
    left_summary,
    round_standard_errors,
    rounds_json,
    rounds_per_row,
    row_table,
)
from grasping.report import ClearingRound, PickResult


def fake_round(removed: int, attempts: int, n: int):
    return SimpleNamespace(removed=removed, attempts=[None] * attempts, dr=removed / n, objects=n,
                           stopped="table clear" if removed == n else "no grasp found")


def run_wave_where_unbuilt(unbuilt_seeds):
    waves = []

    def run_wave(keys):
        waves.append(keys)
        return [f"seed {seed} cannot be built" if seed in unbuilt_seeds.get(layout, ())
                else fake_round(2, 3, n) for layout, n, _, seed in keys], 1
    return run_wave, waves


def test_a_row_whose_scenes_cannot_all_be_built_is_filled_from_the_next_seeds():
    run_wave, waves = run_wave_where_unbuilt({"pile": {1, 4, 5}, "packed": {1}})
    results, unbuilt, retries = rounds_per_row([("pile", 10), ("packed", 5)],
                                               ["oracle", "inkl-pose"], 0, 4, run_wave)
    assert unbuilt == {("pile", 10): [1, 4, 5], ("packed", 5): [1]}
    # The pile's seed 1 is replaced by 4, which is replaced by 5, which is replaced by 6.
    assert [seed for seed, _ in results[("pile", 10, "oracle")]] == [0, 2, 3, 6]
    assert [seed for seed, _ in results[("packed", 5, "inkl-pose")]] == [0, 2, 3, 4]
    assert len(waves) == 4 and retries == 4
    assert sorted(waves[3]) == [("pile", 10, "inkl-pose", 6), ("pile", 10, "oracle", 6)]
    table = row_table(results, unbuilt)
    assert ("| pile, 10 | oracle | 66.7 | 20.0 | 0.0 / 0.0 | 3.0 | - | 4 | no grasp found 4;"
            " seeds 1, 4, 5 not built |") in table


def test_a_row_that_cannot_be_built_stops_after_three_times_its_rounds_of_seeds():
    run_wave, waves = run_wave_where_unbuilt({"pile": set(range(100))})
    results, unbuilt, _ = rounds_per_row([("pile", 12)], ["oracle"], 10, 2, run_wave)
    assert unbuilt[("pile", 12)] == list(range(10, 16)) and results[("pile", 12, "oracle")] == []
    assert ("| pile, 12 | oracle | - | - | - | - | - | 0 |"
            " seeds 10, 11, 12, 13, 14, 15 not built |") in row_table(results, unbuilt)


def test_a_row_with_moves_counts_its_pushes_and_those_a_grasp_followed():
    pushes = [SimpleNamespace(made_graspable=True), SimpleNamespace(made_graspable=False)]
    rounds = [(0, SimpleNamespace(**vars(fake_round(2, 3, 5)), pushes=pushes)),
              (1, SimpleNamespace(**vars(fake_round(5, 5, 5)), pushes=[]))]
    table = row_table({("pile", 5, "oracle+moves"): rounds}, {})
    assert "| pile, 5 | oracle+moves | 87.5 | 70.0 |" in table  # 7 of 8 grasps, (2 + 5) / 10
    assert "| 4.0 | 1.0 (1 of 2) | 2 |" in table


def test_standard_errors_are_zero_where_rounds_agree_and_grow_as_they_spread():
    objects = np.full(4, 10)
    same = round_standard_errors(np.array([5, 5, 5, 5]), np.array([6, 6, 6, 6]), objects)
    assert same == (0.0, 0.0)
    gsr_se, dr_se = round_standard_errors(np.array([10, 0, 10, 0]), np.array([10, 2, 10, 2]),
                                          objects)
    # DR: per-round 1, 0, 1, 0 -> sd 0.577, / sqrt(4) -> 28.9 points.
    assert dr_se == pytest.approx(100 * np.std([1, 0, 1, 0], ddof=1) / 2)
    # GSR 20/24: residuals 10 - 8.33, 0 - 1.67 (twice each) over mean 6 attempts.
    residual = np.array([10, 0, 10, 0]) - 20 / 24 * np.array([10, 2, 10, 2])
    assert gsr_se == pytest.approx(100 * np.sqrt((residual ** 2).sum() / 12) / 6)
    assert 0 < gsr_se < dr_se


def test_a_single_round_has_no_standard_error():
    assert round_standard_errors(np.array([3]), np.array([4]), np.array([5])) == (0.0, 0.0)


def test_rounds_json_keeps_every_attempt_with_its_reason_and_the_unbuilt_seeds():
    attempts = [PickResult(3, "mug", False, "collision", grasp={"source": "seen-top"}),
                PickResult(3, "mug", True, "", clean=True)]
    results = {("pile", 10, "inkl-pose"): [(7, ClearingRound(7, 10, attempts, "no grasp found"))]}
    (row,) = json.loads(json.dumps(rounds_json(results, {("pile", 10): [4]})))
    assert (row["layout"], row["objects"], row["estimator"], row["unbuilt_seeds"]) == \
        ("pile", 10, "inkl-pose", [4])
    (round_,) = row["rounds"]
    assert (round_["seed"], round_["removed"], round_["gsr"], round_["dr"]) == (7, 1, 0.5, 0.1)
    assert round_["stopped"] == "no grasp found"
    assert [a["reason"] for a in round_["attempts"]] == ["collision", ""]
    assert round_["attempts"][0]["grasp"] == {"source": "seen-top"}


def test_left_summary_counts_unseen_and_failed_objects_by_category():
    left = [{"object_id": 1, "category": "bowl", "seen": False, "failed": 0},
            {"object_id": 2, "category": "bowl", "seen": True, "failed": 1},
            {"object_id": 5, "category": "mug", "seen": True, "failed": 0}]
    rounds = [ClearingRound(0, 5, [], "no grasp found", left[:2]),
              ClearingRound(1, 5, [], "two failures in a row", left[2:]),
              ClearingRound(2, 5, [], "table clear")]
    assert left_summary(rounds) == ("3 objects, 1 unseen by the last perception, 1 tried and"
                                    " failed; bowl 2, mug 1")
    assert left_summary(rounds[2:]) == "nothing"


def test_attempts_are_counted_by_grasp_source_most_tried_first():
    def attempt(source, success):
        return PickResult(0, "can", success, "" if success else "missed", success,
                          grasp={"source": source})

    attempts = [attempt("seen-top", True), attempt("seen-top", False), attempt("seen-top", False),
                attempt("side", True), attempt("rim", False)]
    assert by_source(attempts) == "seen-top 1/3, side 1/1, rim 0/1"
    assert by_source([]) == "none"
