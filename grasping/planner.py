"""Grasp planning from an estimated pose: canonical grasps -> world -> filtered -> ranked.

For the object to pick, the category's canonical grasps (scaled by the
estimated size, expanded over the symmetry) are posed by the estimated
T_world_obj, then kept only if

1. the feature fits the 8 cm opening with a margin. Its width is the smaller
   of the estimated size's and the opening the target's observed points in
   the fingers' closing sweep need (twice the farthest one from the TCP
   along the closing axis: the fingers close symmetrically). So a size
   estimated 2 cm too large does not rule out a graspable can; and of such
   a can's grasps, those an estimated-translation error puts off-centre need
   a wider opening, so a direction closing across the error wins. The
   observed points never widen a feature: protrusions beside the pads (a
   camera's lens) sit in the sweep without blocking the grasp. A grasp whose
   sweep holds none of the target's observed points would close on nothing
   that was seen (a wrong estimate put it in empty space): dropped;
2. the approach does not come from below (approach z <= `max_approach_up`);
3. the hand (palm and finger boxes) clears the table and the other objects
   (their observed points, or their estimated boxes when no points are
   known; the observed points no mask claims, as one more neighbour), at the
   grasp and along the approach. An open finger may press a neighbour aside
   by a few millimetres (`PlannerConfig.finger_neighbour_margin_m`): objects
   in a pile touch, and a finger that comes down between two of them pushes
   them apart. The palm and the open
   fingers also clear the target's own observed points (the fingers come
   down beside the feature, not on a lens, a grip or a handle), and where the
   target's whole shape is known (`ObjectBelief.shape_world`, the oracle's) the
   fingers keep off it all, its hidden side too: a finger that lands there holds
   the hand short of its grasp (docs/decisions/pile-attempt-failures.md);
4. IK reaches the pre-grasp and the grasp (mink, kinematics only), and the
   controller, following its straight moves to them, ends within 1 cm of each
   (``path_check``, `Episode.path_followed`). Where no
   candidate is reached, the top-down ones are tried again leaning back toward
   the robot by 15 and then 30 deg (`_leaned`): a pile scatters some objects to
   the far edge of the arm's reach, where the wrist above a straight-down grasp
   lies out of it.

A grasp that fails 1 or 3 (an open finger on the target, or seen points off
centre needing more than the opening) is slid along its closing axis by 5 or
10 mm, while the feature stays 3 mm inside the fingers, before it is given
up. How the estimate places the category's grasps (levelled, sunk to the seen
top, an upside-down object grasped as standing up) is `grasping.grasp_poses`'.

Score = prior of the canonical grasp + 0.3 x verticality of the approach
- 0.2 x (wrist turn from the home posture / pi) - 5 x slide (m). Each grasp
is also tried with the closing axis flipped by 180 deg (the same grasp for a
parallel gripper); the flip that turns the wrist less is kept, which avoided
an IK local minimum at a joint limit in the measurements.

Where the scene did not confirm the pose (`ObjectBelief.pose_trusted`: the
table refinement left the network's estimate alone, as for an object tilted
against others in a pile), the top-down grasps over the seen points rank above
the category's, and only they count as confident (`is_confident`; a clearing
round tries no other): a wrong pose puts a rim or body grasp beside the object.
So it is, too, for an object a grasp already failed on (`pose_confident`),
whose category's grasps a clearing round does not try again. Other orders
were measured and dropped (docs/decisions/clearing-round-retries.md).
Grasps that already failed on an object (`failed_grasps`) are not planned again.

The hand's boxes and the box tests behind 3 are `grasping.hand`'s; what
is known of each object (`ObjectBelief`) and the clutter rule that orders
them (`pick_order`: objects resting on others first, then the nearest to the
robot base) are `grasping.belief`'s.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from itertools import islice

import numpy as np
from scipy.spatial.transform import Rotation

from grasping.belief import ObjectBelief, pose_confident
from grasping.categories import canonical_grasps, grasps_of
from grasping.grasp_poses import TOP_DOWN_COS, down_to_seen_top, levelled, upright_frame
from grasping.grasps import GRIPPER_OPENING_M
from grasping.hand import hand_boxes, hits, holds_points, lowest_z, observed_width
from grasping.seen_grasps import SEEN_TOP, seen_top_grasps

FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])
UNTRUSTED_SEEN_BONUS = 1.6
"""Added to a seen-points grasp's prior (-0.2 to 0.4) where the object's pose is not trusted:
it then ranks above every canonical grasp (prior <= 1.1), whatever the wrist turn (<= 0.2)."""
FAILED_NEAR_M = 0.02
FAILED_NEAR_DEG = 30.0
"""A candidate this close (position and closing axis, either way) to a failed grasp of the
same object repeats it."""
CLOSING_SHIFTS_M = (0.0, -0.005, 0.005, -0.01, 0.01)
"""Slides along the closing axis tried, in order, until a grasp fits and is clear (an
estimate a centimetre off puts a finger on a camera's lens, or a can's axis off centre)."""
REFUSALS = ("pose_not_trusted", "repeats_a_failure", "approach_from_below", "nothing_in_sweep",
            "too_wide", "off_centre", "table", "neighbour", "target", "ik_unreachable",
            "path_not_followed")
"""Why a candidate grasp was refused, in the order the filters run (`plan`'s ``refused``):
placed by a pose the scene did not confirm; a grasp that already failed; from below; its
sweep sees none of the target's points; the feature too wide for the opening; off the
feature's centre; the hand into the table, into a neighbour, onto the target; no IK to it;
a path the controller would not follow."""
LEAN_DEG = (15.0, 30.0)
"""Leans back toward the robot (deg) tried, in order, for top-down grasps IK does not reach
straight down (`_leaned`)."""


@dataclass(frozen=True)
class PlannerConfig:
    """Grasp filtering and ranking."""

    width_margin_m: float = 0.008
    """The grasped feature must be this much narrower than the 8 cm opening."""
    pre_grasp_offset_m: float = 0.10
    """Pre-grasp: this far back along the approach."""
    table_clearance_m: float = 0.004
    """Hand-table clearance required at the grasp (m)."""
    object_margin_m: float = 0.005
    """Inflation of other objects (their observed points or estimated boxes) against the
    palm (m)."""
    finger_neighbour_margin_m: float = -0.004
    """Inflation of other objects against the open fingers (m). Negative: a neighbour's point
    blocks a finger only that deep inside the finger's box, so a finger may come down pressing
    a neighbour aside (objects in a pile touch) but not onto its top
    (docs/decisions/seen-top-grasps.md)."""
    max_approach_up: float = 0.3
    """Largest upward component of the approach direction."""
    path_tolerance_m: float = 0.01
    """A grasp is planned only where the controller's IK, following the straight moves to
    it, ends each within this of its pose (`Episode.path_followed`)."""
    max_ik_checks: int = 12
    """Most candidates (best first) checked with IK."""
    finger_graze_m: float = 0.004
    """Depth (m) by which an open finger may overlap the target's observed points."""
    opening_play_m: float = 0.03
    """Opening beyond the feature width: thin features (rims, handles, lids) get a narrower
    hand, which clears the table and neighbours better."""


@dataclass
class Grasp:
    """A world grasp (docs/design.md): TCP pose, opening, pre-grasp offset, score, source."""

    T_world_tcp: np.ndarray
    width: float
    pre_grasp_offset: float
    score: float
    opening: float
    """Finger gap (m) to open to before the approach: the feature plus play, at most 8 cm."""
    source: str
    """The canonical grasp of the category that produced it."""
    object_id: int
    prior: float
    """The canonical grasp's own prior, before the pose terms of ``score`` (a lean of the
    grasp is scored again from it)."""
    q_grasp: np.ndarray | None = field(default=None, repr=False)

    @property
    def T_world_pregrasp(self) -> np.ndarray:
        pose = self.T_world_tcp.copy()
        pose[:3, 3] -= self.pre_grasp_offset * pose[:3, 2]
        return pose

    def to_json(self) -> dict:
        return {"T_world_tcp": self.T_world_tcp.tolist(), "width": self.width,
                "opening": self.opening, "pre_grasp_offset": self.pre_grasp_offset,
                "score": self.score, "source": self.source}


def _wrist_turn(T_world_tcp: np.ndarray, T_home: np.ndarray) -> float:
    """Angle (rad) between the TCP x axes of a grasp and of the home posture."""
    return float(np.arccos(np.clip(T_world_tcp[:3, 0] @ T_home[:3, 0], -1, 1)))


def candidate_grasps(target: ObjectBelief, others: list[ObjectBelief], T_home: np.ndarray,
                     config: PlannerConfig = PlannerConfig(), confident_only: bool = False,
                     shallow: bool = True, refused: Counter | None = None,
                     refused_poses: list | None = None) -> list[Grasp]:
    """World grasps of ``target`` that pass the geometric filters (1-3), best first: the
    category's canonical grasps posed by the estimate, and top-down grasps over the seen
    top (`grasping.seen_grasps`), ranked below them; ``confident_only``: none placed by a
    pose the scene did not confirm (`is_confident`), which are then not even posed;
    ``shallow``: the seen-top grasps at their shallow depth too, where the category allows;
    ``refused``: counts each refused candidate under its `REFUSALS` reason;
    ``refused_poses``: gets each posed candidate refused, as (world TCP pose, reason)."""
    refused = Counter() if refused is None else refused
    T, kept = upright_frame(target)
    points = None
    if target.points_world is not None and len(target.points_world):
        points = (target.points_world - T[:3, 3]) @ T[:3, :3]
    poses = []  # (name, world pose, feature width, prior)
    table_up = T[2, :3]  # world +z in the canonical frame
    by_pose = pose_confident(target) or not confident_only  # the rule of `is_confident`
    canonical = canonical_grasps(target.category, target.size, points, table_up)
    if not by_pose:
        refused["pose_not_trusted"] += len(canonical)
    for g in canonical if by_pose else []:
        if kept is not None and g.name not in kept:
            continue
        if g.T_obj_tcp[1, 2] < -TOP_DOWN_COS and T[2, 1] > TOP_DOWN_COS:
            # Approaching down the canonical y axis of an object standing up.
            pose = down_to_seen_top(levelled(T) @ g.T_obj_tcp, target)
        else:
            pose = T @ g.T_obj_tcp
        poses.append((g.name, pose, g.width, g.prior))
    for name, pose, prior in seen_top_grasps(target.points_world, target.seen_from,
                                             drop_spill=target.mask_spills,
                                             shallow=shallow and grasps_of(
                                                 target.category).shallow_seen_top):
        # Its feature is what the sweep sees (`_fit` takes the smaller of the two).
        first = not pose_confident(target)
        poses.append((name, pose, GRIPPER_OPENING_M,
                      prior + UNTRUSTED_SEEN_BONUS if first else prior))
    out = []
    for name, pose, feature_width, prior in poses:
        if _repeats_a_failure(pose, target.failed_grasps):
            why = "repeats_a_failure"
            grasp = None
        else:
            grasp, why = _filtered(name, pose, feature_width, prior, target, others, T_home,
                                   config, seen_required=points is not None)
        if grasp is not None:
            out.append(grasp)
            continue
        refused[why] += 1
        if refused_poses is not None:
            refused_poses.append((pose, why))
    return sorted(out, key=lambda gr: -gr.score)


def _repeats_a_failure(pose: np.ndarray, failed: tuple[np.ndarray, ...]) -> bool:
    """Whether ``pose`` (4, 4) is, for a parallel gripper, one of the ``failed`` grasps again:
    its TCP within `FAILED_NEAR_M` and its approach and closing axes within
    `FAILED_NEAR_DEG` (the closing axis either way round)."""
    cos = np.cos(np.radians(FAILED_NEAR_DEG))
    return any(np.linalg.norm(pose[:3, 3] - f[:3, 3]) < FAILED_NEAR_M
               and pose[:3, 2] @ f[:3, 2] > cos and abs(pose[:3, 1] @ f[:3, 1]) > cos
               for f in failed)


def _filtered(name: str, pose: np.ndarray, feature_width: float, prior: float,
              target: ObjectBelief, others: list[ObjectBelief], T_home: np.ndarray,
              config: PlannerConfig, seen_required: bool) -> tuple[Grasp | None, str]:
    """The grasp at ``pose`` after filters 1-3 (slid along its closing axis when that makes
    it fit and clear), scored, and ""; (None, the `REFUSALS` reason of the unslid pose) when
    no slide passes."""
    if pose[2, 2] > config.max_approach_up:
        return None, "approach_from_below"
    flipped = pose @ FLIP
    if _wrist_turn(flipped, T_home) < _wrist_turn(pose, T_home):
        pose = flipped
    first_reason = ""
    for shift in CLOSING_SHIFTS_M:
        shifted = pose.copy()
        shifted[:3, 3] += shift * pose[:3, 1]
        fit, why = _fit(shifted, feature_width, target, seen_required, config)
        if fit is not None:
            width, opening = fit
            if abs(shift) > (opening - width) / 2 - 0.003:
                why = "off_centre"  # the feature would no longer sit between the fingers
            else:
                why = _clear(shifted, opening, target, others, config)
        if why:
            first_reason = first_reason or why
            continue
        score = (prior + 0.3 * float(-pose[2, 2]) - 0.2 * _wrist_turn(pose, T_home) / np.pi
                 - 5.0 * abs(shift))
        return Grasp(shifted, width, config.pre_grasp_offset_m, score, opening, name,
                     target.object_id, prior), ""
    return None, first_reason


def _fit(pose: np.ndarray, feature_width: float, target: ObjectBelief, seen_required: bool,
         config: PlannerConfig) -> tuple[tuple[float, float] | None, str]:
    """((width, opening) of a grasp, ""), or (None, why): its sweep sees nothing, or the
    feature is too wide."""
    seen = observed_width(pose, target.points_world)
    if seen is None and seen_required:
        return None, "nothing_in_sweep"
    width = feature_width if seen is None else min(feature_width, seen)
    if width > GRIPPER_OPENING_M - config.width_margin_m:
        return None, "too_wide"
    return (width, min(GRIPPER_OPENING_M, width + config.opening_play_m)), ""


def _clear(pose: np.ndarray, opening: float, target: ObjectBelief, others: list[ObjectBelief],
           config: PlannerConfig) -> str:
    """"" where the hand is clear of the table and other objects at the grasp and along the
    approach, else what it meets: "table", "neighbour" or "target"."""
    for s in (0.0, 0.25, 0.5, 0.75, 1.0):  # the hand is 6 cm deep: no gap along the way
        p = pose.copy()
        p[:3, 3] -= s * config.pre_grasp_offset_m * pose[:3, 2]
        boxes = hand_boxes(p, opening)
        if s == 0.0 and min(lowest_z(b) for b in boxes) < config.table_clearance_m:
            return "table"
        if any(hits(boxes[0], other, config.object_margin_m) for other in others) or any(
                hits(box, other, config.finger_neighbour_margin_m)
                for other in others for box in boxes[1:]):
            return "neighbour"
        # The palm stays off the target itself, and the open fingers land beside it; a
        # finger that only grazes it (an estimate a few mm off) slides down its side.
        if hits(boxes[0], target, 0.0) or any(hits(box, target, -config.finger_graze_m)
                                               for box in boxes[1:]):
            return "target"
        # Where the target's whole shape is known, the fingers keep off its hidden side too.
        if target.shape_world is not None and any(
                holds_points(box, target.shape_world) for box in boxes[1:]):
            return "target"
    return ""


def plan(target: ObjectBelief, others: list[ObjectBelief], world,
         config: PlannerConfig = PlannerConfig(), confident_only: bool = False,
         shallow: bool = True, path_check=None, refused: Counter | None = None
         ) -> tuple[Grasp | None, str]:
    """The best reachable grasp of ``target``, or None with the failure reason;
    ``confident_only``: none placed by a pose the scene did not confirm (`is_confident`);
    ``shallow``: shallow seen-top grasps allowed (`candidate_grasps`); ``path_check``: a
    callable taking a reached `Grasp` (its ``q_grasp`` solved), False where the controller
    would not follow the path to it (`Episode.path_followed`); ``refused``: counts every
    refused candidate under its `REFUSALS` reason (the leaned ones not counted)."""
    from grasping.controller import home_tcp_pose

    refused = Counter() if refused is None else refused
    T_home = home_tcp_pose(world)
    candidates = candidate_grasps(target, others, T_home, config, confident_only, shallow,
                                  refused)
    if not candidates:
        return None, "no_grasp_found"
    reached = _first_reachable(candidates[:config.max_ik_checks], world, path_check, refused)
    if reached is None:  # too far to come straight down: lean back toward the robot
        # Lazily: a lean is filtered (collision checks) only when IK is to try it.
        leaned = (g for deg in LEAN_DEG for grasp in candidates[:config.max_ik_checks]
                  if (g := _leaned(grasp, deg, target, others, T_home, config)) is not None)
        reached = _first_reachable(islice(leaned, config.max_ik_checks), world, path_check)
    return (reached, "") if reached is not None else (None, "ik_failed")


def _first_reachable(grasps: Iterable[Grasp], world, path_check=None,
                     refused: Counter | None = None) -> Grasp | None:
    """The first of ``grasps`` whose pre-grasp and grasp IK reaches (either way round: the
    same grasp for a parallel gripper), and whose path ``path_check`` (where given) passes,
    with its joint configuration; None if none. ``refused`` counts the grasps checked in
    vain: "ik_unreachable" both ways round, else "path_not_followed"."""
    from grasping.controller import solve_reachability

    for grasp in grasps:
        why = "ik_unreachable"
        for variant in (grasp, _flipped(grasp)):
            ok_pre, q_pre = solve_reachability(world, variant.T_world_pregrasp)
            if not ok_pre:
                continue
            ok, q = solve_reachability(world, variant.T_world_tcp, q_start=q_pre)
            if not ok:
                continue
            variant.q_grasp = q
            if path_check is None or path_check(variant):
                return variant
            why = "path_not_followed"
        if refused is not None:
            refused[why] += 1
    return None


def _leaned(grasp: Grasp, deg: float, target: ObjectBelief, others: list[ObjectBelief],
            T_home: np.ndarray, config: PlannerConfig) -> Grasp | None:
    """A top-down ``grasp`` turned by ``deg`` about its closing axis so that the hand leans
    back toward the robot base (the world origin), through filters 1-3 again; None when it
    is not top-down, its closing axis runs within 30 deg of the base's direction (a turn
    about it brings the wrist little closer), it repeats a failed grasp or it fails the
    filters."""
    T = grasp.T_world_tcp
    if T[2, 2] > -TOP_DOWN_COS:
        return None
    outward = T[:2, 3] / max(float(np.linalg.norm(T[:2, 3])), 1e-9)
    swing = float(np.cross(T[:3, 1], T[:3, 2])[:2] @ outward)  # approach's gain per radian
    if abs(swing) < 0.5:
        return None
    pose = T.copy()
    pose[:3, :3] = Rotation.from_rotvec(np.sign(swing) * np.radians(deg) * T[:3, 1]
                                        ).as_matrix() @ T[:3, :3]
    if _repeats_a_failure(pose, target.failed_grasps):
        return None
    seen = target.points_world is not None and len(target.points_world) > 0
    return _filtered(grasp.source, pose, grasp.width, grasp.prior, target, others, T_home,
                     config, seen_required=seen)[0]


def is_confident(grasp: Grasp, target: ObjectBelief) -> bool:
    """Whether a grasp stands on something checked: a confident pose (`pose_confident`), or
    the seen points themselves (docs/decisions/clearing-round-retries.md)."""
    return pose_confident(target) or grasp.source == SEEN_TOP


def _flipped(grasp: Grasp) -> Grasp:
    """The same grasp turned half about the approach (the fingers swapped), not yet solved."""
    return replace(grasp, T_world_tcp=grasp.T_world_tcp @ FLIP, q_grasp=None)
