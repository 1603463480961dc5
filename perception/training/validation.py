"""Validation during training, and the rule that says which checkpoint is the run's best.

A run validates on one or more gen-data folders of the val split; each folder's
samples are split by their mask source (the renderer's, the detector's), so a
run of spread and pile val folders scores four sets: ``val_spread/renderer``,
``val_spread/detector``, ``val_pile/renderer``, ``val_pile/detector``. The
network alone is scored (no table refinement), on up to ``objects`` samples of
each set taken evenly across its frames.

`SelectConfig` is fixed before a run starts: a checkpoint *beats* a reference
when its ``metric`` on the ``primary`` folder is higher and on the ``guard``
folder at most ``tolerance`` points lower. Validations at the learning rate's
low points are the candidates (a high point's weights are mid-stride); the
reference is the run's starting weights, scored at step 0, so ``best/`` holds
the candidate that beats them by the most, if any does.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from perception.devices import autocast
from perception.metrics.nocs import evaluate_object, summarise
from perception.training.data import MASK_SOURCES, load_split
from perception.training.samples import make_batch
from scenes.files import atomic_write_text
from scenes.instance import CATEGORIES


@dataclass(frozen=True)
class SelectConfig:
    """Which validation score makes a checkpoint the run's best (fixed before the run)."""

    metric: str = "10deg5cm"
    """The NOCS accuracy compared (mean over categories, %)."""
    primary: str = "val_pile"
    """The val folder whose score must rise (both mask sources averaged)."""
    guard: str = "val_spread"
    """The val folder whose score may not fall by more than ``tolerance``."""
    tolerance: float = 1.0
    """Points the guard folder may lose against the reference."""


@dataclass
class ValidationSet:
    """One val folder's samples of one mask source."""

    name: str
    """``folder/source``, e.g. ``val_pile/detector``."""
    folder: str
    arrays: dict
    index: np.ndarray
    """The samples scored: up to the limit, evenly across the set."""


def validation_sets(folders: list[str | Path], objects: int) -> list[ValidationSet]:
    """The sets of ``folders`` (split by mask source), ``objects`` samples of each at most."""
    sets = []
    for folder in folders:
        folder = Path(folder)
        arrays = load_split(folder)
        for code, source in enumerate(MASK_SOURCES):
            rows = np.flatnonzero(arrays["mask_source"] == code)
            if len(rows) == 0:
                continue
            pick = rows[np.linspace(0, len(rows) - 1, min(objects, len(rows))).round()
                        .astype(int)]
            sets.append(ValidationSet(f"{folder.name}/{source}", folder.name, arrays,
                                      np.unique(pick)))
    return sets


@torch.no_grad()
def validate(model, arrays: dict, index: np.ndarray, n_points: int, batch_size: int = 64,
             device: torch.device = torch.device("cpu"), precision: str = "fp32") -> dict:
    """The NOCS summary (`perception.metrics.nocs.summarise`) of the network alone on the
    samples ``index`` of ``arrays`` (points subsampled with a fixed seed)."""
    model.eval()
    rng = np.random.default_rng(0)
    results = []
    for start in range(0, len(index), batch_size):
        rows = index[start:start + batch_size]
        batch = make_batch(arrays, rows, n_points, rng)
        with autocast(device, precision):
            out = model(*(batch[k].to(device) for k in ("points", "rgb", "pixel_index")))
        out = out.float().to("cpu")
        for i, k in enumerate(rows):
            results.append(evaluate_object(
                CATEGORIES[int(arrays["category"][k])],
                (out.R[i].numpy(), out.t[i].numpy(), out.size[i].numpy()),
                (arrays["R"][k], arrays["t"][k], arrays["size"][k]),
                bool(arrays["handle_visible"][k])))
    model.train()
    return summarise(results)


def folder_scores(means: dict[str, dict], metric: str) -> dict[str, float]:
    """``metric`` per val folder, averaged over its sets (``means``: set name -> the mean row
    of its summary)."""
    by_folder: dict[str, list[float]] = {}
    for name, mean in means.items():
        by_folder.setdefault(name.split("/")[0], []).append(float(mean[metric]))
    return {folder: float(np.mean(values)) for folder, values in by_folder.items()}


def beats(scores: dict[str, float], reference: dict[str, float], select: SelectConfig) -> bool:
    """Whether ``scores`` beat ``reference`` (folder -> score) by the rule of ``select``; a
    folder the scores lack fails, one the reference lacks is not compared."""
    if select.primary not in scores:
        return False
    if select.primary in reference and scores[select.primary] <= reference[select.primary]:
        return False
    if select.guard in reference and \
            scores.get(select.guard, -np.inf) < reference[select.guard] - select.tolerance:
        return False
    return True


class BestTracker:
    """``RUN/best.json``: the reference scores, the best candidate so far and the rule."""

    def __init__(self, run: Path, select: SelectConfig):
        self.path = run / "best.json"
        self.select = select
        self.state = json.loads(self.path.read_text()) if self.path.exists() else \
            {"select": asdict(select), "reference": None, "best": None}
        if self.state["select"] != asdict(select):
            raise ValueError(f"{self.path} was chosen by {self.state['select']}, not"
                             f" {asdict(select)}: the rule is fixed for a run's life")

    @property
    def has_reference(self) -> bool:
        return self.state["reference"] is not None

    def set_reference(self, step: int, scores: dict[str, float]) -> None:
        self.state["reference"] = {"step": step, "scores": scores}
        self._write()

    def offer(self, step: int, samples: int, scores: dict[str, float]) -> bool:
        """Records a low point's ``scores``; True when they are the new best."""
        reference = self.state["reference"]["scores"] if self.has_reference else {}
        best = self.state["best"]
        if not beats(scores, reference, self.select):
            return False
        if best is not None and scores[self.select.primary] <= \
                best["scores"][self.select.primary]:
            return False
        self.state["best"] = {"step": step, "samples": samples, "scores": scores}
        self._write()
        return True

    def _write(self) -> None:
        atomic_write_text(self.path, json.dumps(self.state, indent=1))
