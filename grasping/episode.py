"""Pick-up episodes: perceive -> plan -> execute -> score, object after object.

Perceive renders the default camera through the sensor model (depth noise,
RGB exposure and noise; seeded by the episode's seed and the perception's
count) and reads the frame (`grasping.perceive`): detections from the
learned detector (or, labelled as such, the renderer's instance masks),
poses from the estimator (INKL-Pose by default; ``oracle`` reads the
simulator's ground truth and is labelled as such; ``geometric`` is the
baseline). Plan (`grasping.planner`),
execute with the mink controller through pre-grasp, approach, close, lift
and hold, and score by the success rule. A picked object is parked on the
floor beside the table; a failed one stays where it ended. One object's
failure never ends the episode.

Two ways through a scene:

- `Episode.run`: every object once, in the clutter order (the single-object
  grasp benchmark's first-attempt success);
- `Episode.clear`: VGN's clearing round. Until the table is clear, no grasp
  is found for any object left, or two attempts in a row fail; every
  attempt starts from a fresh render and perception of the scene as it now
  is, and a failed object stays and may be tried again (after the others:
  the object that just failed goes to the back of the order), with a grasp
  other than the ones that failed on it. Grasps placed by the pose of an
  object a grasp already failed on, or by a pose the scene did not confirm
  (`ObjectBelief.pose_trusted`), are not tried (what trying them gave:
  docs/decisions/clearing-round-retries.md). Reports GSR (successes /
  attempts) and DR (objects removed / objects);
- `Episode.clear` with ``moves``: the same, with pushes (`grasping.pushes`)
  where no object has a grasp or two grasps in a row failed, each push one
  action of the same budget; GSR stays over grasps, and the pushes are
  reported beside it.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from grasping.belief import ObjectBelief, pick_order
from grasping.categories import grasps_of
from grasping.controller import ArmController, ControllerConfig, home_tcp_pose
from grasping.diagnosis import AttemptWatch
from grasping.perceive import perceive_frame
from grasping.planner import Grasp, PlannerConfig, plan
from grasping.pushes import Push, PushConfig, plan_push
from grasping.report import ClearingRound, PickResult, PushResult
from grasping.success import HoldMonitor, SuccessConfig, com_height
from perception.types import Detection
from sim.render import Frame, FrameRenderer
from sim.robot import MAX_FINGER_OPENING_M
from sim.sensor import SensorModel
from sim.world import FLOOR_Z, World

RESEATED_M = 0.02
"""A pushed object that moved this far (m) is seen afresh: the grasps that failed on it,
placed where it was, no longer count against its pose."""
UNCLAIMED_ID = -1
"""Object id of the unclaimed points among a target's neighbours (no object has it)."""


@dataclass(frozen=True)
class EpisodeConfig:
    """Timing of the pick phases (docs/grasp-physics.md)."""

    transit_s: float = 1.5
    """Home -> above the pre-grasp."""
    pregrasp_s: float = 1.0
    """Down to the pre-grasp."""
    approach_s: float = 1.0
    clearance_m: float = 0.10
    """Transit height above the tallest object, so the hand never sweeps through one."""
    lift_m: float = 0.15
    lift_s: float = 1.5
    hold_s: float = 2.0
    retreat_s: float = 1.5
    video_fps: float = 12.0
    """Frames per second of simulated time written to the video (0 = none)."""
    controller: ControllerConfig = ControllerConfig()
    planner: PlannerConfig = PlannerConfig()
    pushes: PushConfig = PushConfig()
    success: SuccessConfig = SuccessConfig()


