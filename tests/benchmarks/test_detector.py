import sys

import pytest

from benchmarks import detector as benchmark


def run(monkeypatch, capsys, *args: str) -> str:
    monkeypatch.setattr(sys, "argv", ["benchmarks.detector", *args])
    benchmark.main()
    return capsys.readouterr().out


def test_val_frames_and_a_chosen_vote_weight_are_measured_and_named(monkeypatch, capsys):
    out = run(monkeypatch, capsys, "--rows", "spread:2", "--frames", "1", "--split", "val",
              "--vote-weight", "0")
    assert "votes' weight 0)" in out and "val split" in out
    assert "| spread (1-2 objects) | mask AP50 |" in out


@pytest.mark.parametrize(("args", "message"), [
    (["--vote-weight", "-1"], "--vote-weight must be 0 or more"),
    (["--vote-weight", "1", "--no-classifier"], "--vote-weight needs a crop classifier"),
])
def test_bad_flags_end_with_one_line(monkeypatch, capsys, args, message):
    with pytest.raises(SystemExit) as exit_info:
        run(monkeypatch, capsys, "--frames", "1", *args)
    assert message in str(exit_info.value) and "\n" not in str(exit_info.value)
