import pytest

from benchmarks.flags import parse_rows


def test_rows_parse_into_layouts_and_counts():
    assert parse_rows("packed:5,pile:10", "bench") == [("packed", 5), ("pile", 10)]


@pytest.mark.parametrize("text", ["pile", "heap:5", "pile:13", "pile:0", "pile:five"])
def test_a_bad_row_is_a_one_line_error_naming_it(text):
    with pytest.raises(SystemExit, match=f"bench: error: --rows entry '{text}'"):
        parse_rows(text, "bench")
