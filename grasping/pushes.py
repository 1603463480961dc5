"""Pushes: the closed hand slides an object along the table, or tips a tall one over.

    push = plan_push(beliefs, left, world, path_check=episode.push_path_followed)
    episode.execute_push(push)        # then perceive again: the next frame sees the result

What a clearing round with moves (`grasping.episode.Episode.clear`) does where
no object left has a grasp worth trying. For each object and each of
`DIRECTIONS` in the table plane, a push places the closed hand, pointing down,
behind the object (behind its seen points and its estimated box along the
direction, clear of both) and moves it `PushConfig.travel_m` along the
direction. Two kinds:

- slide: fingertips `slide_height_m` above the table. Scored by the
  clearance it gives: the distance from the object's seen points, moved by
  the push, to the nearest point of any other object (capped at
  `clearance_cap_m`), less that distance now. A slide that gains under
  `min_gain_m` is not proposed (it would move an object without freeing it),
  but for an object a grasp already failed on, or whose grasps the arm's reach
  refused (``reseat``): moved, it is seen and estimated afresh, the grasps its
  old pose placed no longer count against it (`Episode.clear`), and nearer the
  middle the arm reaches it. Such a slide scores `reseat_score`, toward the
  middle of the region the arm picks from.
- tip: the hand at `tip_height_fraction` of the object's seen height, for an
  object whose grasps no neighbour blocked (``tip``: it has none even alone)
  and that is tall enough for its depth along the direction (a lid tented on an
  edge, a mug lying with its axis along the push): pushed at height h, an
  object of depth b tips over its leading edge before it slides where
  h > b / (2 mu), mu its friction on the table (`tip_friction`). Scored
  `tip_score`, above any slide: it changes what the hand can take, where a
  slide changes only what is beside it.

A push is kept when the hand, at the start and along the way down to it
and along the push, clears the table and every other object's seen points
(the target is what it pushes), the object's seen points moved by the push
(and, for a tip, laid over by its height) stay `edge_margin_m` inside the
table and within the region the arm picks from (`sim.table.in_reach`), and
IK reaches the start and the end, and the controller would follow the path
(``path_check``). The same boxes as the grasp planner's (`grasping.hand`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from grasping.belief import ObjectBelief
from grasping.grasps import tcp_pose
from grasping.hand import hand_boxes, hits, lowest_z
from perception.metrics.nocs import box_corners
from sim.table import REACH_X, in_reach, over_table

DIRECTIONS = 12
"""Table-plane directions tried for each object, evenly spaced."""
FINGERTIP_BEYOND_TCP_M = 0.012
"""How far the closed fingertips reach past the TCP along the approach (`grasping.hand`)."""
KINDS = ("slide", "tip")
PUSH_REFUSALS = ("no_gain", "off_the_table", "onto_a_neighbour", "no_room_behind",
                 "blocked_coming_down", "blocked_along", "ik_unreachable", "path_not_followed")
"""Why a candidate push was refused, in the order the checks run: a slide that frees
nothing; the object would end off the table or out of reach; a tipped object would land on
a neighbour; no place behind it clears the hand; a neighbour (or the table) on the hand's
way down to the start, or along the push; no IK to its start or end; a path the controller
would not follow."""


@dataclass(frozen=True)
class PushConfig:
    """Push planning and execution."""

    travel_m: float = 0.08
    """How far the hand moves the object (m), past its first contact."""
    contact_gap_m: float = 0.01
    """Gap (m) between the hand's front and the object at the push's start."""
    max_back_off_m: float = 0.12
    """Farthest (m) the start steps back beyond the gap, for the palm (3 or 10 cm ahead of
    the fingers, `grasping.hand.PALM`) to clear the object's top."""
    slide_height_m: float = 0.015
    """Fingertips' height above the table (m) in a slide."""
    tip_height_fraction: float = 0.8
    """Where along its seen height (from the table) a tip pushes the object."""
    tip_friction: float = 0.8
    """Object-table friction a tip counts on (the table's; MuJoCo takes the larger of the
    two geoms')."""
    clearance_cap_m: float = 0.10
    """Clearance beyond which a slide gains nothing more (m)."""
    min_gain_m: float = 0.02
    """Least clearance gain (m) of a slide worth making."""
    reseat_score: float = 0.01
    """Score of a slide that gains no clearance (``reseat``), toward the middle of the region."""
    tip_score: float = 0.2
    """Score of a tip (a slide's is its clearance gain, m, at most `clearance_cap_m`)."""
    edge_margin_m: float = 0.05
    """A pushed object's seen points stay this far inside the table's edges (m)."""
    object_margin_m: float = 0.005
    """Inflation of other objects' points against the hand (m)."""
    speed_m_s: float = 0.08
    """Hand speed along the push (m/s)."""
    max_ik_checks: int = 8
    """Most pushes (best first) checked with IK."""


