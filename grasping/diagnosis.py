"""Where an attempt went wrong: what the hand touched first, in which phase, and what moved.

    watch = AttemptWatch(world, target)
    watch.sample("approach")          # every control tick, naming the phase it is in
    result.diagnosis = watch.summary()

A failed grasp's reason (`missed`, `slipped`, `dropped`, `collision`) says how it
ended; this says where it began to go wrong. For each phase of an attempt
(`PHASES`) the watch records the first contact of the hand or a finger with
the target, a neighbour or the table, how far the target had moved when the
fingers began to close (pushed aside on the way down), how far the TCP was
from the grasp pose then (the hand held short of it by what it met, or by the
arm's own limits, closes on air), and how far each neighbour moved by the end
(dragged along, knocked over).
"""

from __future__ import annotations

import numpy as np

from sim.robot import FINGER_BODIES, HAND_BODY

PHASES = ("transit", "pregrasp", "approach", "close", "lift", "hold")
"""An attempt's phases, in order (`grasping.episode.Episode.execute`)."""
MOVED_M = 0.01
"""A displacement larger than this (m) counts as moved."""
SHORT_M = 0.01
"""A TCP farther than this (m) from its grasp pose when the fingers begin to close fell
short of it."""


class AttemptWatch:
    """Watches one attempt at ``target`` (a `sim.world.SceneObject`) of ``world``, whose
    grasp puts the TCP at ``T_world_tcp`` (4, 4); ``tcp_pose()`` gives the simulated TCP's
    pose (4, 4)."""

    def __init__(self, world, target, T_world_tcp: np.ndarray, tcp_pose,
                 parked: set[int] = frozenset()):
        self.world, self.target = world, target
        self._grasp_position, self._tcp_pose = T_world_tcp[:3, 3].copy(), tcp_pose
        model = world.model
        self._hand = {model.body(b).id for b in (HAND_BODY, *FINGER_BODIES)}
        self._table = world.table_geom_id
        # Contacts are between collision geoms: an object is known by its body.
        self._object_of_body = {o.body_id: o.id for o in world.objects}
        self._start = {o.id: world.T_world_obj(o)[:3, 3].copy() for o in world.objects
                       if o.id not in parked}
        self.first_contact: dict[str, str] = {}
        """Phase -> what the hand met first in it ("target", "neighbour", "table")."""
        self.target_moved_before_close_m: float | None = None
        self.tcp_error_at_close_m: float | None = None

    def _touching(self) -> set[str]:
        model, data = self.world.model, self.world.data
        met = set()
        for c in data.contact[:data.ncon]:
            for hand_geom, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if model.geom_bodyid[hand_geom] not in self._hand:
                    continue
                if other == self._table:
                    met.add("table")
                    continue
                obj = self._object_of_body.get(int(model.geom_bodyid[other]))
                if obj == self.target.id:
                    met.add("target")
                elif obj is not None:
                    met.add("neighbour")
        return met

    def sample(self, phase: str) -> None:
        """One control tick in ``phase``: records the phase's first contact, and at the first
        tick of the closing how far the target has moved and how far the TCP is from the
        grasp."""
        if phase == "close" and self.target_moved_before_close_m is None:
            start = self._start[self.target.id]
            self.target_moved_before_close_m = float(np.linalg.norm(
                self.world.T_world_obj(self.target)[:3, 3] - start))
            self.tcp_error_at_close_m = float(np.linalg.norm(
                self._tcp_pose()[:3, 3] - self._grasp_position))
        if phase in self.first_contact:
            return
        met = self._touching()
        for what in ("neighbour", "table", "target"):  # the worse first, in one tick
            if what in met:
                self.first_contact[phase] = what
                return

    def summary(self) -> dict:
        """``{"first_contact": {phase: what}, "target_moved_before_close_m",
        "tcp_error_at_close_m", "neighbours_moved": [id, ...]}`` (JSON)."""
        moved = [i for i, p in self._start.items() if i != self.target.id
                 and np.linalg.norm(self.world.T_world_obj(self.world.objects[i])[:3, 3] - p)
                 > MOVED_M]
        return {"first_contact": dict(self.first_contact),
                "target_moved_before_close_m": round(self.target_moved_before_close_m or 0.0, 4),
                "tcp_error_at_close_m": round(self.tcp_error_at_close_m or 0.0, 4),
                "neighbours_moved": moved}


def where_it_went_wrong(diagnosis: dict | None) -> str:
    """A failed attempt's first trouble, in a word: the hand met a neighbour or the table
    before the lift; it met the target before the closing and stopped short of the grasp
    ("target in approach, hand short") or did not ("target in approach": a finger brushed
    it on the way down); it stopped short touching nothing ("hand short"); the target was
    pushed before the fingers closed; a neighbour moved; or "" for none of these."""
    if not diagnosis:
        return ""
    contacts = diagnosis.get("first_contact", {})
    short = diagnosis.get("tcp_error_at_close_m", 0.0) > SHORT_M
    for phase in ("transit", "pregrasp", "approach", "close"):
        what = contacts.get(phase)
        if what in ("neighbour", "table"):
            return f"{what} in {phase}"
        if what == "target" and phase != "close":
            return f"target in {phase}" + (", hand short" if short else "")
    if short:
        return "hand short"
    if diagnosis.get("target_moved_before_close_m", 0.0) > MOVED_M:
        return "target pushed before closing"
    if diagnosis.get("neighbours_moved"):
        return "neighbour moved"
    return ""
