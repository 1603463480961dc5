"""Rendered frames for training the instance detector, in resumable shards.

The pose network learns from per-object samples (`perception.training.data`); the
detector learns from whole frames: the RGB-D image it will see and, per
pixel, which object and which category is there. Frames are stored at the
detector's input resolution (`perception.detector.net.downsample`), so what
it trains on is exactly what it is fed at run time.

Frames come from the same scenes, looks and sensor models as the pose data
(`perception.training.data.iter_frames`), with one difference in viewpoints: a share
of them are the demo's own camera (jittered), so the view `pick` and `view`
perceive is not a rare one. Shard ``k`` holds frames ``[k F, (k+1) F)``; a
shard is written whole or not at all, and a rerun skips complete shards.
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from perception.shards import (
    BadShard,
    iter_frames,
    open_data_folder,
    render_missing_shards,
    savez_fixed,
    shard_frames,
)
from scenes.files import atomic_write
from scenes.instance import category_id
from sim.parallel import Parallelism

FORMAT = "detector-frames-1"
ARRAYS = ("rgb", "depth", "instances", "semantic", "frame")
DEMO_VIEW_SHARE = 0.35
"""Share of frames seen from the demo camera (jittered) instead of a random viewpoint."""


@dataclass(frozen=True)
class DetectorDataConfig:
    """What `generate_detector_frames` renders."""

    split: str = "train"
    """Instance and scene seeds to draw from: train, val or test."""
    frames: int = 3200
    """Number of rendered frames."""
    views_per_scene: int = 4
    """Camera viewpoints per built scene."""
    frames_per_shard: int = 64
    """Frames per shard file: the unit of resumption."""
    max_objects: int = 10
    """Scenes hold 1 to this many objects."""
    layout: str = "mix"
    """Scene layout: spread, packed, pile or mix."""
    depth_noise: bool = True
    """Apply the sensor models (depth noise, RGB exposure and noise)."""
    textures: bool = True
    """Textured objects, tables and floors."""
    first_frame: int = 0
    """Index of the first frame: a folder that adds to another starts past its last frame, so
    that its scenes (seeded by frame index) are new ones."""
    foreign_share: float = 0.0
    """Share of the objects in looks unlike the procedural textures (labels, photo-like
    prints, logos: `scenes.foreign_looks`)."""


def detector_viewpoint(rng: np.random.Generator) -> np.ndarray:
    """T_world_cam: the demo camera jittered by a few cm (`DEMO_VIEW_SHARE` of the time),
    else a random view of the pick area (`sim.camera.random_viewpoint`)."""
    from sim.camera import CameraConfig, look_at, random_viewpoint

    if rng.random() >= DEMO_VIEW_SHARE:
        return random_viewpoint(rng)
    cam = CameraConfig()
    return look_at(np.add(cam.eye, rng.uniform(-0.06, 0.06, 3)),
                   np.add(cam.target, rng.uniform(-0.04, 0.04, 3)))


def shard_path(out: Path, index: int) -> Path:
    return out / f"frames_{index:05d}.npz"


def generate_detector_frames(config: DetectorDataConfig, out: str | Path, progress: bool = True,
                             parallelism: Parallelism = Parallelism()) -> list[Path]:
    """Renders ``config.frames`` frames into shards under ``out``, skipping complete ones."""
    meta = {"format": FORMAT, **asdict(config)}
    for option in ("first_frame", "foreign_share"):  # folders written before these options
        if not meta[option]:
            del meta[option]
    out = open_data_folder(out, meta)
    paths = [shard_path(out, k) for k in range(-(-config.frames // config.frames_per_shard))]
    render_missing_shards(render_detector_shard, config, out, paths, _complete,
                          f"gen-data detector {config.split}", progress, parallelism)
    return paths


def render_detector_shard(config: DetectorDataConfig, out: str, k: int) -> int:
    """Renders shard ``k`` into ``out`` (atomically); returns its frame count."""
    from perception.detector.net import downsample

    rows: dict[str, list] = {name: [] for name in ARRAYS}
    local = shard_frames(config, k)
    frames = range(config.first_frame + local.start, config.first_frame + local.stop)
    for frame, world, view in iter_frames(config.split, frames,
                                          config.views_per_scene, config.max_objects,
                                          config.depth_noise, config.textures, config.layout,
                                          viewpoint=detector_viewpoint,
                                          foreign_share=config.foreign_share):
        rgb, depth = downsample(view.rgb, view.depth)
        instances = view.instances[::2, ::2]
        semantic = np.zeros(instances.shape, np.uint8)
        for obj in world.objects:
            semantic[instances == obj.id] = category_id(obj.category) + 1
        rows["rgb"].append(rgb)
        rows["depth"].append(depth.astype(np.float16))
        rows["instances"].append((instances + 1).astype(np.uint8))
        rows["semantic"].append(semantic)
        rows["frame"].append(frame)
    arrays = {name: np.stack(rows[name]) for name in ARRAYS}
    atomic_write(shard_path(Path(out), k), lambda tmp: savez_fixed(tmp, arrays))
    return len(rows["frame"])


def _complete(path: Path) -> bool:
    try:
        load_detector_shard(path)
        return True
    except (BadShard, FileNotFoundError):
        return False


def load_detector_shard(path: str | Path, names: tuple[str, ...] = ARRAYS
                        ) -> dict[str, np.ndarray]:
    """The arrays ``names`` of one shard (only those are read): rgb (F, h, w, 3) uint8, depth
    (F, h, w) float16 metres, instances (F, h, w) uint8 (object id + 1, 0 = none), semantic
    (F, h, w) uint8 (category id + 1, 0 = background), frame (F,); `BadShard` when it is
    damaged."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(path)
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in names}
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError) as err:
        raise BadShard(f"shard {path} is cut off or corrupted ({err}); delete it and rerun"
                       " gen-data --target detector") from err
    if len({len(a) for a in arrays.values()}) != 1:
        raise BadShard(f"shard {path} holds arrays of different lengths; delete it and rerun")
    return arrays


def load_detector_frames(folders: str | Path | Sequence[str | Path],
                         names: tuple[str, ...] = ARRAYS) -> dict[str, np.ndarray]:
    """Every shard of a detector-frames folder (or of several, one after another),
    concatenated in shard order; only the arrays ``names`` are read.

    The arrays are allocated once, from the shards' frame counts, and each shard is copied
    in as it is read: 16,000 frames are 8.6 GB, which `np.concatenate` of the shards would
    hold twice at its peak."""
    paths = []
    for folder in [folders] if isinstance(folders, str | Path) else folders:
        found = sorted(Path(folder).glob("frames_*.npz"))
        if not found:
            raise BadShard(f"no detector frames in {folder}; write them with"
                           " `inkl-grasp gen-data --target detector --out`")
        paths += found
    counts = [len(load_detector_shard(p, ("frame",))["frame"]) for p in paths]
    arrays: dict[str, np.ndarray] = {}
    start = 0
    for path, count in zip(paths, counts, strict=True):
        shard = load_detector_shard(path, names)
        if not arrays:
            arrays = {name: np.empty((sum(counts),) + a.shape[1:], a.dtype)
                      for name, a in shard.items()}
        for name, a in shard.items():
            if a.shape != (count,) + arrays[name].shape[1:]:
                raise BadShard(f"shard {path}: {name} of shape {a.shape}, where {count}"
                               f" frames of {arrays[name].shape[1:]} (the first shard's) were"
                               " expected; render a training set at one resolution")
            arrays[name][start:start + count] = a
        start += count
    return arrays
