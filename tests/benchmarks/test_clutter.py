from types import SimpleNamespace

from benchmarks.clutter import rounds_per_row, row_table


def fake_round(removed: int, attempts: int, n: int):
    return SimpleNamespace(removed=removed, attempts=[None] * attempts, dr=removed / n,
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
    assert ("| pile, 10 | oracle | 66.7 | 20.0 | 3.0 | 4 | no grasp found 4;"
            " seeds 1, 4, 5 not built |") in table


def test_a_row_that_cannot_be_built_stops_after_three_times_its_rounds_of_seeds():
    run_wave, waves = run_wave_where_unbuilt({"pile": set(range(100))})
    results, unbuilt, _ = rounds_per_row([("pile", 12)], ["oracle"], 10, 2, run_wave)
    assert unbuilt[("pile", 12)] == list(range(10, 16)) and results[("pile", 12, "oracle")] == []
    assert "| pile, 12 | oracle | - | - | - | 0 | seeds 10, 11, 12, 13, 14, 15 not built |" \
        in row_table(results, unbuilt)
