"""Rendered frames from seeds, and the resumable shard folders that training data is kept in.

Both kinds of gen-data (pose samples, `perception.training.data`; detector
frames, `perception.detector.data`) render frames that are deterministic
functions of their index (`iter_frames`: scene seed, layout, look, camera,
sensor noise) and keep them in shards of ``frames_per_shard`` frames: shard
``k`` holds frames ``[k F, (k+1) F)``, written to a temporary file and renamed,
so a folder resumes by rendering the shards it lacks, and a rerun writes the
same bytes (`savez_fixed`). Evaluations and benchmarks render their frames
with `iter_frames` too.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from scenes.errors import UserError
from scenes.files import atomic_write_text, ensure_writable_dir
from scenes.layout import LayoutError
from sim.parallel import Parallelism, run_tasks


class BadShard(UserError, ValueError):
    """A shard that is cut off, corrupted or of another format."""


def frame_seed(split: str, frame: int) -> int:
    """Deterministic seed of one frame's randomness (distinct per split)."""
    return int(np.random.SeedSequence([frame, ("train", "val", "test").index(split), 11])
               .generate_state(1)[0])


def shard_path(out: Path, index: int) -> Path:
    return out / f"shard_{index:05d}.npz"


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


LAYOUT_MIX = (("spread", 0.5), ("packed", 0.25), ("pile", 0.25))
"""The layouts of ``layout="mix"`` and their shares of the scenes."""


def scene_layout(layout: str, rng: np.random.Generator) -> str:
    """The layout of one scene: ``layout`` itself, or drawn from `LAYOUT_MIX` for "mix"."""
    if layout != "mix":
        return layout
    names, shares = zip(*LAYOUT_MIX, strict=True)
    return str(rng.choice(names, p=shares))


def build_scene(seed: int, n_objects: int, split: str, layout: str, config):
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
                viewpoint=None, foreign_share: float = 0.0):
    """Yields (frame index, world, rendered view) for each frame of ``frames``.

    Frames are grouped by ``views_per_scene``: a scene is built (its look:
    table and floor materials, lights, a table tint) at the first frame of
    each group and seen from a viewpoint per frame (``viewpoint(rng)`` -> T_world_cam,
    default `sim.camera.random_viewpoint`), through the sensor models when ``sensor``;
    ``foreign_share`` of its objects wear looks unlike the procedural textures
    (`sim.world.WorldConfig.foreign_share`). Everything follows from the frame indices.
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
        world = build_scene(seed, n_objects, split, scene_layout(layout, rng),
                            WorldConfig(textures=textures, look_seed=seed,
                                        foreign_share=foreign_share))
        world.randomize_appearance(rng)
        with FrameRenderer(world) as renderer:
            for _ in range(min(views_per_scene, frames.stop - frame)):
                world.set_camera(viewpoint(rng))
                view = renderer.render()
                if model is not None:
                    view = model.apply(view, rng)
                yield frame, world, view
                frame += 1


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


def read_meta(folder: str | Path) -> dict:
    path = Path(folder) / "meta.json"
    if not path.exists():
        raise BadShard(f"{folder} has no meta.json: not a gen-data folder")
    return json.loads(path.read_text())
