"""Rendered training data: per-object samples in compressed, resumable shards.

Shard ``k`` of a split holds the objects seen in frames ``[k F, (k+1) F)``,
where F is ``frames_per_shard``; each frame is a deterministic function of its
index (scene seed, camera, lights, noise), so generation resumes by skipping
shards that are already complete, and a rerun writes the same data. A shard is
written to a temporary file and renamed: it is either whole or absent.

An object is stored once per mask source: the renderer's mask as it is, and
(``masks="detector"`` or ``"both"``) the shipped detector's mask of it, trimmed
for pose as the estimator's caller trims it (`perception.pose_masks.trim_masks`),
with whatever of a neighbour or the table the detector gave it. Every sample
carries its frame's table normal (``up``, camera frame), its layout and its mask
source, so that training can weight tilted objects and the layouts by what they
are rather than guess it.
"""

from __future__ import annotations

import functools
import json
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from perception.preprocess import InvalidObject, prepare_object
from perception.types import Detection
from scenes.errors import UserError
from scenes.files import atomic_write, atomic_write_text, ensure_writable_dir
from scenes.instance import SYMMETRIC_CATEGORIES, category_id
from scenes.layout import LayoutError
from sim.parallel import Parallelism, run_tasks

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


class BadShard(UserError, ValueError):
    """A shard that is cut off, corrupted or of another format."""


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


def frame_seed(split: str, frame: int) -> int:
    """Deterministic seed of one frame's randomness (distinct per split)."""
    return int(np.random.SeedSequence([frame, ("train", "val", "test").index(split), 11])
               .generate_state(1)[0])


def shard_path(out: Path, index: int) -> Path:
    return out / f"shard_{index:05d}.npz"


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


def render_missing_shards(render, config, out: Path, paths: list[Path], complete, desc: str,
                          progress: bool, parallelism: Parallelism) -> None:
    """Runs ``render(config, str(out), k)`` for every shard ``k`` whose file in ``paths`` is
    not ``complete``, as tasks (`sim.parallel.run_tasks`); ``config`` has ``frames`` and
    ``frames_per_shard``. The one loop behind both kinds of gen-data."""
    todo = [k for k, path in enumerate(paths) if not complete(path)]
    frames = [len(shard_frames(config, k)) for k in todo]
    run = run_tasks(render, [(config, str(out), k) for k in todo], parallelism, desc=desc,
                    unit="frame", weights=frames, progress=progress)
    if run.retries:
        print(f"gen-data: {run.retries} shard(s) were rendered again after a worker died")


def open_data_folder(out: str | Path, meta: dict) -> Path:
    """``out``, created, with ``meta`` written to its meta.json; `BadShard` when it already
    holds data of other settings (a different frame count is a resumption, not a clash)."""
    out = ensure_writable_dir(out)
    meta_path = out / "meta.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        same = {k: v for k, v in old.items() if k != "frames"} == \
               {k: v for k, v in meta.items() if k != "frames"}
        if not same:
            raise BadShard(f"{out} holds data generated with other settings ({meta_path});"
                           " use another --out")
    atomic_write_text(meta_path, json.dumps(meta, indent=1))
    return out


def shard_frames(config, k: int) -> range:
    """The frame indices of shard ``k`` (``config``: ``frames``, ``frames_per_shard``)."""
    first = k * config.frames_per_shard
    return range(first, min(first + config.frames_per_shard, config.frames))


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
    from perception.detector import InstanceDetector

    return InstanceDetector.from_checkpoint(None)


def detector_masks(detector, view, config: GenConfig) -> dict[int, np.ndarray]:
    """The detector's masks of one view, trimmed for pose, by the id of the object each one
    is (the object holding at least ``config.min_overlap`` of the mask; the highest-scoring
    detection of an object when two find it). The labels read the renderer's instance
    map, as a pick's scoring does; the masks themselves never do."""
    from perception.pose_masks import trim_masks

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


LAYOUT_MIX = (("spread", 0.5), ("packed", 0.25), ("pile", 0.25))
"""The layouts of ``layout="mix"`` and their shares of the scenes."""


def scene_layout(layout: str, rng: np.random.Generator) -> str:
    """The layout of one scene: ``layout`` itself, or drawn from `LAYOUT_MIX` for "mix"."""
    if layout != "mix":
        return layout
    names, shares = zip(*LAYOUT_MIX, strict=True)
    return str(rng.choice(names, p=shares))


def _build(seed: int, n_objects: int, split: str, layout: str, config):
    """The scene of a frame; a pack that does not fit (or a pile that will not settle) is
    built with one object fewer, until one does: data generation never stops on a scene."""
    from sim.world import World

    for n in range(n_objects, 1, -1):
        try:
            return World.from_layout(seed % (1 << 30), n, split=split, layout=layout,
                                     config=config)
        except LayoutError:
            continue
    return World.from_layout(seed % (1 << 30), 1, split=split, layout=layout, config=config)


def iter_frames(split: str, frames: range, views_per_scene: int = 4, max_objects: int = 6,
                sensor: bool = True, textures: bool = True, layout: str = "spread",
                viewpoint=None):
    """Yields (frame index, world, rendered view) for each frame of ``frames``.

    Frames are grouped by ``views_per_scene``: a scene is built (its look:
    table and floor materials, lights, a table tint) at the first frame of
    each group and seen from a viewpoint per frame (``viewpoint(rng)`` -> T_world_cam,
    default `sim.camera.random_viewpoint`), through the sensor models when ``sensor``.
    Everything follows from the frame indices.
    """
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from sim.camera import random_viewpoint
    from sim.render import FrameRenderer
    from sim.sensor import SensorModel
    from sim.world import WorldConfig

    model = SensorModel() if sensor else None
    viewpoint = viewpoint or random_viewpoint
    frame = frames.start
    while frame < frames.stop:
        rng = np.random.default_rng(frame_seed(split, frame))
        n_objects = int(rng.integers(1, max_objects + 1))
        seed = frame_seed(split, frame)
        # Only "mix" draws its layout from rng: single-layout data keeps its frames.
        world = _build(seed, n_objects, split, scene_layout(layout, rng),
                       WorldConfig(textures=textures, look_seed=seed))
        world.randomize_appearance(rng)
        with FrameRenderer(world) as renderer:
            for _ in range(min(views_per_scene, frames.stop - frame)):
                world.set_camera(viewpoint(rng))
                view = renderer.render()
                if model is not None:
                    view = model.apply(view, rng)
                yield frame, world, view
                frame += 1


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
                            ("symmetric", obj.category in SYMMETRIC_CATEGORIES),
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


def savez_fixed(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez_compressed`` with fixed zip timestamps: the same arrays, the same bytes
    (numpy stamps each entry with the time of writing)."""
    import io

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, array in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asanyarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buffer.getvalue())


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


def read_meta(folder: str | Path) -> dict:
    path = Path(folder) / "meta.json"
    if not path.exists():
        raise BadShard(f"{folder} has no meta.json: not a gen-data folder")
    return json.loads(path.read_text())
