import pytest

from perception.estimation.estimator import PoseEstimator
from perception.estimation.evaluate import evaluate, report
from perception.table.refine import TableRefineConfig


@pytest.fixture(scope="module")
def shipped():
    return PoseEstimator.from_checkpoint(None)


def test_eval_scores_the_estimator_the_network_alone_the_baseline_and_an_oracle(shipped):
    summary = evaluate(shipped, frames=2, split="val", progress=False)
    n = summary["n_objects"]
    assert n > 0
    assert summary["network_only"]["n_objects"] == summary["baseline"]["n_objects"] == n
    assert summary["oracle"]["iou75"] == 100 and summary["oracle"]["5deg2cm"] == 100
    for table in (summary, summary["network_only"], summary["baseline"]):
        assert set(table["per_category"]) and all(0 <= v <= 100 for v in table["mean"].values())
    text = report(summary, "ckpt")
    assert "inkl-pose + table refinement (ckpt)" in text and "the network alone" in text
    assert "geometric baseline" in text and "must read 100" in text


def test_without_the_refinement_there_is_no_second_table(shipped):
    network = PoseEstimator(shipped.model, shipped.meta, table=TableRefineConfig(enabled=False))
    summary = evaluate(network, frames=1, split="val", progress=False)
    assert "network_only" not in summary
    assert "the network alone" not in report(summary, "ckpt")
