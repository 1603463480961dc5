"""Recipes: stages read from TOML, their data rendered where missing, run in order
(perception/training/recipe.py, through `inkl-grasp train --recipe`)."""

import json

import pytest

from grasping.cli import main
from perception.training.recipe import BadRecipe, load_recipe

TINY = """
kind = "pose"

[[stage]]
name = "first"
[stage.train]
batch_size = 2
max_steps = 2
lr_half_cycle = 1
threads = 1
val_objects = 4
[stage.loss]
w_sep = 0.01
[[stage.data]]
name = "tiny_train"
split = "train"
frames = 2
views_per_scene = 2
n_points = 512
[[stage.val]]
name = "tiny_val"
split = "val"
frames = 1
n_points = 512

[[stage]]
name = "second"
init = "previous"
[stage.train]
batch_size = 2
max_steps = 2
threads = 1
[[stage.data]]
name = "tiny_train"
split = "train"
frames = 2
views_per_scene = 2
n_points = 512
"""


def test_a_recipe_renders_its_data_then_runs_its_stages_in_order(tmp_path, capsys):
    recipe = tmp_path / "tiny.toml"
    recipe.write_text(TINY)
    args = ["train", "--recipe", str(recipe), "--out", str(tmp_path / "run"),
            "--data-root", str(tmp_path / "data")]
    assert main(args) == 0
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["tiny_train", "tiny_val"]
    first = json.loads((tmp_path / "run" / "first" / "last" / "config.json").read_text())
    second = json.loads((tmp_path / "run" / "second" / "last" / "config.json").read_text())
    assert first["info"]["step"] == 2 and "started_from" not in first["info"]
    assert second["info"]["started_from"]["checkpoint"] == str(tmp_path / "run" / "first"
                                                              / "last")
    assert (tmp_path / "run" / "first" / "val.csv").is_file()
    capsys.readouterr()
    assert main(args) == 0  # nothing left to do: both stages are finished
    assert capsys.readouterr().out.count("finished") == 2


@pytest.mark.parametrize(("text", "message"), [
    ("[[stage]]\n[stage.train]\nlr_maxx = 1\n[[stage.data]]\nname = 'a'\n",
     "TrainConfig has no setting 'lr_maxx'"),
    ("[[stage]]\ninit = 'previous'\n[[stage.data]]\nname = 'a'\n",
     "the first stage has no previous stage"),
    ("[[stage]]\n[[stage.data]]\nname = 'a'\nlayout = 'heap'\nframs = 3\n",
     "GenConfig has no setting 'frams'"),
    ("[[stage]]\n[[stage.data]]\nname = 'a'\nweight = 1\n[[stage.data]]\nname = 'b'\n",
     "give every \\[\\[stage.data\\]\\] folder a weight, or none"),
    ("kind = 'detector'\n[[stage]]\n", "a recipe for detector training, not pose"),
    ("[[stage]\n", "is not valid TOML"),
])
def test_bad_recipes_are_named_in_one_line(tmp_path, text, message):
    recipe = tmp_path / "bad.toml"
    recipe.write_text(text)
    with pytest.raises(BadRecipe, match=message):
        load_recipe(recipe, "pose")


def test_the_shipped_recipes_load():
    from pathlib import Path

    folder = Path(__file__).resolve().parents[3] / "perception" / "recipes"
    pose = load_recipe(folder / "pose.toml", "pose")
    assert [s.name for s in pose.stages] == ["flat", "textured"]
    piles = load_recipe(folder / "piles.toml", "pose")
    shares = [s.weight for s in piles.stages[0].data]
    layouts = [s.gen.layout for s in piles.stages[0].data]
    packed_and_piles = sum(w for w, layout in zip(shares, layouts, strict=True)
                           if layout in ("packed", "pile"))
    assert packed_and_piles / sum(shares) >= 0.5


def test_the_detector_and_classifier_recipes_load():
    from pathlib import Path

    folder = Path(__file__).resolve().parents[3] / "perception" / "recipes"
    assert len(load_recipe(folder / "detector.toml", "detector").stages) == 6
    assert len(load_recipe(folder / "category.toml", "category").stages) == 2
    foreign = load_recipe(folder / "detector_foreign.toml", "detector")
    assert foreign.stages[0].data[0].gen.foreign_share > 0
