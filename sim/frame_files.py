"""Writes the rendered-frame files of docs/design.md: rgb.png, depth.npy, instances.png, scene.json.

- ``rgb.png``: 8-bit RGB.
- ``depth.npy``: float32 (H, W) planar depth in metres, 0 = no return.
- ``instances.png``: 16-bit PNG, pixel = object id + 1, 0 = background.
- ``scene.json``: camera (K, OpenCV T_world_cam, size) and objects with their
  poses in the world and in the camera frame.

`perception.frames.read_frame_folder` reads them back, checked.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from scenes.files import atomic_write, atomic_write_text, ensure_writable_dir
from sim.render import Frame
from sim.world import World


def scene_record(world: World, frame: Frame) -> dict:
    """The scene.json content of ``frame``, rendered from ``world``'s current state."""
    T_cam_world = np.linalg.inv(frame.T_world_cam)
    objects = []
    for obj in world.objects:
        T_world_obj = world.T_world_obj(obj)
        T_cam_obj = T_cam_world @ T_world_obj
        objects.append({
            "id": obj.id,
            "category": obj.category,
            "instance_seed": obj.placement.instance_seed,
            "size": obj.instance.size.tolist(),
            "T_world_obj": T_world_obj.tolist(),
            "R_cam": T_cam_obj[:3, :3].tolist(),
            "t_cam": T_cam_obj[:3, 3].tolist(),
            "handle_visible": bool(frame.handle_visible.get(obj.id, False)),
            "lying": obj.placement.lying,
        })
    h, w = frame.depth.shape
    return {"camera": {"K": frame.K.tolist(), "T_world_cam": frame.T_world_cam.tolist(),
                       "width": w, "height": h},
            "objects": objects}


def save_frame(out_dir: str | Path, world: World, frame: Frame, extra: dict | None = None
               ) -> Path:
    """Writes the four frame files into ``out_dir``, each atomically; ``extra`` keys join
    scene.json (e.g. how the world looked and was sensed)."""
    out = ensure_writable_dir(out_dir)
    atomic_write(out / "rgb.png", lambda p: Image.fromarray(frame.rgb).save(p))
    atomic_write(out / "depth.npy", lambda p: np.save(p, frame.depth.astype(np.float32)))
    ids = (frame.instances + 1).astype(np.uint16)
    atomic_write(out / "instances.png", lambda p: Image.fromarray(ids).save(p))
    record = {**scene_record(world, frame), **(extra or {})}
    atomic_write_text(out / "scene.json", json.dumps(record, indent=1))
    return out
