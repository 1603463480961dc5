"""Perception's inputs, checked: an RGB-D frame in memory, and a frame folder on disk.

The one place that says what a frame must be (docs/design.md, "Perception API"
and "Files"), used by `PoseEstimator.estimate`, the geometric baseline and
every command that reads frame folders:

- ``rgb``: uint8 (H, W, 3).
- ``depth``: float32 (H, W) planar depth in metres, 0 where there is no
  return; no negative values; at least one return; the median return
  between 5 cm and 20 m, so depth in millimetres (or centimetres) is
  refused with a hint rather than estimated a kilometre away. NaN or inf
  pixels are allowed and spoil only the objects they fall on.
- ``K``: finite (3, 3) with positive focal lengths, the principal point
  inside the image and the last row (0, 0, 1).
- A frame folder adds: every file present and decodable, sizes that agree
  with each other and with ``scene.json``'s camera, object ids that are
  unique non-negative integers, known categories, and an ``instances.png``
  that holds no id ``scene.json`` does not list. A folder without
  ``instances.png`` is a camera's frame: its masks must come from the
  detector, and ``scene.json`` needs only the camera.

Anything else raises `BadFrame` with a message that names the array or the
file, what it got and what to do.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.types import Detection
from scenes.errors import UserError
from scenes.instance import UnknownCategory, check_category

FRAME_FILES = ("rgb.png", "depth.npy", "instances.png", "scene.json")
CAMERA_FRAME_FILES = ("rgb.png", "depth.npy", "scene.json")
"""What a frame needs when its masks come from the detector (scene.json: the camera)."""
PLAUSIBLE_DEPTH_M = (0.05, 20.0)
"""Range (m) the median depth return of a frame must fall in."""


class BadFrame(UserError, ValueError):
    """A frame that breaks the perception API or the frame-file format; the message says how."""


def check_rgbd(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray) -> None:
    """Raises `BadFrame` naming the array when (rgb, depth, K) cannot be a camera's frame.

    Args:
        rgb: (H, W, 3) uint8.
        depth: (H, W) float32 metres, 0 = no return.
        K: (3, 3) intrinsics (OpenCV convention).
    """
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
            or rgb.shape[2] != 3:
        raise BadFrame(f"rgb must be uint8 (H, W, 3), got {_describe(rgb)}")
    if not isinstance(depth, np.ndarray) or depth.dtype != np.float32 \
            or depth.shape != rgb.shape[:2]:
        raise BadFrame(f"depth must be float32 {rgb.shape[:2]} metres, got {_describe(depth)}")
    check_depth_values(depth)
    check_intrinsics(K, width=rgb.shape[1], height=rgb.shape[0])


def check_depth_values(depth: np.ndarray, name: str = "depth") -> None:
    """Depth in metres: no negative values, some returns, a plausible median."""
    finite = depth[np.isfinite(depth)]
    if (finite < 0).any():
        raise BadFrame(f"{name} has {int((finite < 0).sum())} negative values; depth is planar z"
                       " in metres, 0 where there is no return")
    returns = finite[finite > 0]
    if returns.size == 0:
        raise BadFrame(f"{name} holds no depth return (every pixel is 0, NaN or inf)")
    median = float(np.median(returns))
    lo, hi = PLAUSIBLE_DEPTH_M
    if not lo <= median <= hi:
        hint = ("; it looks like millimetres: divide by 1000" if 50 <= median <= 20_000
                else "; it looks like centimetres: divide by 100" if 5 <= median < 50 else "")
        raise BadFrame(f"{name}'s median return is {median:g}, outside {lo}-{hi} m{hint}")


def check_intrinsics(K, width: int, height: int) -> np.ndarray:
    """``K`` as a float (3, 3) array, or `BadFrame` saying why it is no camera's."""
    try:
        K = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError):
        raise BadFrame(f"K must be a (3, 3) matrix of numbers, got {K!r:.60}") from None
    if K.shape != (3, 3):
        raise BadFrame(f"K must be (3, 3), got shape {K.shape}")
    if not np.all(np.isfinite(K)):
        raise BadFrame(f"K holds NaN or inf: {K.round(3).tolist()}")
    if not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
        raise BadFrame("K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got"
                       f" {K.round(3).tolist()}")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise BadFrame(f"K's focal lengths must be positive, got fx={K[0, 0]:g}, fy={K[1, 1]:g}")
    if not (0 <= K[0, 2] < width and 0 <= K[1, 2] < height):
        raise BadFrame(f"K's principal point ({K[0, 2]:g}, {K[1, 2]:g}) is outside the"
                       f" {width}x{height} image")
    return K


def check_detection_categories(detections: list[Detection]) -> None:
    """Every detection names one of the six categories (`UnknownCategory` otherwise)."""
    for det in detections:
        check_category(det.category)


def _describe(a) -> str:
    if isinstance(a, np.ndarray):
        return f"{a.dtype} {a.shape}"
    return type(a).__name__


@dataclass
class FrameFolder:
    """A frame read back from its files, checked."""

    rgb: np.ndarray
    """(H, W, 3) uint8."""
    depth: np.ndarray
    """(H, W) float32 metres."""
    instances: np.ndarray | None
    """(H, W) int32 object id, -1 = background; None when the folder has no instances.png."""
    K: np.ndarray
    """(3, 3) intrinsics."""
    scene: dict
    """scene.json as read."""

    @property
    def objects(self) -> list[dict]:
        """scene.json's objects (each with a unique int ``id`` and a known ``category``)."""
        return self.scene["objects"]

    def detections(self) -> list[Detection]:
        """One detection per scene object, from the instance masks (labelled: the renderer's)."""
        if self.instances is None:
            raise BadFrame("this frame folder has no instances.png: take its masks from the"
                           " detector (--masks detector)")
        return [Detection(self.instances == o["id"], o["category"]) for o in self.objects]


