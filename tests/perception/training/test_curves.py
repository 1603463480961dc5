"""A run's log and its picture (perception/training/curves.py)."""

import csv

import torch

from perception.training.curves import TrainingLog, plot_training


def test_the_log_writes_csv_rows_tensorboard_events_and_the_picture(tmp_path):
    log = TrainingLog(tmp_path)
    for step in range(1, 5):
        log.add_losses({k: torch.tensor(float(step)) for k in log.names})
        if step % 2 == 0:
            means = log.losses(step, 8 * step, 36.0 * step, 72.0 * step, 1e-4)
            assert means["total"] == step - 0.5  # the mean since the last row
    log.validation(4, 32, 144.0, 288.0, {"val_pile/renderer": {
        "iou50": 60.0, "iou75": 10.0, "5deg2cm": 12.0, "5deg5cm": 15.0, "10deg5cm": 30.0}})
    log.close()
    rows = list(csv.DictReader((tmp_path / "log.csv").open()))
    assert [r["step"] for r in rows] == ["2", "4"] and rows[1]["cpu_hours"] == "0.0800"
    (val,) = csv.DictReader((tmp_path / "val.csv").open())
    assert val["set"] == "val_pile/renderer" and val["10deg5cm"] == "30.00"
    assert any((tmp_path / "tensorboard").iterdir())
    assert (tmp_path / "training.png").read_bytes()[:4] == b"\x89PNG"


def test_a_run_without_a_log_has_no_picture(tmp_path):
    assert plot_training(tmp_path) is None
