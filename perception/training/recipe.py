"""Recipes: a checkpoint's whole training, fine-tunes included, as one file a train command runs.

    inkl-grasp train --recipe perception/recipes/pose.toml --out runs/pose
    inkl-grasp train-detector --recipe perception/recipes/detector.toml --out runs/detector

A recipe (TOML) is a list of stages run in order, each into ``RUN/STAGE``. A
stage names

- ``init``: where its weights start: ``"previous"`` (the stage before's last
  checkpoint), a checkpoint folder, or nothing (new weights);
- ``[[stage.data]]`` and ``[[stage.val]]``: its gen-data folders, by name under
  the data root, each with the gen-data settings that render it from seeds
  (`perception.training.data.GenConfig` or, for a detector's stages,
  `perception.detector.data.DetectorDataConfig`) and, for training folders,
  ``weight``: its share of the draws;
- ``[stage.train]`` and ``[stage.loss]``: the trainer's config fields.

Folders that are missing or short of shards are rendered first (``--workers``
Ray workers), so a recipe reproduces its checkpoint on a machine that holds
nothing but the repository; a stage that finished is skipped, one that was
interrupted resumes.

Written by hand: the configs are frozen dataclasses, and no kept library turns
nested TOML tables into them with errors that name the recipe's key; this is
thirty lines over `dataclasses.fields`.
"""

from __future__ import annotations

import dataclasses
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenes.errors import UserError

PROJECT_ROOT = Path(__file__).resolve().parents[2]
"""The repository: a recipe's relative ``init`` paths are read from here."""


class BadRecipe(UserError, ValueError):
    """A recipe file that cannot be read, or names a setting that does not exist."""


@dataclass(frozen=True)
class FolderSpec:
    """One gen-data folder of a stage: its name under the data root, how it is rendered."""

    name: str
    gen: Any
    """A `GenConfig` (pose) or `DetectorDataConfig` (detector)."""
    weight: float | None = None
    """Its share of a stage's training draws (None: by its size, as when pooled)."""


@dataclass(frozen=True)
class Stage:
    """One training run of a recipe."""

    name: str
    init: str | None
    data: tuple[FolderSpec, ...]
    val: tuple[FolderSpec, ...]
    train: Any
    """The trainer's config (`TrainConfig`, `DetectorTrainConfig`, `CategoryTrainConfig`)."""
    loss: Any = None
    """`LossConfig` (pose stages only)."""
    detector: str | None = None
    """The detector whose detections a crop classifier's stage reads (None: the shipped
    one)."""


@dataclass(frozen=True)
class Recipe:
    path: Path
    description: str
    stages: tuple[Stage, ...]


