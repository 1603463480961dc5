"""What an episode records: each attempt (`PickResult`), a clearing round
(`ClearingRound`, with its GSR and DR) and `inkl-grasp pick`'s report.json
(`EpisodeReport`, docs/design.md)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class PickResult:
    object_id: int
    category: str
    success: bool
    reason: str
    clean: bool = False
    estimate: dict | None = None
    grasp: dict | None = None
    wall_s: float = 0.0
    perception: dict | None = None
    """Where the masks came from and, with the detector, how many it found and which it
    set aside (`grasping.detections.Rejected`)."""
    diagnosis: dict | None = None
    """What the hand met first in each phase and what moved (`grasping.diagnosis`)."""

    def to_json(self) -> dict:
        return {"object_id": self.object_id, "category": self.category,
                "success": self.success, "reason": self.reason, "clean": self.clean,
                "estimate": self.estimate, "grasp": self.grasp, "wall_s": self.wall_s,
                "perception": self.perception, "diagnosis": self.diagnosis}


@dataclass
class PushResult:
    """One push of a clearing round with moves (`grasping.pushes`)."""

    object_id: int
    category: str
    kind: str
    """"slide" or "tip" (`grasping.pushes.KINDS`)."""
    moved_m: float
    """How far the pushed object's centre moved (m)."""
    knocked_off: list[int] = field(default_factory=list)
    """Objects the push put off the table (lost: never counted as removed)."""
    push: dict | None = None
    wall_s: float = 0.0
    made_graspable: bool = False
    """Whether a grasp of the pushed object was planned and tried after the push."""

    def to_json(self) -> dict:
        return {"object_id": self.object_id, "category": self.category, "kind": self.kind,
                "moved_m": self.moved_m, "knocked_off": self.knocked_off, "push": self.push,
                "wall_s": self.wall_s, "made_graspable": self.made_graspable}


@dataclass
class ClearingRound:
    """The attempts of one clearing round and why it stopped."""

    seed: int
    objects: int
    attempts: list[PickResult]
    stopped: str
    """"table clear", "no grasp found", "nothing detected" (the detector found no object
    left on the table), "two failures in a row" or "attempt limit"."""
    left: list[dict] = field(default_factory=list)
    """The objects still on the table when it stopped: ``{"object_id", "category", "seen"
    (an estimate of it came out of the round's last perception), "failed" (attempts on it
    that failed), "refused" (where the round stopped on "no grasp found": how many of its
    candidate grasps each filter refused, `grasping.planner.REFUSALS`)}``."""
    pushes: list[PushResult] = field(default_factory=list)
    """The round's pushes, in order (a round with moves; none in the strict protocol)."""
    moves: bool = False
    """Whether pushes were allowed (each one action of the 2n + 2)."""

    @property
    def removed(self) -> int:
        return sum(r.success for r in self.attempts)

    @property
    def gsr(self) -> float | None:
        """Grasp success rate: successes / attempts; None with no attempt (no rate, not 100 %:
        shown as "-")."""
        return self.removed / len(self.attempts) if self.attempts else None

    @property
    def dr(self) -> float:
        """Declutter rate: objects removed / objects in the scene."""
        return self.removed / self.objects

    def summary(self) -> dict:
        out = {**summary(self.attempts), "objects": self.objects, "removed": self.removed,
               "gsr": self.gsr, "dr": self.dr, "stopped": self.stopped, "left": self.left}
        if self.moves:
            out |= {"moves": True, "pushes": [p.to_json() for p in self.pushes],
                    "pushed": len(self.pushes),
                    "made_graspable": sum(p.made_graspable for p in self.pushes)}
        return out


def summary(results: list[PickResult]) -> dict:
    return {"attempted": len(results), "succeeded": sum(r.success for r in results),
            "clean": sum(r.clean and r.success for r in results)}


@dataclass
class EpisodeReport:
    """report.json of `inkl-grasp pick` (docs/design.md), for either way through a scene."""

    seed: int
    estimator: str
    picks: list[PickResult] = field(default_factory=list)
    """Every attempt, in order, each with its reason."""
    world: dict = field(default_factory=dict)
    """How the world looked and was sensed (``{"textures": bool, "sensor": bool}``)."""
    clearing: ClearingRound | None = None
    """The clearing round the picks came from (None: every object once)."""

    def to_json(self) -> dict:
        stats = self.clearing.summary() if self.clearing is not None else summary(self.picks)
        return {"seed": self.seed, "estimator": self.estimator, "world": self.world,
                "protocol": "clear" if self.clearing is not None else "once",
                "picks": [p.to_json() for p in self.picks], "summary": stats}
