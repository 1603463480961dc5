"""Dropping a pile: the objects of a ``pile`` layout fall one after another and settle.

VGN's and GIGA's pile scenes, in this world: the arm turns aside, each object
starts parked on the floor beside the table; in turn it is lifted to its drop pose (a random
orientation, its lowest point 10-30 cm above the highest object near its drop
point, or the table), let go, and stepped until everything rests. A drop that
keeps the pile moving after `PILE_SETTLE_S`, or leaves an object off the table or out
of the arm's reach, is undone (the world put back as it was before it) and the object
dropped again from a pose drawn afresh, up to `REDROPS` times; only then is the pile
refused with its reason (`PileError`), and `sim.world.World.from_layout` drops the
same objects again from another draw.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from scenes.layout import LayoutError
from sim.table import in_reach

PILE_SETTLE_S = 6.0
"""Simulated time (s) each drop may take to come to rest."""
REST_SPEED = 0.02
"""Largest object speed (m/s; rad/s x 0.1 m) that counts as at rest in a pile: a can
rolling slowly over a bowl (0.1 rad/s) would take tens of seconds to stop; it is stopped
(its velocity zeroed) once the pile is down."""
NEAR_M = 0.15
"""Objects whose centre lies this close (m, in the plane) to a drop point raise its height."""
REDROPS = 6
"""Times an object whose drop failed is dropped again, from a pose drawn afresh (seeded by
the object and the attempt), before the pile is refused."""


class PileError(LayoutError):
    """A pile that did not settle, or lost an object off the table."""


def park_pile(world) -> None:
    """Puts every object still to be dropped on the floor far from the table, apart."""
    floor_z = float(world.model.geom("floor").pos[2])
    for slot, obj in enumerate(o for o in world.objects if o.placement.dropped):
        world.data.qpos[obj.qpos_adr:obj.qpos_adr + 7] = [-2.0 - 0.6 * slot, 2.5,
                                                         floor_z + 0.3, 1.0, 0.0, 0.0, 0.0]
        world.data.qvel[obj.dof_adr:obj.dof_adr + 6] = 0.0
    mujoco.mj_forward(world.model, world.data)


def drop_pile(world) -> float:
    """Drops every parked object (`park_pile`) in order; returns the simulated time taken.

    Raises `PileError` naming the object that did not settle or fell off the table, after
    `REDROPS` fresh drops of it failed too.
    """
    model, data = world.model, world.data
    dropped = [o for o in world.objects if o.placement.dropped]
    stow_arm(world)
    total = 0.0
    for k, obj in enumerate(dropped):
        before = _state(data)
        for attempt in range(REDROPS + 1):
            pose = _drop_pose(obj, attempt)
            try:
                total += _drop(world, obj, dropped, *pose)
                _check_resting(world, dropped[:k + 1])
                break
            except PileError:
                if attempt == REDROPS:
                    raise
                _restore(model, data, before)
    data.qvel[:] = 0.0  # what still creeps, stops
    world.home()  # back over the pile, which now lies below the hand
    return total


def _drop_pose(obj, attempt: int) -> tuple[float, float, tuple, float]:
    """(x, y, quaternion w x y z, drop height) of an object's ``attempt``-th drop: its
    placement's at first, then drawn afresh over the pile region (seeded by the object)."""
    p = obj.placement
    if attempt == 0:
        return p.x, p.y, p.drop_quat, p.drop_height
    from scenes.layout import PickArea

    area = PickArea()
    rng = np.random.default_rng([p.instance_seed, obj.id, attempt, 0x9E1E])
    half = area.pile_side / 2
    x, y = (np.asarray(area.pile_centre) + rng.uniform(-half, half, 2)).tolist()
    q = Rotation.random(random_state=rng).as_quat()  # (x, y, z, w)
    return x, y, (q[3], q[0], q[1], q[2]), float(rng.uniform(*area.drop_range))


def _drop(world, obj, dropped, x: float, y: float, quat, height: float) -> float:
    """Lets ``obj`` fall from (x, y), turned by ``quat``, its lowest point ``height`` above
    what lies below; returns the simulated time it took to come to rest."""
    model, data = world.model, world.data
    w, qx, qy, qz = quat
    R = Rotation.from_quat([qx, qy, qz, w]).as_matrix()
    corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5)
                        for sz in (-.5, .5)]) * obj.instance.size
    lowest = float((corners @ R.T)[:, 2].min())
    below = max([0.0] + [_top(world, o) for o in dropped if o is not obj
                         and world.on_table(o) and np.hypot(*(_xy(world, o)
                                                                - [x, y])) < NEAR_M])
    data.qpos[obj.qpos_adr:obj.qpos_adr + 7] = [x, y, below + height - lowest, w, qx, qy, qz]
    data.qvel[obj.dof_adr:obj.dof_adr + 6] = 0.0
    mujoco.mj_forward(model, data)
    return _settle(world, obj)


def _check_resting(world, objects) -> None:
    """`PileError` for the first of ``objects`` off the table or out of the arm's reach."""
    for obj in objects:
        if not world.on_table(obj):
            raise PileError(f"object {obj.id} ({obj.category}) fell off the table when the"
                            " pile was dropped")
        x, y = world.data.xpos[obj.body_id][:2]
        if not in_reach((x, y)):
            raise PileError(f"object {obj.id} ({obj.category}) rolled out of the arm's reach"
                            f" (to x {x:.2f} m, y {y:.2f} m) when the pile was dropped")


def _state(data) -> dict:
    return {name: getattr(data, name).copy() for name in ("qpos", "qvel", "act", "ctrl",
                                                           "qacc_warmstart")} | \
        {"time": float(data.time)}


def _restore(model, data, state: dict) -> None:
    for name, value in state.items():
        if name == "time":
            data.time = value
        else:
            getattr(data, name)[:] = value
    mujoco.mj_forward(model, data)


def stow_arm(world) -> None:
    """Turns the arm's base joint a quarter turn, holding it there: at home the hand hangs
    40 cm over the pile's region, where falling objects would land on it."""
    if not world.has_robot:
        return
    q = world.data.qpos[world.arm_qpos_adr].copy()
    q[0] += np.pi / 2
    world.data.qpos[world.arm_qpos_adr] = q
    world.data.ctrl[:len(q)] = q
    mujoco.mj_forward(world.model, world.data)


def _settle(world, obj) -> float:
    steps = int(round(PILE_SETTLE_S / world.model.opt.timestep))
    for k in range(steps):
        mujoco.mj_step(world.model, world.data)
        t = (k + 1) * world.model.opt.timestep
        if k % 25 == 24 and t > 0.3 and world.max_object_speed() < REST_SPEED:
            return t
    raise PileError(f"the pile did not settle within {PILE_SETTLE_S:.0f} s after object"
                    f" {obj.id} ({obj.category}) was dropped (still moving at"
                    f" {world.max_object_speed():.3f} m/s)")


def _xy(world, obj) -> np.ndarray:
    return world.data.xpos[obj.body_id][:2].copy()


def _top(world, obj) -> float:
    """Height (m) of an object's highest point, from its box and pose."""
    T = world.T_world_obj(obj)
    corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5)
                        for sz in (-.5, .5)]) * obj.instance.size
    return float((corners @ T[:3, :3].T)[:, 2].max() + T[2, 3])
