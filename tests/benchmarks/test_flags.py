import pytest

from benchmarks.flags import parse_rows


def test_rows_parse_into_layouts_and_counts():
    assert parse_rows("packed:5,pile:10", "bench") == [("packed", 5), ("pile", 10)]


@pytest.mark.parametrize("text", ["pile", "heap:5", "pile:13", "pile:0", "pile:five"])
def test_a_bad_row_is_a_one_line_error_naming_it(text):
    with pytest.raises(SystemExit, match=f"bench: error: --rows entry '{text}'"):
        parse_rows(text, "bench")


@pytest.mark.parametrize("estimators, says_oracle", [("inkl-pose", False),
                                                     ("inkl-pose,oracle", True),
                                                     ("oracle+moves", True),
                                                     ("inkl-pose+moves", False)])
def test_the_world_label_says_the_oracles_rows_read_ground_truth(estimators, says_oracle):
    import argparse

    from benchmarks.flags import add_world_and_parallel_flags, world_and_parallelism

    parser = argparse.ArgumentParser()
    add_world_and_parallel_flags(parser)
    args = parser.parse_args(["--workers", "1"])
    args.estimators = estimators
    label = world_and_parallelism(args, "bench")[2]
    assert label.startswith("textured, sensor noise, detector masks")
    assert ("ground-truth poses and shapes, renderer masks" in label) == says_oracle
