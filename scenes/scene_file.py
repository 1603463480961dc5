"""Scene files: a JSON list of objects, procedural instances or a user's meshes.

    {"objects": [
      {"category": "mug", "instance_seed": 2000003},
      {"category": "bottle", "visual": "meshes/bottle.stl", "scale": 0.001,
       "R": [[1, 0, 0], [0, 0, 1], [0, -1, 0]], "t": [0, 0, 0], "mass_kg": 0.3,
       "friction": 0.9, "rgba": [0.2, 0.5, 0.8, 1.0],
       "collision": ["meshes/bottle_hull_0.stl"],
       "placement": {"x": 0.5, "y": 0.1, "yaw": 0.4}}
    ]}

A user mesh maps into the canonical NOCS frame of DESIGN.md (+y up, mug handle
toward +x, camera lens toward +z) by p_canonical = R (scale p_file) + t; the
box centre of the result becomes the origin and its extents the size.
Collision is the given convex pieces (same transform), or else a convex
decomposition (coacd) computed once and cached by the visual file's content
hash. A placement (x, y, yaw; upright) is optional: objects without one are
placed by the layout sampler, from ``--seed``. Paths are relative to the file.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from scenes.errors import UserError
from scenes.instance import ObjectInstance, Part, Primitive, centred, check_category
from scenes.layout import MAX_OBJECTS, PickArea, Placement, place
from scenes.registry import make_instance

USER_MESH_SEED = -1
"""instance_seed recorded for a user mesh (it is not drawn from a seed)."""
TABLE_LIMIT_M = 0.6
"""Largest footprint extent of an object (m) that still fits the pick area."""
_FIELDS = {"category", "instance_seed", "visual", "collision", "scale", "R", "t", "mass_kg",
           "friction", "rgba", "placement"}


class SceneFileError(UserError, ValueError):
    """A scene file that cannot be used; the message names the object and the field."""


@dataclass
class SceneObjectSpec:
    """One validated object of a scene file."""

    instance: ObjectInstance
    placement: Placement | None
    """Given placement (upright, at x, y, yaw), or None for the sampler."""
    instance_seed: int


def cache_dir() -> Path:
    """Where convex decompositions are cached (``$INKL_CACHE`` or the repo's ``.cache``)."""
    default = Path(__file__).resolve().parent.parent / ".cache"
    return Path(os.environ.get("INKL_CACHE", default)) / "coacd"


def load_scene_file(path: str | Path) -> list[SceneObjectSpec]:
    """Parses and validates a scene file; raises `SceneFileError` on the first problem."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SceneFileError(f"scene file {path} not found") from None
    except json.JSONDecodeError as err:
        raise SceneFileError(f"scene file {path} is not valid JSON ({err})") from err
    except UnicodeDecodeError as err:
        raise SceneFileError(f"scene file {path} is not UTF-8 text ({err})") from err
    objects = data.get("objects") if isinstance(data, dict) else None
    if not isinstance(objects, list) or not objects:
        raise SceneFileError(f"scene file {path} needs a non-empty list under 'objects'")
    if len(objects) > MAX_OBJECTS:
        raise SceneFileError(f"scene file {path} holds {len(objects)} objects; at most"
                             f" {MAX_OBJECTS} fit the pick area (the same limit as --objects)")
    return [_object(i, o, path.parent) for i, o in enumerate(objects)]


def _object(i: int, o: dict, base: Path) -> SceneObjectSpec:
    def fail(field: str, problem: str) -> SceneFileError:
        what = o.get("category", "?") if isinstance(o, dict) else "?"
        return SceneFileError(f"object {i} ({what}): '{field}': {problem}")

    if not isinstance(o, dict):
        raise SceneFileError(f"object {i}: must be a JSON object")
    unknown = sorted(set(o) - _FIELDS)
    if unknown:
        raise fail(unknown[0], f"unknown field; use {', '.join(sorted(_FIELDS))}")
    try:
        category = check_category(o.get("category"))
    except ValueError as err:
        raise fail("category", str(err)) from None
    placement = _placement(o.get("placement"), category, fail)
    if "visual" not in o:
        seed = o.get("instance_seed")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise fail("instance_seed", "a procedural object needs a non-negative integer"
                       f" instance_seed, got {seed!r} (or give 'visual' for a mesh)")
        inst = make_instance(category, seed)
        return SceneObjectSpec(inst, _with_instance(placement, seed), seed)
    inst = user_mesh_instance(o, category, base, fail)
    return SceneObjectSpec(inst, _with_instance(placement, USER_MESH_SEED), USER_MESH_SEED)


def _with_instance(placement, seed):
    if placement is None:
        return None
    return Placement(placement.category, seed, placement.x, placement.y, placement.yaw)


def _placement(p, category: str, fail, area: PickArea = PickArea()) -> Placement | None:
    if p is None:
        return None
    if not isinstance(p, dict) or not {"x", "y"} <= set(p):
        raise fail("placement", "needs numbers x and y (and optionally yaw), metres/radians")
    x, y = _number(p["x"], "placement.x", fail), _number(p["y"], "placement.y", fail)
    yaw = _number(p.get("yaw", 0.0), "placement.yaw", fail)
    (x0, x1), (y0, y1) = area.x_range, area.y_range
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise fail("placement", f"({x:g}, {y:g}) m is outside the pick area, x {x0}-{x1} m and"
                   f" y {y0}-{y1} m in front of the robot")
    return Placement(category, USER_MESH_SEED, x, y, yaw)


def _number(value, field: str, fail, positive: bool = False) -> float:
    """A finite number (and > 0 when ``positive``); JSON booleans and NaN do not count."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not np.isfinite(value) or (positive and not value > 0):
        kind = "a positive finite number" if positive else "a finite number"
        raise fail(field, f"must be {kind}, got {value!r}")
    return float(value)


def _matrix(o: dict, key: str, shape, default, fail) -> np.ndarray:
    value = o.get(key, default)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise fail(key, f"must be numbers of shape {shape}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise fail(key, f"must be finite numbers of shape {shape}, got {arr.shape}")
    return arr


def _load_mesh(path: Path, field: str, fail) -> trimesh.Trimesh:
    if not path.is_file():
        raise fail(field, f"mesh file {path} not found")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as err:  # trimesh raises many types for unreadable files
        raise fail(field, f"cannot read {path} ({err})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise fail(field, f"cannot read {path}: it holds no triangle mesh")
    return mesh


def user_mesh_instance(o: dict, category: str, base: Path, fail) -> ObjectInstance:
    """The `ObjectInstance` of a user mesh entry (validated field by field)."""
    R = _matrix(o, "R", (3, 3), np.eye(3), fail)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise fail("R", "is not a rotation (orthonormal, determinant +1)")
    t = _matrix(o, "t", (3,), np.zeros(3), fail)
    scale = _number(o.get("scale", 1.0), "scale", fail, positive=True)
    mass = _number(o.get("mass_kg"), "mass_kg", fail, positive=True)
    friction = _number(o.get("friction", 0.9), "friction", fail, positive=True)
    rgba = _matrix(o, "rgba", (4,), (0.7, 0.7, 0.7, 1.0), fail)
    if np.any(rgba < 0) or np.any(rgba > 1):
        raise fail("rgba", f"must be 4 numbers in [0, 1], got {rgba.tolist()}")
    transform = np.eye(4)
    transform[:3, :3] = R * scale
    transform[:3, 3] = t
    visual_path = base / str(o["visual"])
    visual = _load_mesh(visual_path, "visual", fail)
    visual.apply_transform(transform)
    _check_solid(visual, "visual", visual_path, fail)
    extent = visual.extents
    if max(extent[0], extent[2]) > TABLE_LIMIT_M or extent[1] > TABLE_LIMIT_M:
        raise fail("visual", f"the transformed mesh is {extent.round(3).tolist()} m, larger"
                   f" than the table's pick area ({TABLE_LIMIT_M} m); check 'scale' (mm files"
                   " need 0.001)")
    pieces = o.get("collision")
    if pieces is not None:
        if not isinstance(pieces, list) or not pieces:
            raise fail("collision", "must be a non-empty list of convex mesh files")
        hulls = []
        for k, rel in enumerate(pieces):
            piece = _load_mesh(base / str(rel), f"collision[{k}]", fail)
            piece.apply_transform(transform)
            hulls.append(_check_solid(piece, f"collision[{k}]", base / str(rel), fail))
    elif not visual.is_watertight:
        raise fail("visual", f"{visual_path.name} is not watertight, so neither its mass nor a"
                   " convex decomposition can be computed; repair it (e.g. trimesh's"
                   " fill_holes) or give convex pieces under 'collision'")
    else:
        hulls = convex_pieces(visual, visual_path)
    collision = [Primitive("mesh", (), (0.0, 0.0, 0.0), vertices=h.vertices) for h in hulls]
    return centred(category, USER_MESH_SEED, [Part("body", visual, tuple(rgba))], collision,
                   mass_kg=float(mass), friction=float(friction),
                   mass_on_collision=not visual.is_watertight,
                   params={"visual": str(visual_path)})


MIN_SOLID_VOLUME_M3 = 1e-8
"""Convex hulls smaller than this (10 mm^3) are flat or degenerate: no solid to simulate."""


def _check_solid(mesh: trimesh.Trimesh, field: str, path: Path, fail) -> trimesh.Trimesh:
    """``mesh``'s convex hull, or a `SceneFileError` where no solid can be made of the mesh
    (NaN vertices, fewer than 4 points, all on a plane)."""
    if not np.all(np.isfinite(mesh.vertices)):
        raise fail(field, f"{path.name} holds NaN or infinite vertices")
    # A flat hull's volume divides by zero inside trimesh: the answer, not a warning to print.
    with np.errstate(divide="ignore", invalid="ignore"):
        try:
            hull = mesh.convex_hull
            volume = hull.volume
        except Exception:  # qhull raises its own error types on flat or tiny inputs
            hull, volume = None, 0.0
    if hull is None or len(hull.vertices) < 4 or not volume > MIN_SOLID_VOLUME_M3:
        raise fail(field, f"{path.name} is flat or degenerate ({len(mesh.vertices)} vertices):"
                   " no solid can be made of it; give a closed mesh with volume")
    return hull


def convex_pieces(mesh: trimesh.Trimesh, source: Path) -> list[trimesh.Trimesh]:
    """coacd convex decomposition of ``mesh``, cached by the source file's content hash
    and the transform (a mug took 11-83 s here: never per episode)."""
    key = hashlib.sha256(source.read_bytes() + np.round(mesh.vertices[:8], 6).tobytes())
    path = cache_dir() / f"{key.hexdigest()[:32]}.npz"
    if path.is_file():
        with np.load(path) as data:
            return [trimesh.Trimesh(data[f"v{k}"], data[f"f{k}"])
                    for k in range(int(data["n"]))]
    import coacd

    parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), threshold=0.05,
                            max_convex_hull=16)
    hulls = [trimesh.Trimesh(v, f).convex_hull for v, f in parts]
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"n": np.array(len(hulls))}
    for k, h in enumerate(hulls):
        arrays[f"v{k}"], arrays[f"f{k}"] = h.vertices, h.faces
    from scenes.files import atomic_write

    atomic_write(path, lambda p: np.savez(p, **arrays))
    return hulls


def scene_placements(specs: list[SceneObjectSpec], seed: int, area: PickArea = PickArea()
                     ) -> list[Placement]:
    """Placements of a scene file's objects: the given ones, the rest drawn from ``seed``."""
    rng = np.random.default_rng([int(seed), 13])
    objects = [(s.instance.category, s.instance_seed, False, s.instance.size) for s in specs]
    return place(objects, [s.placement for s in specs], rng, area)
