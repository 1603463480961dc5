from benchmarks.grasp_ceiling import ceiling_table


def test_the_ceiling_counts_objects_with_no_grasp_even_alone_and_names_unbuilt_seeds():
    scenes = [[{"category": "mug", "pose": "lying", "alone": False, "among": False},
               {"category": "can", "pose": "upright", "alone": True, "among": False}],
              [{"hidden": True}]]
    table = ceiling_table({("pile", 10): scenes}, {("pile", 10): [1, 5]})
    # 3 objects, 1 never graspable (the hidden one counts as graspable): 66.7 %.
    assert table.splitlines()[-1] == ("| pile, 10 | 2 (seeds 1, 5 not built) | 3 | 1 | 1 | 2 |"
                                      " 66.7 | mug lying 1 |")
