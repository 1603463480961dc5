import json

import pytest

from grasping.report import ClearingRound, EpisodeReport, PickResult


def _attempts(*outcomes: bool) -> list[PickResult]:
    return [PickResult(i, "can", ok, "" if ok else "slipped", clean=ok)
            for i, ok in enumerate(outcomes)]


def test_a_round_counts_successes_over_attempts_and_over_objects():
    cleared = ClearingRound(seed=3, objects=5, attempts=_attempts(True, False, True, True),
                            stopped="no grasp found")
    assert cleared.removed == 3
    assert cleared.gsr == pytest.approx(0.75) and cleared.dr == pytest.approx(0.6)
    s = cleared.summary()
    assert (s["attempted"], s["succeeded"], s["clean"], s["stopped"]) == (4, 3, 3,
                                                                          "no grasp found")


def test_a_round_without_attempts_has_no_gsr_and_no_declutter():
    empty = ClearingRound(seed=0, objects=4, attempts=[], stopped="nothing detected")
    assert empty.gsr is None and empty.dr == 0.0  # no attempt: no rate, never 100 %
    assert empty.summary()["gsr"] is None


def test_the_report_names_its_protocol_and_keeps_every_attempt_with_its_reason():
    picks = _attempts(False, True)
    once = EpisodeReport(seed=1, estimator="inkl-pose", picks=picks).to_json()
    assert once["protocol"] == "once" and "gsr" not in once["summary"]
    rnd = ClearingRound(1, 2, picks, "two failures in a row")
    cleared = json.loads(json.dumps(EpisodeReport(1, "oracle", picks, clearing=rnd).to_json()))
    assert cleared["protocol"] == "clear" and cleared["summary"]["dr"] == 0.5
    assert cleared["summary"]["left"] == []
    assert [p["reason"] for p in cleared["picks"]] == ["slipped", ""]
