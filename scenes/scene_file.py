"""Scene files: a JSON list of objects, procedural instances or a user's meshes.

    {"objects": [
      {"category": "mug", "instance_seed": 2000003},
      {"category": "bottle", "visual": "meshes/bottle.stl", "scale": 0.001,
       "R": [[1, 0, 0], [0, 0, 1], [0, -1, 0]], "t": [0, 0, 0], "mass_kg": 0.3,
       "friction": 0.9, "rgba": [0.2, 0.5, 0.8, 1.0],
       "collision": ["meshes/bottle_hull_0.stl"],
       "placement": {"x": 0.5, "y": 0.1, "yaw": 0.4}}
    ]}

A user mesh maps into the canonical NOCS frame of docs/design.md (+y up, mug handle
toward +x, camera lens toward +z) by p_canonical = R (scale p_file) + t; the
box centre of the result becomes the origin and its extents the size.
Collision is the given convex pieces (same transform), or else a convex
decomposition (coacd) computed once and cached by the visual file's content
hash. A placement (x, y, yaw; upright) is optional: objects without one are
placed by the layout sampler, from ``--seed``. Paths are relative to the file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scenes.instance import ObjectInstance, check_category
from scenes.layout import MAX_OBJECTS, PickArea, Placement, place
from scenes.registry import make_instance
from scenes.scene_fields import SceneFileError, number
from scenes.user_mesh import USER_MESH_SEED, user_mesh_instance

_FIELDS = {"category", "instance_seed", "visual", "collision", "scale", "R", "t", "mass_kg",
           "friction", "rgba", "placement"}


@dataclass
class SceneObjectSpec:
    """One validated object of a scene file."""

    instance: ObjectInstance
    placement: Placement | None
    """Given placement (upright, at x, y, yaw), or None for the sampler."""
    instance_seed: int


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
    x, y = number(p["x"], "placement.x", fail), number(p["y"], "placement.y", fail)
    yaw = number(p.get("yaw", 0.0), "placement.yaw", fail)
    (x0, x1), (y0, y1) = area.x_range, area.y_range
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise fail("placement", f"({x:g}, {y:g}) m is outside the pick area, x {x0}-{x1} m and"
                   f" y {y0}-{y1} m in front of the robot")
    return Placement(category, USER_MESH_SEED, x, y, yaw)


def scene_placements(specs: list[SceneObjectSpec], seed: int, area: PickArea = PickArea()
                     ) -> list[Placement]:
    """Placements of a scene file's objects: the given ones, the rest drawn from ``seed``."""
    rng = np.random.default_rng([int(seed), 13])
    objects = [(s.instance, s.instance_seed, False) for s in specs]
    return place(objects, [s.placement for s in specs], rng, area)
