"""Rendered training data for the pose network: per-object samples in resumable shards.

Shard ``k`` of a folder holds the objects seen in frames ``[k F, (k+1) F)``
(`perception.shards`: frames are functions of their index, shards whole or
absent, a rerun writes the same bytes).

An object is stored once per mask source: the renderer's mask as it is, and
(``masks="detector"`` or ``"both"``) the shipped detector's mask of it, trimmed
for pose as the estimator's caller trims it (`perception.estimation.masks.trim_masks`),
with whatever of a neighbour or the table the detector gave it. Every sample
carries its frame's table normal (``up``, camera frame), its layout and its mask
source, so that training can weight tilted objects and the layouts by what they
are rather than guess it.
"""

from __future__ import annotations

import functools
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from perception.pose.preprocess import InvalidObject, prepare_object
from perception.shards import (
    BadShard,
    frame_seed,
    iter_frames,
    open_data_folder,
    render_missing_shards,
    savez_fixed,
    shard_frames,
    shard_path,
)
from perception.types import Detection
from scenes.errors import UserError
from scenes.files import atomic_write
from scenes.instance import category_id
from scenes.registry import spec
from sim.parallel import Parallelism

FORMAT_VERSION = 2
ARRAYS = ("points", "rgb", "pixel_index", "nocs", "R", "t", "size", "category", "symmetric",
          "handle_visible", "frame", "object_id", "instance_seed", "up", "layout",
          "mask_source")
LAYOUTS = ("spread", "packed", "pile")
"""Scene layouts, in the order of the ``layout`` array's codes."""
MASK_SOURCES = ("renderer", "detector")
"""Where a sample's mask came from, in the order of the ``mask_source`` array's codes."""
TILTED_DEG = 30.0
"""An object whose up axis (canonical y) is more than this from the table's normal is
tilted: lying, leaning or upturned."""


@dataclass(frozen=True)
class GenConfig:
    """What `generate` renders."""

    split: str = "train"
    """Instance and scene seeds to draw from: train, val or test."""
    frames: int = 1000
    """Number of rendered frames (views)."""
    views_per_scene: int = 4
    """Camera viewpoints rendered per built scene (building costs more than rendering)."""
    frames_per_shard: int = 64
    """Frames per shard file: the unit of resumption."""
    max_objects: int = 6
    """Scenes hold 1 to this many objects."""
    n_points: int = 1024
    """Depth points sampled per object."""
    crop_size: int = 64
    """Side (px) of the square RGB crop stored per object."""
    depth_noise: bool = True
    """Apply the sensor models (depth noise, RGB exposure and noise)."""
    textures: bool = True
    """Textured objects, tables and floors (off: flat colours)."""
    layout: str = "spread"
    """Scene layout: spread, packed, pile, or mix (each scene draws one: half spread, a
    quarter packed, a quarter pile)."""
    min_points: int = 64
    """Objects with fewer valid depth pixels (mostly hidden) are left out of the data."""
    masks: str = "renderer"
    """Mask sources stored per object: renderer, detector (the shipped detector's masks,
    trimmed for pose), or both (two samples of each object the detector finds)."""
    min_score: float = 0.3
    """Detections scoring less are not stored (what a pick acts on: the same floor)."""
    min_overlap: float = 0.5
    """A detection is labelled with the object holding at least this share of its mask;
    one that no object holds so much of is not stored."""