@dataclass
class Push:
    """A planned push: the closed hand's TCP poses (4, 4), pointing down, and why."""

    object_id: int
    kind: str
    """One of `KINDS`."""
    T_world_start: np.ndarray
    T_world_end: np.ndarray
    score: float

    @property
    def direction(self) -> np.ndarray:
        """(3,) unit direction of the push in the table plane."""
        d = self.T_world_end[:3, 3] - self.T_world_start[:3, 3]
        return d / max(float(np.linalg.norm(d)), 1e-9)

    def to_json(self) -> dict:
        return {"object_id": self.object_id, "kind": self.kind, "score": self.score,
                "T_world_start": self.T_world_start.tolist(),
                "T_world_end": self.T_world_end.tolist()}


def pushing_pose(position: np.ndarray, direction: np.ndarray, broadside: bool = True
                 ) -> np.ndarray:
    """TCP pose (4, 4) of the closed hand pointing down at ``position``: its closing axis
    across the push ``direction`` (3,) (``broadside``: the fingers and the 21 cm palm meet
    the object side on), or along it (the 6 cm-wide hand passes between neighbours)."""
    closing = ([-direction[1], direction[0], 0.0] if broadside
               else [direction[0], direction[1], 0.0])
    return tcp_pose(position, [0.0, 0.0, -1.0], closing)


def object_outline(target: ObjectBelief) -> np.ndarray:
    """(N, 3) world points bounding ``target``: its seen points and its estimated box's
    corners (the side the camera does not see is where a push starts)."""
    T = target.T_world_obj
    corners = box_corners(T[:3, :3], T[:3, 3], target.size)
    if target.points_world is None or not len(target.points_world):
        return corners
    return np.vstack([target.points_world, corners])


def clearance(points: np.ndarray, others: cKDTree | None, cap: float) -> float:
    """Distance (m) from ``points`` (N, 3) to the nearest point of ``others``, at most
    ``cap``."""
    if others is None or not len(points):
        return cap
    return float(min(cap, others.query(points, distance_upper_bound=cap)[0].min()))


