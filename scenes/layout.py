"""Scene layouts: which instances stand where on the table, drawn from a scene seed.

Three layouts, in the world's table plane (x forward from the robot, y left):

- ``spread``: objects set apart (footprints 1.5 cm clear of each other),
  bottles and cans sometimes lying on their side;
- ``packed``: upright objects standing close, each 3-10 mm from a neighbour
  (convex footprints, `scenes.footprints`), grown outward from the middle;
- ``pile``: objects to be dropped one after another, at random orientations,
  10-30 cm above what lies below, into a 30 x 30 cm region; the simulation
  drops them and lets them settle (`sim.world.World.build`), so some lie on
  their side and some on each other.

Everything follows from the scene seed; the simulation turns placements into
bodies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from scenes.errors import UserError
from scenes.footprints import canonical_footprint, placed_footprint, polygon_gap
from scenes.instance import CATEGORIES, ObjectInstance, check_category
from scenes.registry import make_instance, spec
from scenes.splits import SPLITS, instance_seed_for, scene_seed_for

MAX_OBJECTS = 12
"""The most objects a scene holds, in every layout."""
LAYOUTS = ("spread", "packed", "pile")
Layout = Literal["spread", "packed", "pile"]


class LayoutError(UserError, ValueError):
    """A layout that cannot be drawn or placed."""


@dataclass(frozen=True)
class Placement:
    """One object's instance and its resting placement on the table."""

    category: str
    instance_seed: int
    x: float
    y: float
    yaw: float
    """Heading (rad) of the canonical x axis (upright) or y axis (lying) about world z."""
    lying: bool = False
    """On its side (bottle, can): the canonical y axis lies horizontal."""
    drop_quat: tuple[float, float, float, float] | None = None
    """Pile: the orientation (w, x, y, z) the object is dropped in; None rests it as placed."""
    drop_height: float = 0.0
    """Pile: height (m) of the object's lowest point above whatever lies below when dropped."""

    @property
    def dropped(self) -> bool:
        return self.drop_quat is not None


@dataclass(frozen=True)
class PickArea:
    """The table region objects are placed in: within the Panda's comfortable reach."""

    x_range: tuple[float, float] = (0.32, 0.74)
    y_range: tuple[float, float] = (-0.34, 0.34)
    gap: float = 0.015
    """Free space between the footprints of neighbouring objects (m), spread layout."""
    packed_gap: tuple[float, float] = (0.003, 0.01)
    """Range of the gap (m) between a packed object and its neighbours."""
    packed_x_range: tuple[float, float] = (0.30, 0.76)
    """Distance from the robot (m) a pack spans: a little deeper than the spread area, so
    that twelve objects fit in rows."""
    pile_centre: tuple[float, float] = (0.53, 0.0)
    """Middle of the region a pile is dropped into."""
    pile_side: float = 0.30
    """Side (m) of the square region a pile is dropped into."""
    drop_range: tuple[float, float] = (0.10, 0.30)
    """Heights (m) a pile's objects are dropped from, above what lies below."""


def sample_layout(seed: int, n_objects: int, categories: Sequence[str] | None = None,
                  split: str = "test", area: PickArea = PickArea(),
                  lying_probability: float = 0.2, attempts: int = 200,
                  restarts: int = 20, layout: str = "spread", retry: int = 0
                  ) -> list[Placement]:
    """Draws ``n_objects`` instances of ``categories`` from ``split`` and lays them out.

    Categories cycle through a seeded permutation so a scene of six objects
    holds all six categories. In the spread layout bottles and cans lie on
    their side with ``lying_probability``. ``retry`` draws another layout of the
    same instances (a pile that fell off the table is dropped again).
    """
    if not 1 <= n_objects <= MAX_OBJECTS:
        raise LayoutError(f"object count must be 1-{MAX_OBJECTS}, got {n_objects}")
    if split not in SPLITS:
        raise LayoutError(f"unknown split {split!r}; choose from {', '.join(SPLITS)}")
    if layout not in LAYOUTS:
        raise LayoutError(f"unknown layout {layout!r}; choose from {', '.join(LAYOUTS)}")
    categories = tuple(check_category(c) for c in (categories or CATEGORIES))
    if not categories:
        raise LayoutError("no categories to draw from")
    # The user's seed indexes the split's own scene seeds: a test scene never
    # repeats a training layout.
    rng = np.random.default_rng(scene_seed_for(split, seed))
    order = [categories[i] for i in rng.permutation(len(categories))]
    # A scene holds one laptop at most (`CategorySpec.one_per_scene`): open, one covers a
    # quarter of the pick area, and twelve objects leave no room for a second.
    again = [c for c in order if not spec(c).one_per_scene] if len(order) > 1 else order
    drawn = []
    for k in range(n_objects):
        category = order[k] if k < len(order) else again[(k - len(order)) % len(again)]
        inst_seed = instance_seed_for(split, int(rng.integers(1 << 30)))
        lying = spec(category).may_lie and rng.random() < lying_probability
        drawn.append((category, inst_seed, lying and layout == "spread"))
    if retry:
        rng = np.random.default_rng([scene_seed_for(split, seed), retry])
    if layout == "packed":
        return pack_close(drawn, rng, area)
    if layout == "pile":
        return pile(drawn, rng, area)
    objects = [(make_instance(c, s), s, lying) for c, s, lying in drawn]
    return place(objects, [None] * n_objects, rng, area, attempts, restarts)


