"""A benchmark's results file: the printed text, under its command, commit and machine, with
its figures by key (benchmarks/record.py)."""

import re

from benchmarks.record import Record, figures_of


def test_a_recorded_run_writes_what_it_printed_with_its_header_and_figures(tmp_path, capsys):
    record = Record("demo", enabled=True, folder=tmp_path)
    with record:
        print("# Demo benchmark\n\n| a | b |\n|---|---|\n| 1 | 2 |")
        record.figure("speed", 12.345)
        record.figure("count", 7, digits=0)
        record.figure("label", "fast")
    assert "| 1 | 2 |" in capsys.readouterr().out  # still printed
    text = (tmp_path / "demo.md").read_text()
    assert text.startswith("# Demo benchmark\n\n`python -m ")
    assert re.search(r"commit [0-9a-f]{10}|commit unknown", text)
    assert "cores" in text and text.index("| 1 | 2 |") < text.index("## Figures")
    assert figures_of(tmp_path / "demo.md") == {"speed": "12.3", "count": "7", "label": "fast"}


def test_an_unrecorded_or_failed_run_writes_nothing(tmp_path):
    with Record("quiet", enabled=False, folder=tmp_path):
        print("# Quiet")
    try:
        with Record("broken", enabled=True, folder=tmp_path):
            print("# Broken")
            raise RuntimeError("the benchmark failed")
    except RuntimeError:
        pass
    assert list(tmp_path.iterdir()) == []


def test_a_results_file_names_no_path_outside_the_repository():
    from benchmarks.record import ROOT, shown_argument

    assert shown_argument("/srv/elsewhere/clutter.json") == "clutter.json"
    assert shown_argument(str(ROOT / "benchmarks" / "results")) == "benchmarks/results"
    assert shown_argument("--workers") == "--workers" and shown_argument("2") == "2"