class Episode:
    """Runs the picks of one world; optional video and viewer hooks."""

    def __init__(self, world: World, estimator, config: EpisodeConfig = EpisodeConfig(),
                 record_video: bool = False, on_tick=None, on_plan=None,
                 sensor: SensorModel | None = SensorModel(), seed: int = 0, detector=None):
        """``detector``: an `perception.detector.instances.InstanceDetector` whose detections the
        estimator works from; None takes the renderer's masks (labelled so in reports)."""
        self.world, self.estimator, self.config = world, estimator, config
        self.detector = detector
        self.sensor, self.seed = sensor, seed
        self.perceptions = 0
        self.controller = ArmController(world, config.controller)
        self.renderer = FrameRenderer(world)
        self.frames: list[np.ndarray] = []
        self.record_video = record_video and config.video_fps > 0
        self._since_frame = 0.0
        self.on_tick = on_tick
        self.on_plan = on_plan
        self.parked: set[int] = set()
        self.attempted: set[int] = set()
        self.last_frame: Frame | None = None
        self.last_beliefs: dict[int, ObjectBelief] = {}
        self.last_unclaimed = np.zeros((0, 3))
        """World points of the last perception that no mask claimed (`neighbours`)."""
        self.last_estimates: dict = {}
        self.last_detections: dict[int, Detection] = {}
        self.last_perception: dict = {}
        self.last_grasp: Grasp | None = None
        self.last_refusals: dict[int, Counter] = {}
        """Per object, the candidate grasps each filter refused in the last `first_grasp`."""
        self.last_push_refusals: dict[int, Counter] = {}
        """Per object, the candidate pushes each check refused in the last push planned."""

    # -- hooks ----------------------------------------------------------------------------
    def _tick(self) -> None:
        dt = self.config.controller.control_dt
        if self.record_video:
            self._since_frame += dt
            if self._since_frame >= 1.0 / self.config.video_fps - 1e-9:
                self._since_frame = 0.0
                self.frames.append(self.renderer.render_rgb())
        if self.on_tick is not None:
            self.on_tick()

    # -- perception ---------------------------------------------------------------------
    def perceive(self, propose: bool = False) -> tuple[dict[int, ObjectBelief], dict[int, dict]]:
        """Renders the scene as it now is through the sensor model and perceives it
        (`perceive.perceive_frame`): the beliefs and the estimates as JSON, by object id.
        ``propose``: the last frame again, with the objects the detector missed proposed
        from its depth (no new render)."""
        if propose and self.last_frame is not None:
            frame = self.last_frame
        else:
            frame = self.renderer.render()
            if self.sensor is not None:
                rng = np.random.default_rng([self.seed, self.perceptions, 0x5E45])
                frame = self.sensor.apply(frame, rng)
            self.perceptions += 1
        seen = perceive_frame(frame, self.world, self.estimator, self.detector, self.parked,
                              propose=propose)
        self.last_frame, self.last_beliefs, self.last_unclaimed = (
            frame, seen.beliefs, seen.unclaimed)
        self.last_perception = seen.summary
        self.last_detections, self.last_estimates = seen.detections, seen.estimates
        return seen.beliefs, seen.raw

    def neighbours(self, beliefs: dict[int, ObjectBelief], target: ObjectBelief
                   ) -> list[ObjectBelief]:
        """What a grasp of ``target`` keeps clear of: the other objects, and the points of the
        last perception no mask claimed (`UNCLAIMED_ID`: an object the detector missed)."""
        others = [b for b in beliefs.values() if b.object_id != target.object_id]
        if len(self.last_unclaimed):
            others.append(ObjectBelief(UNCLAIMED_ID, "unclaimed", np.eye(4), np.zeros(3),
                                       self.last_unclaimed))
        return others

    def _unseen_reason(self) -> str:
        """The failure reason of an object that got no estimate to plan from."""
        return "nothing_detected" if self.detector is not None else "no_grasp_found"

    # -- picking ------------------------------------------------------------------------
    def run(self, max_picks: int | None = None) -> list[PickResult]:
        """Picks every object once (nearest first), re-perceiving before each pick."""
        results: list[PickResult] = []
        while len(self.attempted) < len(self.world.objects):
            if max_picks is not None and len(results) >= max_picks:
                break
            results += self.pick_next()
        return results

    def pick_next(self) -> list[PickResult]:
        """Perceives and picks the next object (nearest first); [] when all were tried."""
        attempted, results = self.attempted, []
        if len(attempted) >= len(self.world.objects):
            return results
        start = time.perf_counter()
        beliefs, raw = self.perceive()
        remaining = [b for b in pick_order(list(beliefs.values()))
                     if b.object_id not in attempted]
        if not remaining:
            # Objects left without a valid estimate (or hidden): record and stop.
            for o in self.world.objects:
                if o.id not in attempted:
                    attempted.add(o.id)
                    estimate = raw.get(o.id)
                    reason = (estimate or {}).get("reason") or "not detected"
                    results.append(PickResult(
                        o.id, o.category, False,
                        "no_grasp_found" if estimate is not None else self._unseen_reason(),
                        estimate={"valid": False, "reason": reason},
                        wall_s=time.perf_counter() - start, perception=self.last_perception))
            return results
        target = remaining[0]
        attempted.add(target.object_id)
        others = self.neighbours(beliefs, target)
        result = self.pick(target, others, raw.get(target.object_id))
        result.wall_s = time.perf_counter() - start
        result.perception = self.last_perception
        results.append(result)
        return results

    def on_table(self) -> list[int]:
        """Ids of the objects still on the table (not picked, not knocked off it)."""
        return [o.id for o in self.world.objects
                if o.id not in self.parked and self.world.on_table(o)]

    def clear(self, max_attempts: int | None = None, moves: bool = False) -> ClearingRound:
        """One clearing round (VGN's protocol); see the module docstring. ``moves``: with
        pushes (`grasping.pushes`): where no object left has a grasp, or after two failed
        grasps in a row, the best push is made and the scene perceived again; a push is one
        action of the round's budget (``max_attempts``, 2n + 2), and the round stops only
        where neither a grasp nor a push is found."""
        n = len(self.world.objects)
        limit = max_attempts if max_attempts is not None else 2 * n + 2
        attempts: list[PickResult] = []
        pushes: list[PushResult] = []
        stopped, failed_last, push_first = "attempt limit", None, False
        failures_in_a_row = 0  # failed grasps since the last success or push
        failed_grasps: dict[int, list[np.ndarray]] = {}  # by object: not planned again
        while len(attempts) + len(pushes) < limit:
            left = set(self.on_table())
            if not left:
                stopped = "table clear"
                break
            start = time.perf_counter()
            result = None
            if not push_first:
                result = self._next_attempt(left, failed_grasps, failed_last)
                if result is None and self.detector is not None:
                    # Before the round stops: what the depth shows and no detection claims
                    # may be an object the detector missed (a texture it never saw).
                    result = self._next_attempt(left, failed_grasps, failed_last, propose=True)
            if result is None and moves:
                pushed = self.make_push(left, push_first, set(failed_grasps))
                if pushed is not None:
                    pushed.wall_s = time.perf_counter() - start
                    pushes.append(pushed)
                    if pushed.moved_m > RESEATED_M:  # its failed grasps were placed elsewhere
                        failed_grasps.pop(pushed.object_id, None)
                    push_first, failures_in_a_row = False, 0
                    continue
            if result is None:
                if push_first:
                    stopped = "two failures in a row"
                else:
                    unseen = self.detector is not None and not left & set(self.last_detections)
                    stopped = "nothing detected" if unseen else "no grasp found"
                break
            result.wall_s = time.perf_counter() - start
            result.perception = self.last_perception
            attempts.append(result)
            for p in pushes:
                p.made_graspable |= p.object_id == result.object_id
            failed_last = None if result.success else result.object_id
            if not result.success and result.grasp is not None:
                failed_grasps.setdefault(result.object_id, []).append(
                    np.asarray(result.grasp["T_world_tcp"]))
            failures_in_a_row = 0 if result.success else failures_in_a_row + 1
            if failures_in_a_row >= 2:
                if not moves:
                    stopped = "two failures in a row"
                    break
                push_first = True  # the grasps left promise little: a push before the next
        # Why each object left had no grasp, by filter, where the round stopped on that.
        refusals = self.last_refusals if stopped == "no grasp found" else {}
        push_refusals = self.last_push_refusals if moves and stopped == "no grasp found" else {}
        still_on_table = [{"object_id": i, "category": self.world.objects[i].category,
                           "seen": i in self.last_beliefs,
                           "failed": sum(a.object_id == i for a in attempts),
                           **({"refused": dict(refusals[i].most_common())}
                              if i in refusals else {}),
                           **({"pushes_refused": dict(push_refusals[i].most_common())}
                              if push_refusals.get(i) else {})}
                          for i in self.on_table()]
        return ClearingRound(self.seed, n, attempts, stopped, still_on_table, pushes, moves)

    def _next_attempt(self, left: set[int], failed_grasps: dict, failed_last: int | None,
                      propose: bool = False) -> PickResult | None:
        """Perceives the scene and executes the first confident grasp of the objects
        ``left``, in the pick order; None when none has one. ``propose``: the last frame,
        with objects proposed from its depth (`perceive`)."""
        beliefs, raw = self.perceive(propose)  # renders only: ``left`` still holds
        # A failed grasp is evidence against the pose it was placed by: the object's pose no
        # longer places confident grasps (`belief.pose_confident`), and the grasps that
        # failed are not repeated.
        beliefs = {i: replace(b, failed_grasps=tuple(failed_grasps[i]))
                   if i in failed_grasps else b for i, b in beliefs.items()}
        order = [b for b in pick_order(list(beliefs.values())) if b.object_id in left]
        if failed_last is not None:  # the object that just failed goes to the back
            order.sort(key=lambda b: b.object_id == failed_last)
        return self._first_graspable(order, beliefs, raw)

    def _first_graspable(self, order: list[ObjectBelief], beliefs: dict, raw: dict
                         ) -> PickResult | None:
        """Executes the first grasp `first_grasp` finds; None when no object has one."""
        found = self.first_grasp(order, beliefs)
        return None if found is None else self._attempt(*found, raw)

    def first_grasp(self, order: list[ObjectBelief], beliefs: dict
                    ) -> tuple[ObjectBelief, list[ObjectBelief], Grasp] | None:
        """Plans the objects in ``order`` and returns the first grasp found, with its target
        and the neighbours it keeps clear of; None when no object has one. Confident grasps
        (`planner.is_confident`) come first, for every object; then the shallow seen-top
        grasps of a camera (`seen_grasps.SHALLOW_DEPTH_M`), after every other object's: tried
        first where a camera's other grasps met a neighbour, they missed on cameras the
        full-depth ones took later (docs/decisions/clearing-round-retries.md)."""
        planner = self.config.planner
        passes = [(order, False),
                  ([t for t in order if grasps_of(t.category).shallow_seen_top], True)]
        self.last_refusals = {}
        for targets, shallow in passes:
            for target in targets:
                others = self.neighbours(beliefs, target)
                refused = self.last_refusals.setdefault(target.object_id, Counter())
                grasp, _ = plan(target, others, self.world, planner, confident_only=True,
                                shallow=shallow, path_check=self.path_followed,
                                refused=refused)
                if grasp is not None:
                    return target, others, grasp
        return None

    def _attempt(self, target: ObjectBelief, others: list[ObjectBelief], grasp: Grasp,
                 raw: dict) -> PickResult:
        """Executes a planned grasp of a clearing round (after the viewer's plan hook)."""
        self.last_grasp = grasp
        if self.on_plan is not None:
            self.on_plan(target, others, grasp)
        result = self.execute(grasp)
        result.estimate = raw.get(target.object_id)
        return result

    def pick(self, target: ObjectBelief, others: list[ObjectBelief],
             estimate: dict | None) -> PickResult:
        obj = self.world.objects[target.object_id]
        grasp, reason = plan(target, others, self.world, self.config.planner,
                             path_check=self.path_followed)
        self.last_grasp = grasp
        if self.on_plan is not None:
            self.on_plan(target, others, grasp)
        if grasp is None:
            return PickResult(obj.id, obj.category, False, reason, estimate=estimate)
        result = self.execute(grasp)
        result.estimate = estimate
        return result

    def _above(self, pose: np.ndarray) -> np.ndarray:
        """``pose`` raised to transit height: `clearance_m` above the tallest object left."""
        above = pose.copy()
        tallest = max((self.world.T_world_obj(o)[2, 3] + np.linalg.norm(o.instance.size) / 2
                       for o in self.world.objects if o.id not in self.parked), default=0.0)
        above[2, 3] = max(above[2, 3], tallest + self.config.clearance_m)
        return above

    def approach_path(self, grasp: Grasp) -> list[tuple[np.ndarray, float]]:
        """The TCP poses (4, 4) `execute` moves to before it closes, with each move's
        duration (s): above the pre-grasp at transit height, the pre-grasp, the grasp."""
        cfg = self.config
        return [(self._above(grasp.T_world_pregrasp), cfg.transit_s),
                (grasp.T_world_pregrasp, cfg.pregrasp_s), (grasp.T_world_tcp, cfg.approach_s)]

    def push_path(self, push: Push) -> list[tuple[np.ndarray, float]]:
        """The TCP poses (4, 4) `execute_push` moves through, with each move's duration (s):
        above the start at transit height, the start, the end."""
        cfg = self.config
        travel = float(np.linalg.norm(push.T_world_end[:3, 3] - push.T_world_start[:3, 3]))
        return [(self._above(push.T_world_start), cfg.transit_s),
                (push.T_world_start, cfg.pregrasp_s),
                (push.T_world_end, max(0.5, travel / cfg.pushes.speed_m_s))]

    def push_path_followed(self, push: Push) -> bool:
        """Whether the controller's IK would follow `push_path` (as `path_followed`)."""
        error = self.controller.commanded_path_error(self.push_path(push))
        return error <= self.config.planner.path_tolerance_m

    def make_push(self, left: set[int], perceive_first: bool = False,
                  failed: set[int] = frozenset()) -> PushResult | None:
        """Plans the best push of the objects ``left`` from the last perception (a new one
        first where ``perceive_first``) and makes it; None when no push is found.
        ``failed``: the objects a grasp failed on (`grasping.pushes.plan_push`)."""
        if perceive_first:
            self.perceive()
        # An object whose grasps no neighbour blocked has none even alone: it may be tipped.
        tippable = {i for i, why in self.last_refusals.items() if why and not why["neighbour"]}
        # One whose grasps the arm's reach refused may be slid where they are reached.
        out_of_reach = {i for i, why in self.last_refusals.items()
                        if why and (why["ik_unreachable"] or why["path_not_followed"])}
        self.last_push_refusals = {}
        push = plan_push(self.last_beliefs, left, self.world, self.neighbours,
                         self.config.pushes, path_check=self.push_path_followed,
                         reseat=failed | out_of_reach, tippable=tippable,
                         refused=self.last_push_refusals)
        return None if push is None else self.execute_push(push)

    def execute_push(self, push: Push) -> PushResult:
        """Moves the closed hand along `push_path`, lifts it and goes home."""
        cfg, ctl = self.config, self.controller
        obj = self.world.objects[push.object_id]
        on_table = set(self.on_table())
        before = self.world.T_world_obj(obj)[:3, 3].copy()
        closed = float(self.world.model.actuator(ctl.gripper_actuator).ctrlrange[0])
        ctl.sync()
        for pose, duration in self.push_path(push):
            ctl.move(pose, duration, closed, settle=0.0, on_tick=self._tick)
        lifted = push.T_world_end.copy()
        lifted[2, 3] += cfg.lift_m
        ctl.move(lifted, cfg.lift_s, closed, settle=0.3, on_tick=self._tick)
        self._finish(obj, False)
        moved = float(np.linalg.norm(self.world.T_world_obj(obj)[:3, 3] - before))
        knocked_off = sorted(on_table - set(self.on_table()))
        return PushResult(obj.id, obj.category, push.kind, moved, knocked_off, push.to_json())

    def path_followed(self, grasp: Grasp) -> bool:
        """Whether the controller's IK, following `approach_path` from the posture now, ends
        each move within `PlannerConfig.path_tolerance_m` of its pose (the planner's
        ``path_check``)."""
        error = self.controller.commanded_path_error(self.approach_path(grasp))
        return error <= self.config.planner.path_tolerance_m

    def execute(self, grasp: Grasp) -> PickResult:
        """Runs the phases of one grasp and scores it."""
        cfg, ctl = self.config, self.controller
        obj = self.world.objects[grasp.object_id]
        # Where it rests now, not where the scene began: in a clearing round an object
        # falls when what it rested on is picked (a lift measured from its first height
        # would fail it), or is knocked up onto another.
        rest_height = com_height(self.world, obj)
        others_before = {o.id: self.world.T_world_obj(o)[:3, 3].copy()
                         for o in self.world.objects if o.id != obj.id and o.id not in self.parked}
        ctl.sync()
        diagnosis = AttemptWatch(self.world, obj, grasp.T_world_tcp, ctl.tcp_pose, self.parked)

        def in_phase(phase: str):
            def tick():
                diagnosis.sample(phase)
                self._tick()
            return tick

        open_command = grasp.opening / 2  # the actuator commands one finger's opening
        (above, transit_s), (pregrasp, pregrasp_s), (at, approach_s) = self.approach_path(grasp)
        ctl.move(above, transit_s, open_command, settle=0.0, on_tick=in_phase("transit"))
        ctl.move(pregrasp, pregrasp_s, open_command, on_tick=in_phase("pregrasp"))
        ctl.move(at, approach_s, open_command, settle=0.2, on_tick=in_phase("approach"))
        ctl.close_gripper(grasp.T_world_tcp, start=open_command, on_tick=in_phase("close"))
        closed = float(self.world.model.actuator(ctl.gripper_actuator).ctrlrange[0])
        monitor = HoldMonitor(self.world, obj, rest_height, cfg.success)
        dt = cfg.controller.control_dt

        def watch(phase: str):
            def tick():
                monitor.sample(dt)
                diagnosis.sample(phase)
                self._tick()
            return tick

        lifted = grasp.T_world_tcp.copy()
        lifted[2, 3] += cfg.lift_m
        ctl.move(lifted, cfg.lift_s, closed, settle=0.0, on_tick=watch("lift"))
        ctl.hold(lifted, cfg.hold_s, closed, on_tick=watch("hold"))
        success, reason, clean = monitor.verdict()
        knocked = [i for i, p in others_before.items()
                   if np.linalg.norm(self.world.T_world_obj(self.world.objects[i])[:3, 3] - p)
                   > 0.02]
        if not success and knocked:
            reason = "collision"
        grasp_json = grasp.to_json()
        summary = diagnosis.summary()
        self._finish(obj, success)
        return PickResult(obj.id, obj.category, success, reason, clean, grasp=grasp_json,
                          diagnosis=summary)

    def _finish(self, obj, success: bool) -> None:
        """Parks a picked object beside the table, opens the hand and goes home."""
        if success:
            self.park(obj)
        home = home_tcp_pose(self.world)
        self.controller.sync()
        self.controller.move(home, self.config.retreat_s, MAX_FINGER_OPENING_M, settle=0.2,
                             on_tick=self._tick)

    def park(self, obj) -> None:
        """Moves an object off the table onto the floor beside it, out of every later frame
        and pick (a picked object; `benchmarks.grasp_ceiling` takes objects away so)."""
        data = self.world.data
        slot = len(self.parked)
        data.qpos[obj.qpos_adr:obj.qpos_adr + 3] = [-0.5, -0.5 + 0.2 * slot, FLOOR_Z + 0.2]
        data.qvel[obj.dof_adr:obj.dof_adr + 6] = 0.0
        self.parked.add(obj.id)
        mujoco.mj_forward(self.world.model, data)

    def close(self) -> None:
        self.renderer.close()