def from_dict(cls, values: dict, where: str):
    """``cls`` (a dataclass) from a TOML table, nested dataclasses and tuples included;
    `BadRecipe` naming ``where`` and the key for a field ``cls`` does not have."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise BadRecipe(f"{where}: {cls.__name__} has no setting {unknown[0]!r}"
                        f" (it has {', '.join(sorted(names))})")
    kwargs = {}
    for key, value in values.items():
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            value = from_dict(hint, value, f"{where}.{key}")
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as err:
        raise BadRecipe(f"{where}: {err}") from err


def load_recipe(path: str | Path, kind: str) -> Recipe:
    """The recipe at ``path``, its stages' configs of trainer ``kind`` (pose, detector,
    category)."""
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise BadRecipe(f"no recipe file {path}; the shipped ones are in"
                        " perception/recipes/") from None
    except tomllib.TOMLDecodeError as err:
        raise BadRecipe(f"{path} is not valid TOML: {err}") from err
    if table.get("kind", "pose") != kind:
        raise BadRecipe(f"{path} is a recipe for {table.get('kind', 'pose')} training, not"
                        f" {kind}")
    train_cls, gen_cls, loss_cls = _configs(kind)
    stages = []
    for i, raw in enumerate(table.get("stage", [])):
        where = f"{path}: stage {raw.get('name', i + 1)}"
        raw = dict(raw)
        name = raw.pop("name", f"stage{i + 1}")
        init = raw.pop("init", None)
        detector = raw.pop("detector", None)
        if init == "previous" and not stages:
            raise BadRecipe(f"{where}: the first stage has no previous stage to start from")

        data = _folders(raw.pop("data", []), gen_cls, f"{where}.data", weighted=True)
        val = _folders(raw.pop("val", []), gen_cls, f"{where}.val", weighted=False)
        train = from_dict(train_cls, raw.pop("train", {}), f"{where}.train")
        loss = from_dict(loss_cls, raw.pop("loss", {}), f"{where}.loss") if loss_cls else None
        if raw:
            raise BadRecipe(f"{where}: unknown key {sorted(raw)[0]!r}")
        if not data:
            raise BadRecipe(f"{where}: a stage needs at least one [[stage.data]] folder")
        if len({spec.weight is None for spec in data}) > 1:
            raise BadRecipe(f"{where}: give every [[stage.data]] folder a weight, or none")
        stages.append(Stage(name, init, data, val, train, loss, detector))
    if not stages:
        raise BadRecipe(f"{path} has no [[stage]]")
    return Recipe(path, str(table.get("description", "")), tuple(stages))


def _folders(entries: list, gen_cls, where: str, weighted: bool) -> tuple[FolderSpec, ...]:
    """The [[stage.data]] or [[stage.val]] tables of a stage as `FolderSpec`s."""
    out = []
    for entry in entries:
        entry = dict(entry)
        folder = entry.pop("name", None)
        if folder is None:
            raise BadRecipe(f"{where}: every folder needs a name")
        weight = entry.pop("weight", None) if weighted else None
        out.append(FolderSpec(folder, from_dict(gen_cls, entry, where), weight))
    return tuple(out)


def _configs(kind: str):
    """(train config, gen-data config, loss config or None) of trainer ``kind``."""
    if kind == "pose":
        from perception.pose.config import LossConfig
        from perception.training.data import GenConfig
        from perception.training.train import TrainConfig

        return TrainConfig, GenConfig, LossConfig
    from perception.detector.data import DetectorDataConfig

    if kind == "detector":
        from perception.detector.train import DetectorTrainConfig

        return DetectorTrainConfig, DetectorDataConfig, None
    if kind == "category":
        from perception.detector.category_train import CategoryTrainConfig

        return CategoryTrainConfig, DetectorDataConfig, None
    raise BadRecipe(f"unknown recipe kind {kind!r}: pose, detector or category")


def ensure_folders(specs: tuple[FolderSpec, ...], root: Path, parallelism, progress: bool = True
                   ) -> list[Path]:
    """The folders of ``specs`` under ``root``, their missing shards rendered first."""
    from perception.detector.data import DetectorDataConfig, generate_detector_frames
    from perception.training.data import generate

    out = []
    for spec in specs:
        folder = root / spec.name
        if isinstance(spec.gen, DetectorDataConfig):
            generate_detector_frames(spec.gen, folder, progress=progress,
                                     parallelism=parallelism)
        else:
            generate(spec.gen, folder, progress=progress, parallelism=parallelism)
        out.append(folder)
    return out


def stage_weights(stage: Stage) -> list[float] | None:
    """Each training folder's share of the draws; None: by their sizes."""
    weights = [spec.weight for spec in stage.data]
    return None if weights[0] is None else [float(w) for w in weights]


def stage_init(recipe: Recipe, index: int, out: Path) -> Path | None:
    """The checkpoint stage ``index`` starts from (None: new weights)."""
    init = recipe.stages[index].init
    if init is None:
        return None
    if init == "previous":
        return out / recipe.stages[index - 1].name / "last"
    return project_path(init)


def project_path(path: str) -> Path:
    """``path`` as given where it exists or is absolute, else read from the repository."""
    path = Path(path)
    return path if path.is_absolute() or path.exists() else PROJECT_ROOT / path


def stage_progress(run: Path, config_name: str, key: str) -> int:
    """How far the run in ``run`` got: ``key`` (step, epoch) of its last checkpoint's record
    (``last/CONFIG_NAME``); 0 where it has none."""
    import json

    config = run / "last" / config_name
    if not config.is_file():
        return 0
    return int(json.loads(config.read_text()).get("info", {}).get(key, 0))


def run_stages(recipe: Recipe, out: Path, data_root: Path, parallelism, train_stage,
               finished) -> Path | None:
    """Runs every stage of ``recipe`` in order into ``out/STAGE``: its folders rendered
    where they lack shards, then ``train_stage(stage, data, val, run, init)``; a stage
    ``finished(stage, run)`` already is skipped. Returns the last stage's checkpoint, or None
    where a stage stopped short (an interrupt: run the command again to resume it)."""
    last = None
    for i, stage in enumerate(recipe.stages):
        run = out / stage.name
        if finished(stage, run):
            print(f"stage {stage.name}: finished ({run / 'last'})")
            last = run / "last"
            continue
        data = ensure_folders(stage.data, data_root, parallelism)
        val = ensure_folders(stage.val, data_root, parallelism)
        last = train_stage(stage, data, val, run, stage_init(recipe, i, out))
        if not finished(stage, run):
            print(f"stage {stage.name} stopped at {last}; run the command again to resume")
            return None
        print(f"stage {stage.name}: {last}  (log: {run})")
    return last