def pile(objects: list[tuple[str, int, bool]], rng: np.random.Generator,
         area: PickArea = PickArea()) -> list[Placement]:
    """Drop placements: a random orientation, a point in the pile region and a drop height
    each, in the order the simulation drops them."""
    half = area.pile_side / 2
    out = []
    for category, inst_seed, _ in objects:
        x = area.pile_centre[0] + rng.uniform(-half, half)
        y = area.pile_centre[1] + rng.uniform(-half, half)
        q = Rotation.random(random_state=rng).as_quat()  # (x, y, z, w)
        out.append(Placement(category, inst_seed, float(x), float(y), 0.0,
                             drop_quat=(float(q[3]), float(q[0]), float(q[1]), float(q[2])),
                             drop_height=float(rng.uniform(*area.drop_range))))
    return out


def pack_close(objects: list[tuple[str, int, bool]], rng: np.random.Generator,
               area: PickArea = PickArea(), restarts: int = 50) -> list[Placement]:
    """Upright placements standing in rows, each object 3-10 mm from its neighbours in the
    row and each row 3-10 mm from the one before, the pack centred in the pick area.

    First-fit decreasing-depth shelf packing of the footprints' bounding boxes, each
    object turned to its narrowest box (a quarter turn either way, and a little yaw
    noise): two round neighbours' nearest points lie on the row's line, so the drawn gap
    is their true gap.
    """
    shapes = [canonical_footprint(make_instance(c, s), False) for c, s, _ in objects]
    lo, hi = area.packed_gap
    (x0, x1), (y0, y1) = area.packed_x_range, area.y_range
    for _ in range(restarts):
        yaws = [_narrowest_yaw(sh) + rng.choice([0, np.pi / 2, np.pi, -np.pi / 2])
                + rng.uniform(-0.15, 0.15) for sh in shapes]
        polygons = [placed_footprint(sh, 0, 0, yaw) for sh, yaw in zip(shapes, yaws, strict=True)]
        lows = [p.min(axis=0) for p in polygons]
        boxes = [np.ptp(p, axis=0) for p in polygons]  # (x depth, y width) at this yaw
        rows: list[list[int]] = []
        used: list[float] = []
        gaps = rng.uniform(lo, hi, len(objects))
        for k in sorted(range(len(objects)), key=lambda k: -boxes[k][0]):
            room = [r for r in range(len(rows)) if used[r] + gaps[k] + boxes[k][1] <= y1 - y0]
            if room:
                rows[room[0]].append(k)
                used[room[0]] += gaps[k] + boxes[k][1]
            else:
                rows.append([k])
                used.append(boxes[k][1])
        row_depths = [max(boxes[k][0] for k in row) for row in rows]
        row_gaps = rng.uniform(lo, hi, len(rows))
        row_gaps[0] = 0.0
        total = sum(row_depths) + row_gaps.sum()
        if total > x1 - x0:
            continue
        order = rng.permutation(len(rows))  # deep rows need not all stand at the back
        spots: dict[int, list[float]] = {}
        before: list[np.ndarray] = []  # footprints of the rows laid so far
        x = x0 + (x1 - x0 - total) / 2
        for r, row_gap in zip(order, row_gaps, strict=True):
            x += row_gap
            row = [rows[r][int(i)] for i in rng.permutation(len(rows[r]))]
            y = (y0 + y1) / 2 - used[r] / 2
            laid = []
            for j, k in enumerate(row):
                y += gaps[k] if j else 0.0
                bx = x + (row_depths[r] - boxes[k][0]) / 2 - lows[k][0]  # on the row's line
                spot = [float(bx), float(y - lows[k][1])]
                # Boxes touch where outlines need not (a mug's handle, a lens): slide along
                # the row to the neighbour laid before, then toward the rows before, until
                # each gap is as drawn.
                # Never past the area's near edges: an object at a row's end slides past
                # the corner of the one before it, and could leave the pick area.
                if laid:
                    spot[1] -= _slide(shapes[k], spot, yaws[k], laid, gaps[k], axis=1,
                                      limit=spot[1] + lows[k][1] - y0)
                if before:
                    spot[0] -= _slide(shapes[k], spot, yaws[k], before, rng.uniform(lo, hi),
                                      axis=0, clear_of=(laid, lo),
                                      limit=spot[0] + lows[k][0] - x0)
                spots[k] = spot
                laid.append(placed_footprint(shapes[k], *spot, yaws[k]))
                y += boxes[k][1]
            before += laid
            x += row_depths[r]
        return [Placement(c, s, *spots[k], float(yaws[k]))
                for k, (c, s, _) in enumerate(objects)]
    raise LayoutError(f"cannot pack {len(objects)} objects ({', '.join(o[0] for o in objects)})"
                      " in the pick area; use fewer objects or smaller categories")