def tipped_over(points: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(N, 3) ``points`` turned a quarter over their leading edge along ``d`` (3,): where an
    object tipped that way comes to lie (its height laid out beyond the edge)."""
    along = points @ d
    s = along - along.max()  # <= 0: behind the leading edge
    out = points + (points[:, 2] - s)[:, None] * d  # along: edge + height
    out[:, 2] = -s
    return out


def _inside_table(points: np.ndarray, world, margin: float) -> bool:
    """Whether moved points (N, 3) lie over the table, ``margin`` inside its edges, their
    middle in the pick region."""
    return bool(np.all(over_table(world.config, points[:, :2], margin))
                and in_reach(np.median(points[:, :2], axis=0)))


def _hand_clear(pose: np.ndarray, target: ObjectBelief | None, others: list[ObjectBelief],
                config: PushConfig) -> bool:
    """Whether the closed hand at ``pose`` clears the table, the ``others`` and (where
    given) the ``target``."""
    boxes = hand_boxes(pose, opening=0.0)
    if min(lowest_z(b) for b in boxes) < 0.003:
        return False
    blockers = others if target is None else [*others, target]
    return not any(hits(b, o, config.object_margin_m) for b in boxes for o in blockers)


def candidate_pushes(target: ObjectBelief, others: list[ObjectBelief], world,
                     config: PushConfig = PushConfig(), reseat: bool = False,
                     tip: bool = False, refused: Counter | None = None) -> list[Push]:
    """The pushes of ``target`` that pass the geometric checks, best first (see the module
    docstring); ``others``: every other object, the unclaimed points among them;
    ``reseat``: slides that gain no clearance allowed (a grasp failed on it, or the arm's
    reach refused its grasps); ``tip``: no neighbour blocked its grasps (tips allowed);
    ``refused``: counts each refused candidate under its `PUSH_REFUSALS` reason."""
    refused = Counter() if refused is None else refused
    seen = target.points_world
    if seen is None or len(seen) < 10:
        return []
    outline = object_outline(target)
    centre = np.array([*np.median(seen[:, :2], axis=0), 0.0])
    height = float(np.percentile(seen[:, 2], 98))
    other_points = [o.points_world for o in others
                    if o.points_world is not None and len(o.points_world)]
    tree = cKDTree(np.vstack(other_points)) if other_points else None
    now = clearance(seen, tree, config.clearance_cap_m)
    out = []
    for angle in np.linspace(0, 2 * np.pi, DIRECTIONS, endpoint=False):
        d = np.array([np.cos(angle), np.sin(angle), 0.0])
        along = (outline - centre) @ d
        depth = float(along.max() - along.min())
        kinds = [("slide", config.slide_height_m + FINGERTIP_BEYOND_TCP_M)]
        if tip and config.tip_height_fraction * height > depth / (2 * config.tip_friction):
            kinds.append(("tip", config.tip_height_fraction * height))
        for kind, tcp_z in kinds:
            why = ""
            for broadside in (True, False):  # broadside first: it pushes straighter
                push = _push_along(target, others, world, config, centre, d,
                                   float(along.min()), kind, tcp_z, height, tree, now, reseat,
                                   broadside)
                if isinstance(push, Push):
                    out.append(push)
                    break
                why = why or push
            else:
                refused[why] += 1
    return sorted(out, key=lambda p: -p.score)


def _push_along(target, others, world, config: PushConfig, centre, d, rear: float, kind: str,
                tcp_z: float, height: float, tree, now: float, reseat: bool,
                broadside: bool) -> Push | str:
    """The push of ``target`` along ``d`` of one kind, or the `PUSH_REFUSALS` reason of the
    first check it fails."""
    moved = target.points_world + config.travel_m * d
    if kind == "tip":
        moved = np.vstack([moved, tipped_over(moved, d)])
        score = config.tip_score
    else:
        score = clearance(moved, tree, config.clearance_cap_m) - now
        if score < config.min_gain_m:
            if not reseat:
                return "no_gain"
            middle = np.array([np.mean(REACH_X), 0.0])
            toward = float(d[:2] @ (middle - centre[:2])) / max(
                float(np.linalg.norm(middle - centre[:2])), 1e-9)
            score = config.reseat_score * (1.0 + toward)
    if not _inside_table(moved, world, config.edge_margin_m):
        return "off_the_table"
    if tree is not None and kind == "tip" and clearance(moved, tree, 0.03) < 0.03:
        return "onto_a_neighbour"
    for back_off in np.arange(0.0, config.max_back_off_m + 1e-9, 0.01):
        # The fingers' front is 1.1 cm ahead of the TCP (`grasping.hand.FINGER_HALF`).
        behind = rear - config.contact_gap_m - 0.011 - back_off
        start = pushing_pose(centre + behind * d + [0, 0, tcp_z], d, broadside)
        if _hand_clear(start, target, others, config):
            break
    else:
        return "no_room_behind"
    end = start.copy()
    end[:3, 3] += (rear - behind + config.travel_m) * d
    # Down to the start from above, and along the push, clear of every other object.
    for s in (0.25, 0.5, 1.0):
        above = start.copy()
        above[2, 3] += s * 0.12
        if not _hand_clear(above, target, others, config):
            return "blocked_coming_down"
    for s in (0.25, 0.5, 0.75, 1.0):
        along = start.copy()
        along[:3, 3] += s * (end[:3, 3] - start[:3, 3])
        if not _hand_clear(along, None, others, config):
            return "blocked_along"
    return Push(target.object_id, kind, start, end, score)


def plan_push(beliefs: dict[int, ObjectBelief], left: set[int], world,
              neighbours, config: PushConfig = PushConfig(), path_check=None,
              reseat: set[int] = frozenset(), tippable: set[int] = frozenset(),
              refused: dict[int, Counter] | None = None) -> Push | None:
    """The best push of any object in ``left`` whose start and end IK reaches and whose path
    ``path_check`` (a callable taking a `Push`) passes; None when none does.
    ``neighbours(beliefs, target)``: what a push of ``target`` keeps clear of
    (`Episode.neighbours`); ``reseat``: the objects a slide may move without a gain in
    clearance (a grasp failed on them, or the arm's reach refused their grasps);
    ``tippable``: those whose grasps no neighbour blocked (``tip``);
    ``refused``: gets, by object, how many candidates each check refused."""
    from grasping.controller import solve_reachability

    refused = {} if refused is None else refused
    pushes = []
    for object_id, target in beliefs.items():
        if object_id in left:
            pushes += candidate_pushes(target, neighbours(beliefs, target), world, config,
                                       object_id in reseat, object_id in tippable,
                                       refused.setdefault(object_id, Counter()))
    pushes.sort(key=lambda p: -p.score)
    for push in pushes[:config.max_ik_checks]:
        ok, q = solve_reachability(world, push.T_world_start)
        if not ok or not solve_reachability(world, push.T_world_end, q_start=q)[0]:
            refused[push.object_id]["ik_unreachable"] += 1
        elif path_check is None or path_check(push):
            return push
        else:
            refused[push.object_id]["path_not_followed"] += 1
    return None
