"""Training samples: the shard pool, batches and symmetric rotation targets.

What one training step is fed, apart from the loop that feeds it (`perception.training.train`)
and the perturbations it is fed through (`perception.training.augment`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from perception.pose.geometry import canonical_symmetric_rotation
from perception.shards import BadShard, read_meta
from perception.training.data import load_shard, tilted_mask
from scenes.instance import CATEGORIES
from scenes.registry import spec


class ShardPool:
    """The training samples of one or more gen-data folders in memory, growing as new
    complete shards appear.

    Folders must agree on what a sample is (points and crop size). ``weights`` (one per
    folder, default equal to each folder's sample count) set each folder's share of the
    draws, whatever its size: the layout mix of a run is a setting, not an accident of how
    many frames each folder holds. ``files`` (`loaded`, as a resumed run saved it) are
    loaded first and in that order, so that a resumed run draws the same samples by the
    same indices. Under torchrun a process holds the shards whose index is its rank modulo
    the world size; each folder's shard count must then be a multiple of the world size.
    """

    FRAME_STRIDE = 100_000_000
    """Frame ids of folder k are offset by k times this: frames of two folders stay apart."""

    def __init__(self, folders: str | Path | list, rank: int = 0, world_size: int = 1,
                 weights: list[float] | None = None, files: list[str] | None = None):
        self.folders = [Path(f) for f in (folders if isinstance(folders, list | tuple)
                                           else [folders])]
        if weights is not None and (len(weights) != len(self.folders)
                                    or any(w <= 0 for w in weights)):
            raise BadShard(f"folder weights must be one positive number per folder"
                           f" ({len(self.folders)}), got {list(weights)}")
        self.weights = None if weights is None else [float(w) for w in weights]
        self.meta = read_meta(self.folders[0])
        for folder in self.folders[1:]:
            other = read_meta(folder)
            for key in ("n_points", "crop_size"):
                if other.get(key) != self.meta.get(key):
                    raise BadShard(f"{folder} has {key} {other.get(key)}, {self.folders[0]}"
                                   f" has {self.meta.get(key)}: train on folders of one kind")
        self.rank, self.world_size = rank, world_size
        self.loaded: list[str] = []
        """The shards in the pool, in the order they joined it, as "FOLDER_INDEX/NAME"."""
        self.arrays: dict[str, np.ndarray] = {}
        if world_size > 1:
            for folder in self.folders:
                n = len(list(folder.glob("shard_*.npz")))
                if n % world_size:
                    raise BadShard(f"the {n} shards of {folder} do not split evenly over"
                                   f" {world_size} processes; use a world size that divides"
                                   f" {n}")
        if files:
            missing = [f for f in files if not self._path(f).is_file()]
            if missing:
                raise BadShard(f"{len(missing)} shard(s) this run was trained on are missing"
                               f" (e.g. {self._path(missing[0])}); render them again with"
                               " gen-data and the folder's settings (its meta.json)")
            self._add(list(files))
        self.refresh()
        if not self.arrays:
            raise BadShard(f"no complete shards in {', '.join(map(str, self.folders))} yet")

    def _path(self, token: str) -> Path:
        k, name = token.split("/")
        return self.folders[int(k)] / name

    def refresh(self) -> int:
        """Loads shards not seen yet; returns how many samples were added."""
        seen = set(self.loaded)
        tokens = [f"{k}/{path.name}" for k, folder in enumerate(self.folders)
                  for path in sorted(folder.glob("shard_*.npz"))
                  if int(path.stem.split("_")[1]) % self.world_size == self.rank]
        return self._add([t for t in tokens if t not in seen])

    def _add(self, tokens: list[str]) -> int:
        new = []
        for token in tokens:
            k = int(token.split("/")[0])
            shard = load_shard(self._path(token))
            shard["frame"] = shard["frame"].astype(np.int64) + k * self.FRAME_STRIDE
            shard["folder"] = np.full(len(shard["points"]), k, np.int16)
            new.append(shard)
            self.loaded.append(token)
        if not new:
            return 0
        parts = ([self.arrays] if self.arrays else []) + new
        self.arrays = {k: np.concatenate([p[k] for p in parts]) for k in new[0]}
        self.tilted = tilted_mask(self.arrays)
        self._cumulative = {}  # tilt weight -> cumulative sampling weights
        return sum(len(s["points"]) for s in new)

    def sample(self, n: int, rng: np.random.Generator, tilt_weight: float = 1.0) -> np.ndarray:
        """(n,) sample indices, drawn with replacement: each folder drawn at its weight's
        share, and within it a tilted sample (`perception.training.data.tilted_mask`)
        ``tilt_weight`` times as often as an upright one."""
        if tilt_weight == 1.0 and self.weights is None:
            return rng.integers(0, len(self), n)
        if tilt_weight not in self._cumulative:  # once per pool, not per step
            weight = np.where(self.tilted, tilt_weight, 1.0)
            if self.weights is not None:
                folder = self.arrays["folder"]
                per_folder = np.bincount(folder, weight, minlength=len(self.folders))
                share = np.asarray(self.weights) / np.where(per_folder > 0, per_folder, 1)
                weight = weight * share[folder]
            self._cumulative[tilt_weight] = np.cumsum(weight)
        cumulative = self._cumulative[tilt_weight]
        return np.searchsorted(cumulative, rng.random(n) * cumulative[-1], side="right")

    def shares(self, key: str) -> dict[int, float]:
        """The expected share of draws (at tilt weight 1) by the value of array ``key``
        (``layout``, ``mask_source``, ``folder``): what a run is fed."""
        weight = np.ones(len(self))
        if self.weights is not None:
            folder = self.arrays["folder"]
            per_folder = np.bincount(folder, minlength=len(self.folders))
            weight = (np.asarray(self.weights) / np.maximum(per_folder, 1))[folder]
        values = self.arrays[key]
        return {int(v): float(weight[values == v].sum() / weight.sum())
                for v in np.unique(values)}

    def __len__(self) -> int:
        return len(self.arrays["points"])


def make_batch(arrays: dict[str, np.ndarray], index: np.ndarray, n_points: int,
               rng: np.random.Generator) -> dict[str, torch.Tensor]:
    """Tensors of the samples ``index``, each subsampled to ``n_points`` points."""
    stored = arrays["points"].shape[1]
    pick = np.stack([rng.choice(stored, n_points, replace=False) for _ in index])
    rows = index[:, None]
    return {
        "points": torch.from_numpy(arrays["points"][rows, pick].astype(np.float32)),
        "pixel_index": torch.from_numpy(arrays["pixel_index"][rows, pick].astype(np.int64)),
        "rgb": torch.from_numpy(arrays["rgb"][index]),
        "R": torch.from_numpy(arrays["R"][index].astype(np.float32)),
        "t": torch.from_numpy(arrays["t"][index].astype(np.float32)),
        "size": torch.from_numpy(arrays["size"][index].astype(np.float32)),
        "category": torch.from_numpy(arrays["category"][index].astype(np.int64)),
        "symmetric": torch.from_numpy(arrays["symmetric"][index]),
        "handle_visible": torch.from_numpy(arrays["handle_visible"][index]),
        "up": torch.from_numpy(arrays["up"][index].astype(np.float32)),
    }


def training_target_rotation(batch: dict, R_pred: torch.Tensor) -> torch.Tensor:
    """R with y-symmetric objects (and handle-hidden mugs) turned about y to the
    representative nearest ``R_pred`` (B, 3, 3), so the loss sees only the error
    that the symmetry does not forgive.

    Not the NOCS/SPD fixed choice R[0,2] == R[2,0]: that choice is made for a
    y-up camera; in this OpenCV (y-down) frame an upright object's y axis lies
    near where it is undefined (its defining norm is 0.08-0.46 for upright
    bottles and cans), so the targets' x and z flipped from frame to frame.
    """
    handled = torch.tensor([spec(c).symmetric_without_handle for c in CATEGORIES])
    sym = batch["symmetric"] | (handled[batch["category"]] & ~batch["handle_visible"])
    R = batch["R"].clone()
    if sym.any():
        P = R_pred[sym].detach()
        R[sym] = P @ canonical_symmetric_rotation(P.transpose(1, 2) @ R[sym])
    return R