def _slide(shape: np.ndarray, spot: list[float], yaw: float, before: list[np.ndarray],
           target: float, axis: int, clear_of: tuple[list[np.ndarray], float] = ([], 0.0),
           limit: float = np.inf) -> float:
    """How far (m) to move a footprint toward -``axis`` (0: x, 1: y) for its gap to
    ``before`` to be ``target`` (0 when it is no farther than that already), staying
    ``clear_of[1]`` from the footprints ``clear_of[0]`` and moving at most ``limit``: a
    bisection, the gap shrinks as it moves."""
    keep, margin = clear_of

    def gap(shift: float) -> float:
        moved = list(spot)
        moved[axis] -= shift
        polygon = placed_footprint(shape, *moved, yaw)
        if any(polygon_gap(polygon, q) < margin for q in keep):
            return -1.0  # too close to a neighbour it must keep clear of: stop before here
        return min(polygon_gap(polygon, q) for q in before)

    start = gap(0.0)
    if start <= target:
        return 0.0
    near, far = 0.0, min(start, max(limit, 0.0))  # moving by the whole gap would touch
    for _ in range(12):
        mid = (near + far) / 2
        near, far = (mid, far) if gap(mid) > target else (near, mid)
    return near


def _narrowest_yaw(shape: np.ndarray) -> float:
    """The yaw (of 36 tried) at which a footprint's bounding box has the least area."""
    yaws = np.linspace(0, np.pi / 2, 36, endpoint=False)
    areas = [np.ptp(placed_footprint(shape, 0, 0, y), axis=0).prod() for y in yaws]
    return float(yaws[int(np.argmin(areas))])


def place(objects: list[tuple[ObjectInstance, int, bool]], fixed: list[Placement | None],
          rng: np.random.Generator, area: PickArea = PickArea(), attempts: int = 200,
          restarts: int = 20) -> list[Placement]:
    """Placements for (instance, instance seed, lying) objects, footprints ``area.gap`` apart.

    ``fixed[k]`` keeps object k where a scene file put it; the others are drawn
    in ``area`` at random yaws, largest footprints first (a greedy placement
    then rarely paints itself into a corner), each clear of the ones before.
    """
    shapes = [canonical_footprint(inst, lying) for inst, _, lying in objects]
    taken = [placed_footprint(shapes[k], f.x, f.y, f.yaw) for k, f in enumerate(fixed)
             if f is not None]
    free = sorted((k for k, f in enumerate(fixed) if f is None),
                  key=lambda k: -np.ptp(shapes[k], axis=0).prod())
    for _ in range(restarts):
        spots = _scatter([shapes[k] for k in free], rng, area, attempts, taken)
        if spots is not None:
            break
    else:
        names = ", ".join(inst.category for inst, _, _ in objects)
        raise LayoutError(f"cannot place {len(objects)} objects ({names}) without overlap;"
                          " use fewer objects or smaller categories")
    placed = list(fixed)
    for k, (x, y, yaw) in zip(free, spots, strict=True):
        inst, inst_seed, lying = objects[k]
        placed[k] = Placement(inst.category, inst_seed, x, y, yaw, lying)
    return placed


def _scatter(shapes: list[np.ndarray], rng: np.random.Generator, area: PickArea, attempts: int,
             taken: list[np.ndarray]) -> list[tuple[float, float, float]] | None:
    """(x, y, yaw) for each footprint, inside ``area`` and ``area.gap`` clear of the ``taken``
    footprints and of each other, or None."""
    taken = list(taken)
    spots = []
    for shape in shapes:
        reach = float(np.linalg.norm(shape, axis=1).max())
        for _ in range(attempts):
            x, y = rng.uniform(*area.x_range), rng.uniform(*area.y_range)
            yaw = float(rng.uniform(-np.pi, np.pi))
            polygon = placed_footprint(shape, x, y, yaw)
            if all(polygon_gap(polygon, q) >= area.gap for q in taken
                   if np.abs(q.mean(axis=0) - [x, y]).max() < reach + 0.5):
                spots.append((float(x), float(y), yaw))
                taken.append(polygon)
                break
        else:
            return None
    return spots
