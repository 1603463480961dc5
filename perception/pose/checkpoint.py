"""Checkpoints: safetensors weights plus a JSON of the model config and data conventions.

Loading never executes code from a file: weights come from safetensors, the
configuration from JSON, and the resume state (optimizer, RNG) through
``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from perception.pose.config import EncoderConfig, ModelConfig
from perception.pose.model import INKLPose
from scenes.errors import UserError
from scenes.files import atomic_write, atomic_write_text

WEIGHTS, CONFIG = "model.safetensors", "config.json"
CHECKPOINT_FORMAT = 1


class BadCheckpoint(UserError, ValueError):
    """A checkpoint that is missing, corrupted, or does not match its config."""


def config_to_dict(config: ModelConfig) -> dict:
    return dataclasses.asdict(config)


def config_from_dict(d: dict) -> ModelConfig:
    """Inverse of `config_to_dict`; unknown keys are an error, not silently dropped."""
    d = dict(d)
    enc = dict(d.pop("encoder", {}))
    for key in ("sa_centres", "sa_widths"):
        if key in enc:
            enc[key] = tuple(enc[key])
    try:
        return ModelConfig(**d, encoder=EncoderConfig(**enc))
    except TypeError as err:
        raise BadCheckpoint(f"config does not describe an INKL-Pose model ({err})") from err


def save_checkpoint(folder: str | Path, model: INKLPose, conventions: dict[str, Any],
                    info: dict[str, Any] | None = None) -> Path:
    """Writes ``model.safetensors`` and ``config.json`` into ``folder``, atomically each.

    Args:
        conventions: how the inputs were made (points, crop size, symmetric
            canonicalisation...), checked again at load time.
        info: anything to record (training command, samples seen, metrics).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in model.state_dict().items()}
    atomic_write(folder / WEIGHTS, lambda p: save_file(state, str(p)))
    meta = {"format": CHECKPOINT_FORMAT, "model": config_to_dict(model.config),
            "conventions": conventions, "info": info or {}}
    atomic_write_text(folder / CONFIG, json.dumps(meta, indent=1))
    return folder


def checkpoint_config(folder: Path, files: tuple[str, str], missing: str) -> Any:
    """The parsed config JSON (``files[1]``) of a checkpoint ``folder`` that must also hold
    ``files[0]``; `BadCheckpoint` where a file is missing (``missing``, formatted with
    ``folder`` and ``name``, says what to do) or the JSON does not parse. Shared by the
    estimator's, the detector's and the crop classifier's loaders."""
    for name in files:
        if not (folder / name).is_file():
            raise BadCheckpoint(missing.format(folder=folder, name=name))
    try:
        return json.loads((folder / files[1]).read_text())
    except json.JSONDecodeError as err:
        raise BadCheckpoint(f"{folder / files[1]} is not valid JSON ({err})") from err


def checkpoint_weights(path: Path) -> dict:
    """The tensors of a safetensors file; `BadCheckpoint` where it is corrupted or cut off."""
    try:
        return load_file(str(path))
    except (SafetensorError, OSError) as err:
        raise BadCheckpoint(f"{path} is corrupted or cut off ({err})") from err


def load_checkpoint(folder: str | Path) -> tuple[INKLPose, dict]:
    """The model (eval mode) and the config JSON of a checkpoint folder."""
    folder = Path(folder)
    meta = checkpoint_config(folder, (WEIGHTS, CONFIG), "checkpoint {folder} has no {name};"
                             " train one with `inkl-grasp train` or pass the folder that"
                             " holds it")
    if meta.get("format") != CHECKPOINT_FORMAT or "model" not in meta:
        raise BadCheckpoint(f"{folder / CONFIG} is not an inkl-grasp checkpoint config")
    model = INKLPose(config_from_dict(meta["model"]))
    state = checkpoint_weights(folder / WEIGHTS)
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    wrong = sorted(k for k in set(expected) & set(state) if expected[k].shape != state[k].shape)
    if missing or unexpected or wrong:
        what = (f"missing {missing[0]}" if missing else f"unexpected {unexpected[0]}"
                if unexpected else f"{wrong[0]} has shape {tuple(state[wrong[0]].shape)},"
                f" config says {tuple(expected[wrong[0]].shape)}")
        raise BadCheckpoint(f"weights in {folder} do not match its config.json ({what})")
    model.load_state_dict(state)
    model.eval()
    return model, meta


def shown_path(path) -> str:
    """``path`` as a report shows it: relative to the repository where it lies inside it (a
    report names no folder of the machine it was made on), else as given."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    try:
        return str(Path(path).resolve().relative_to(root))
    except ValueError:
        return str(path)