def generate(config: GenConfig, out: str | Path, progress: bool = True,
             parallelism: Parallelism = Parallelism()) -> list[Path]:
    """Renders ``config.frames`` frames into shards under ``out``, skipping complete shards.

    With ``parallelism`` the shards are rendered by Ray workers; every shard is a
    function of its frame indices alone, so the files are the same whoever renders them.
    """
    out = open_data_folder(out, {"format": FORMAT_VERSION, **asdict(config)})
    paths = [shard_path(out, k) for k in range(-(-config.frames // config.frames_per_shard))]
    render_missing_shards(render_shard, config, out, paths, _shard_complete,
                          f"gen-data {config.split}", progress, parallelism)
    return paths


def render_shard(config: GenConfig, out: str, k: int) -> int:
    """Renders shard ``k`` of ``config`` into ``out`` (atomically); returns its samples."""
    if config.masks not in ("renderer", "detector", "both"):
        raise UserError(f"masks must be renderer, detector or both, got {config.masks!r}")
    rows: dict[str, list] = {name: [] for name in ARRAYS}
    samples = 0
    detector = _shipped_detector() if config.masks != "renderer" else None
    for frame, world, view in iter_frames(config.split, shard_frames(config, k),
                                          config.views_per_scene, config.max_objects,
                                          config.depth_noise, config.textures, config.layout):
        rng = np.random.default_rng(frame_seed(config.split, frame) + 1)
        masks = {} if config.masks == "detector" else \
            {obj.id: view.mask(obj.id) for obj in world.objects}
        samples += _collect(rows, world, view, frame, config, masks, "renderer", rng)
        if detector is not None:
            samples += _collect(rows, world, view, frame, config,
                                detector_masks(detector, view, config), "detector", rng)
    _write_shard(shard_path(Path(out), k), rows)
    return samples


@functools.cache
def _shipped_detector():
    """The shipped detector, loaded once per process (a Ray worker renders many shards)."""
    from perception.detector.instances import InstanceDetector

    return InstanceDetector.from_checkpoint(None)


def detector_masks(detector, view, config: GenConfig) -> dict[int, np.ndarray]:
    """The detector's masks of one view, trimmed for pose, by the id of the object each one
    is (the object holding at least ``config.min_overlap`` of the mask; the highest-scoring
    detection of an object when two find it). The labels read the renderer's instance
    map, as a pick's scoring does; the masks themselves never do."""
    from perception.estimation.masks import trim_masks

    by_object: dict[int, Detection] = {}
    for det in detector.detect(view.rgb, view.depth):  # highest score first
        if det.score < config.min_score:
            continue
        ids, counts = np.unique(view.instances[det.mask], return_counts=True)
        owner = int(ids[counts.argmax()])
        if owner >= 0 and counts.max() >= config.min_overlap * det.mask.sum() \
                and owner not in by_object:
            by_object[owner] = det
    if not by_object:
        return {}
    _, for_pose = trim_masks(list(by_object.values()), view.depth, view.K)
    return {i: d.mask for i, d in zip(by_object, for_pose, strict=True)}


def _collect(rows, world, view, frame: int, config: GenConfig, masks: dict[int, np.ndarray],
             source: str, rng) -> int:
    """Appends the objects of one view that ``masks`` (object id -> (H, W) bool) show well
    enough; returns how many."""
    T_cam_world = np.linalg.inv(view.T_world_cam)
    up = T_cam_world[:3, 2]  # the world's z, the table's normal, in the camera frame
    layout = LAYOUTS.index(world.layout)
    added = 0
    for obj in world.objects:
        mask = masks.get(obj.id)
        if mask is None or int((mask & (view.depth > 0)).sum()) < config.min_points:
            continue
        try:
            sample = prepare_object(view.rgb, view.depth, view.K, mask, config.n_points,
                                    config.crop_size, rng)
        except InvalidObject:
            continue
        T = T_cam_world @ world.T_world_obj(obj)
        R, t, size = T[:3, :3], T[:3, 3], obj.instance.size
        nocs = (sample.points - t) @ R / np.linalg.norm(size)
        for name, value in (("points", sample.points), ("rgb", sample.rgb),
                            ("pixel_index", sample.pixel_index.astype(np.int32)),
                            ("nocs", nocs.astype(np.float16)), ("R", R), ("t", t),
                            ("size", size), ("category", category_id(obj.category)),
                            ("symmetric", spec(obj.category).symmetric),
                            ("handle_visible", view.handle_visible.get(obj.id, False)),
                            ("frame", frame), ("object_id", obj.id),
                            ("instance_seed", obj.placement.instance_seed), ("up", up),
                            ("layout", layout), ("mask_source", MASK_SOURCES.index(source))):
            rows[name].append(value)
        added += 1
    return added


def _write_shard(path: Path, rows: dict[str, list]) -> None:
    dtypes = {"points": np.float32, "rgb": np.uint8, "pixel_index": np.int32,
              "nocs": np.float16, "R": np.float32, "t": np.float32, "size": np.float32,
              "category": np.int8, "symmetric": bool, "handle_visible": bool, "frame": np.int32,
              "object_id": np.int16, "instance_seed": np.int64, "up": np.float32,
              "layout": np.int8, "mask_source": np.int8}
    arrays = {name: np.asarray(rows[name], dtype=dtypes[name]) for name in ARRAYS}
    atomic_write(path, lambda tmp: savez_fixed(tmp, arrays))


def _shard_complete(path: Path) -> bool:
    if not path.exists():
        return False
    try:
        load_shard(path)
        return True
    except BadShard:
        return False


def load_shard(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of one shard; raises `BadShard` naming the file when it is damaged."""
    path = Path(path)
    try:
        with np.load(path) as data:
            missing = [name for name in ARRAYS if name not in data.files]
            if missing:
                raise BadShard(f"shard {path} lacks {', '.join(missing)}: it was written by an"
                               f" older gen-data (format {FORMAT_VERSION - 1}); regenerate it")
            arrays = {name: data[name] for name in ARRAYS}
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError) as err:
        raise BadShard(f"shard {path} is cut off or corrupted ({err}); delete it and rerun"
                       " gen-data, which regenerates missing shards") from err
    n = len(arrays["points"])
    if any(len(a) != n for a in arrays.values()):
        raise BadShard(f"shard {path} holds arrays of different lengths; delete it and rerun")
    return arrays


def load_split(folder: str | Path) -> dict[str, np.ndarray]:
    """All shards of a gen-data folder concatenated, in shard order."""
    folder = Path(folder)
    paths = sorted(folder.glob("shard_*.npz"))
    if not paths:
        raise BadShard(f"no shards in {folder}; write them with `inkl-grasp gen-data --out`")
    shards = [load_shard(p) for p in paths]
    return {name: np.concatenate([s[name] for s in shards]) for name in ARRAYS}


def tilted_mask(arrays: dict[str, np.ndarray], degrees: float = TILTED_DEG) -> np.ndarray:
    """(N,) bool: the samples whose up axis (canonical y) is more than ``degrees`` from their
    frame's table normal (``up``): lying, leaning or upturned, whatever the category."""
    y_axes = arrays["R"][:, :, 1]
    return np.einsum("ni,ni->n", y_axes, arrays["up"]) < np.cos(np.radians(degrees))