def read_frame_folder(folder: str | Path) -> FrameFolder:
    """Reads and checks a frame folder written by `inkl-grasp render` (or by hand in the same
    format); raises `BadFrame` naming the first problem."""
    folder = Path(folder)
    if not folder.is_dir():
        raise BadFrame(f"frame folder {folder} does not exist; write one with"
                       " `inkl-grasp render --out DIR`")
    missing = [f for f in CAMERA_FRAME_FILES if not (folder / f).is_file()]
    if missing:
        raise BadFrame(f"frame folder {folder} lacks {', '.join(missing)};"
                       " write one with `inkl-grasp render --out DIR`")
    has_instances = (folder / "instances.png").is_file()
    scene = _read_scene(folder / "scene.json", objects_required=has_instances)
    rgb = _read_rgb(folder / "rgb.png")
    depth = _read_depth(folder / "depth.npy")
    instances = _read_instances(folder / "instances.png") if has_instances else None
    camera = scene["camera"]
    want = (camera["height"], camera["width"])
    shapes = [("rgb.png", rgb.shape[:2]), ("depth.npy", depth.shape)]
    if instances is not None:
        shapes.append(("instances.png", instances.shape))
    for name, shape in shapes:
        if shape != want:
            raise BadFrame(f"{folder / name} is {shape[1]}x{shape[0]} but scene.json's camera"
                           f" is {want[1]}x{want[0]}")
    check_depth_values(depth, str(folder / "depth.npy"))
    try:
        K = check_intrinsics(camera["K"], *want[::-1])
    except BadFrame as err:
        raise BadFrame(f"{folder / 'scene.json'}: camera {err}") from None
    ids = {o["id"] for o in scene["objects"]}
    stray = [] if instances is None else \
        sorted(set(np.unique(instances[instances >= 0]).tolist()) - ids)
    if stray:
        raise BadFrame(f"{folder / 'instances.png'} holds object ids {stray[:5]} that"
                       f" scene.json does not list (pixel = id + 1, 0 = background)")
    return FrameFolder(rgb, depth, instances, K, scene)


def _read_scene(path: Path, objects_required: bool = True) -> dict:
    try:
        scene = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BadFrame(f"{path} is not valid JSON ({err})") from None
    camera = scene.get("camera") if isinstance(scene, dict) else None
    if not isinstance(camera, dict) or not {"K", "width", "height"} <= set(camera):
        raise BadFrame(f"{path} needs a 'camera' with 'K', 'width' and 'height'")
    for key in ("width", "height"):
        if not _is_int(camera[key]) or camera[key] < 1:
            raise BadFrame(f"{path}: camera '{key}' must be a positive integer, got"
                           f" {camera[key]!r}")
    if not objects_required:
        scene.setdefault("objects", [])
    objects = scene.get("objects")
    if not isinstance(objects, list):
        raise BadFrame(f"{path} needs a list under 'objects'")
    seen = set()
    for k, o in enumerate(objects):
        if not isinstance(o, dict) or not _is_int(o.get("id")) or o["id"] < 0:
            raise BadFrame(f"{path}: object {k} needs a non-negative integer 'id'")
        if o["id"] in seen:
            raise BadFrame(f"{path}: object id {o['id']} appears twice; ids must be unique")
        seen.add(o["id"])
        try:
            check_category(o.get("category"))
        except UnknownCategory as err:
            raise BadFrame(f"{path}: object {o['id']}: {err}") from None
    return scene


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"
"""The IEND chunk every complete PNG ends with."""


def _open_png(path: Path):
    from PIL import Image, UnidentifiedImageError

    data = path.read_bytes()
    try:
        image = Image.open(io.BytesIO(data))
        image.load()
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as err:
        raise BadFrame(f"{path} cannot be read as an image ({err})") from None
    # A PNG cut short inside its last chunks still decodes to a full-size image.
    if image.format == "PNG" and not data.endswith(PNG_END):
        raise BadFrame(f"{path} is cut short (no PNG end marker): it was not completely"
                       " written; render the frame again")
    return image


def _read_rgb(path: Path) -> np.ndarray:
    image = _open_png(path)
    if image.mode not in ("RGB", "RGBA"):
        raise BadFrame(f"{path} must be an 8-bit RGB image, got mode {image.mode}")
    return np.asarray(image.convert("RGB"))


def _read_instances(path: Path) -> np.ndarray:
    image = _open_png(path)
    if image.mode not in ("I;16", "I;16B", "I;16L", "I", "L"):
        raise BadFrame(f"{path} must be a single-channel 16-bit id image (pixel = object id"
                       f" + 1), got mode {image.mode}")
    return np.asarray(image).astype(np.int32) - 1


def _read_depth(path: Path) -> np.ndarray:
    try:
        depth = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as err:
        raise BadFrame(f"{path} cannot be read as a .npy array ({err})") from None
    if not isinstance(depth, np.ndarray) or depth.ndim != 2:
        raise BadFrame(f"{path} must hold a 2-D depth image, got {_describe(depth)}")
    if depth.dtype.kind != "f":
        hint = (" (integer depth is usually millimetres: save depth / 1000 as float32)"
                if depth.dtype.kind in "iu" else "")
        raise BadFrame(f"{path} must be float32 metres, got {depth.dtype}{hint}")
    return depth.astype(np.float32)
