import csv

import pytest

from scenes.files import append_csv_row, atomic_write, atomic_write_text


def test_a_csv_gets_its_header_once_and_a_line_per_row(tmp_path):
    path = tmp_path / "val.csv"
    append_csv_row(path, {"step": 25, "hours": "0.0100", "ap50": "91.50"})
    append_csv_row(path, {"step": 50, "hours": "0.0200", "ap50": "92.00"})
    assert path.read_text().splitlines() == ["step,hours,ap50", "25,0.0100,91.50",
                                             "50,0.0200,92.00"]
    assert [r["ap50"] for r in csv.DictReader(path.open())] == ["91.50", "92.00"]


def test_an_atomic_write_that_fails_leaves_neither_file_nor_temporary(tmp_path):
    def fail(tmp):
        tmp.write_text("half")
        raise RuntimeError("cut off")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "result.json", fail)
    assert list(tmp_path.iterdir()) == []
    atomic_write_text(tmp_path / "result.json", "{}")
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]

