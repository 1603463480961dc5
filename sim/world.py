"""The MuJoCo world: a table, the Panda at the origin facing +x, category objects, a camera.

Built on MjSpec from a `scenes.layout` list of placements. Object bodies carry
their canonical NOCS frame (origin at the box centre, +y up), so an object's
body pose *is* T_world_obj of docs/design.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from scenes.errors import UserError
from scenes.instance import HANDLE_PART, ObjectInstance, Primitive
from scenes.layout import Placement, sample_layout
from scenes.looks import scene_look
from scenes.registry import make_instance
from sim.camera import CameraConfig, look_at, mujoco_camera_rotation, opencv_pose_from_mujoco
from sim.pile import PileError, drop_pile, park_pile
from sim.robot import (
    HOME_QPOS,
    MAX_FINGER_OPENING_M,
    GripperConfig,
    arm_qpos_addresses,
    finger_qpos_addresses,
    panda_spec,
)
from sim.table import over_table

CAMERA_NAME = "view"
TABLE_GEOM = "table"
FLOOR_Z = -0.75
"""The floor under the table: where picked objects are parked and dropped ones land."""
VISUAL_GROUP, COLLISION_GROUP = 2, 3
ROLLING_FRICTION_M = 0.002
"""Rolling friction of the objects (m): a can rolling at 0.5 m/s stops within ~10 cm."""
OVERLAP_TOLERANCE_M = 0.001
"""Objects whose collision shapes interpenetrate deeper than this where they are placed
overlap: physics would push them apart before the first frame."""


class PlacementOverlap(UserError, ValueError):
    """Two objects placed where they overlap (a scene file's placements, say)."""


@dataclass(frozen=True)
class WorldConfig:
    """The simulated world around the objects."""

    timestep: float = 0.002
    """Physics step (s); control runs at 100 Hz on 5 substeps."""
    table_half_extents: tuple[float, float, float] = (0.65, 0.6, 0.02)
    """Half size of the table box (m); its top is the plane z = 0."""
    table_center_x: float = 0.35
    """Table centre along x (m): the robot base stands on it at the origin."""
    settle_s: float = 1.5
    """Simulated time objects fall and settle for before any frame counts (s)."""
    drop_height: float = 0.002
    """Gap between an object and the table before settling (m)."""
    impratio: float = 10.0
    """Frictional-to-normal impedance ratio; with an elliptic cone it stops grasped objects
    turning in the fingers (docs/grasp-physics.md)."""
    shadows: bool = False
    """Cast shadows: ~5x slower RGB on this machine's software renderer."""
    robot: bool = True
    """Include the Panda; object-only worlds check instances fast."""
    textures: bool = True
    """Textured objects, table and floor, and the look's lights (off: one flat colour each and
    fixed lights, the world before textures)."""
    look_seed: int = 0
    """Seed of the table and floor materials and the lights (`scenes.looks`)."""
    foreign_share: float = 0.0
    """Share of the procedural objects that wear a look unlike their category's textures
    (`scenes.foreign_looks`: labels, photo-like prints, logos), drawn per object from the
    look seed: detector training frames for objects the project's textures do not cover."""
    camera: CameraConfig = CameraConfig()
    gripper: GripperConfig = GripperConfig()


@dataclass
class SceneObject:
    """An object in the world, with the MuJoCo ids that find it."""

    id: int
    placement: Placement
    instance: ObjectInstance
    body_id: int = -1
    qpos_adr: int = -1
    dof_adr: int = -1
    geom_ids: list[int] = field(default_factory=list)
    handle_geom_ids: list[int] = field(default_factory=list)

    @property
    def category(self) -> str:
        return self.instance.category


def placement_pose(placement: Placement, instance: ObjectInstance, table_z: float,
                   drop: float) -> np.ndarray:
    """T_world_obj (4, 4) of an object resting as ``placement`` says, ``drop`` above the table."""
    c, s = np.cos(placement.yaw), np.sin(placement.yaw)
    pose = np.eye(4)
    if placement.lying:
        # Canonical x up, y along the heading: the revolved body rests on its side.
        pose[:3, :3] = np.array([[0.0, c, -s], [0.0, s, c], [1.0, 0.0, 0.0]])
        half_height = instance.size[0] / 2
    else:
        # Canonical y up, x along the heading.
        pose[:3, :3] = np.array([[c, 0.0, s], [s, 0.0, -c], [0.0, 1.0, 0.0]])
        half_height = instance.size[1] / 2
    pose[:3, 3] = [placement.x, placement.y, table_z + half_height + drop]
    return pose


def foreign_instances(instances: list, config: WorldConfig) -> list:
    """``instances``, each with probability ``config.foreign_share`` in a foreign look (its
    style and images drawn from the look seed and its place in the list)."""
    from scenes.foreign_looks import STYLES, foreign_dress

    out = []
    for k, inst in enumerate(instances):
        rng = np.random.default_rng([config.look_seed % (1 << 32), k, 0xF0E1])
        if rng.random() < config.foreign_share:
            inst = foreign_dress(inst, str(rng.choice(STYLES)), rng)
        out.append(inst)
    return out


def _wxyz(matrix: np.ndarray) -> list[float]:
    x, y, z, w = Rotation.from_matrix(matrix).as_quat()
    return [w, x, y, z]


class World:
    """A compiled world with its objects; `World.build` settles it."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, objects: list[SceneObject],
                 config: WorldConfig):
        self.model, self.data, self.objects, self.config = model, data, objects, config
        self.camera_id = model.camera(CAMERA_NAME).id
        self.table_geom_id = model.geom(TABLE_GEOM).id
        self.geom_to_object = np.full(model.ngeom, -1, dtype=np.int32)
        for obj in objects:
            self.geom_to_object[obj.geom_ids] = obj.id
        self.has_robot = config.robot
        self.arm_qpos_adr = arm_qpos_addresses(model) if config.robot else np.zeros(0, int)
        self.finger_qpos_adr = finger_qpos_addresses(model) if config.robot else np.zeros(0, int)
        self.layout: str | None = None
        """The layout the placements were drawn from (`from_layout`); None otherwise."""

    # -- construction -----------------------------------------------------------------
    @classmethod
    def build(cls, placements: list[Placement], config: WorldConfig = WorldConfig(),
              settle: bool = True, instances: list[ObjectInstance] | None = None) -> World:
        """Compiles the world for ``placements``, homes the robot and settles the objects.

        ``instances`` (one per placement) replaces the procedural instances, e.g. for the
        meshes of a scene file.
        """
        if instances is None:
            instances = [make_instance(p.category, p.instance_seed) for p in placements]
            if config.foreign_share > 0:
                instances = foreign_instances(instances, config)
        spec = cls._spec(placements, instances, config)
        model = spec.compile()
        data = mujoco.MjData(model)
        objects = [SceneObject(i, p, inst) for i, (p, inst) in
                   enumerate(zip(placements, instances, strict=True))]
        for obj in objects:
            body = model.body(f"object_{obj.id}")
            obj.body_id = body.id
            joint = model.joint(f"object_{obj.id}_free")
            obj.qpos_adr, obj.dof_adr = int(joint.qposadr[0]), int(joint.dofadr[0])
            for g in range(model.ngeom):
                if model.geom_bodyid[g] == body.id and model.geom_group[g] == VISUAL_GROUP:
                    obj.geom_ids.append(g)
                    if model.geom(g).name.endswith(f"_{HANDLE_PART}"):
                        obj.handle_geom_ids.append(g)
        world = cls(model, data, objects, config)
        world.home()
        piled = any(p.dropped for p in placements)
        if piled:
            park_pile(world)
        world.check_no_overlap()
        if piled:
            drop_pile(world)
        if settle:
            world.settle()
        return world

    @classmethod
    def from_layout(cls, seed: int, n_objects: int, categories=None, split: str = "test",
                    layout: str = "spread", config: WorldConfig = WorldConfig(),
                    retries: int = 8) -> World:
        """The world of a drawn layout (`scenes.layout.sample_layout`), settled; a pile that
        loses an object or does not settle is dropped again from another draw, up to
        ``retries`` times, then refused with the last reason."""
        for retry in range(retries + 1):
            placements = sample_layout(seed, n_objects, categories, split, layout=layout,
                                       retry=retry)
            try:
                world = cls.build(placements, config)
            except PileError as err:
                reason = err
                continue
            world.layout = layout
            return world
        raise PileError(f"{reason} (and {retries} other draws of seed {seed} failed too);"
                        " try another --seed or fewer objects")

    @classmethod
    def from_scene_file(cls, path, seed: int, config: WorldConfig = WorldConfig()) -> World:
        """The world of a scene file (`scenes.scene_file`); ``seed`` places unplaced objects."""
        from scenes.scene_file import load_scene_file, scene_placements

        specs = load_scene_file(path)
        return cls.build(scene_placements(specs, seed), config,
                         instances=[s.instance for s in specs])

    @staticmethod
    def _spec(placements, instances, config: WorldConfig) -> mujoco.MjSpec:
        spec = panda_spec(config.gripper) if config.robot else mujoco.MjSpec()
        spec.option.timestep = config.timestep
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = config.impratio
        spec.visual.global_.offwidth = max(config.camera.width, 640)
        spec.visual.global_.offheight = max(config.camera.height, 480)
        spec.visual.quality.shadowsize = 2048 if config.shadows else 0
        spec.stat.center = [0.45, 0.0, 0.2]
        spec.stat.extent = 1.2
        spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
        spec.visual.headlight.ambient = [0.15, 0.15, 0.15]
        for light in spec.lights:  # the Menagerie's own top light
            light.castshadow = config.shadows
        world = spec.worldbody
        hx, hy, hz = config.table_half_extents
        look = scene_look(config.look_seed) if config.textures else None
        if look is None:
            spec.add_material(name="table", rgba=[0.62, 0.56, 0.5, 1.0], specular=0.1)
            spec.add_material(name="floor", rgba=[0.25, 0.27, 0.3, 1.0])
        else:
            _add_textured_material(spec, "table", look.table_image, specular=0.1,
                                   texrepeat=[look.table_repeat] * 2)
            _add_textured_material(spec, "floor", look.floor_image, texrepeat=[2.0, 2.0])
        world.add_geom(name=TABLE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[hx, hy, hz], pos=[config.table_center_x, 0.0, -hz],
                       material="table", friction=[0.8, 0.01, 0.001])
        world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1],
                       pos=[0, 0, FLOOR_Z], material="floor")
        keys = [((-0.4, 0.3, -1.0), 0.4), ((0.4, -0.4, -1.0), 0.4)]
        if look is not None:
            keys = [(light.direction, light.diffuse) for light in look.lights]
            spec.visual.headlight.diffuse = [look.headlight_diffuse] * 3
            spec.visual.headlight.ambient = [look.headlight_ambient] * 3
        for k, (pos, (direction, diffuse)) in enumerate(zip([(1.2, -0.8, 2.0), (-0.5, 1.0, 1.8)],
                                                            keys, strict=True)):
            world.add_light(name=f"key_{k}", pos=pos, dir=direction, castshadow=config.shadows,
                            diffuse=[diffuse] * 3, specular=[0.2, 0.2, 0.2],
                            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        cam = config.camera
        T = look_at(cam.eye, cam.target)
        world.add_camera(name=CAMERA_NAME, pos=T[:3, 3],
                         quat=_wxyz(mujoco_camera_rotation(T)), fovy=cam.fovy_deg)
        for i, (placement, inst) in enumerate(zip(placements, instances, strict=True)):
            _add_object(spec, i, placement, inst, config)
        return spec

    # -- state ------------------------------------------------------------------------
    def home(self) -> None:
        """Arm at its home posture, gripper open, servos holding it."""
        if not self.has_robot:
            mujoco.mj_forward(self.model, self.data)
            return
        self.data.qpos[self.arm_qpos_adr] = HOME_QPOS
        self.data.qpos[self.finger_qpos_adr] = MAX_FINGER_OPENING_M
        self.data.ctrl[:7] = HOME_QPOS
        self.data.ctrl[7] = MAX_FINGER_OPENING_M
        mujoco.mj_forward(self.model, self.data)

    def check_no_overlap(self) -> None:
        """Raises `PlacementOverlap` naming two objects whose collision shapes interpenetrate
        (contacts of the last forward pass)."""
        body_object = {o.body_id: o for o in self.objects}
        for c in self.data.contact[:self.data.ncon]:
            a = body_object.get(int(self.model.geom_bodyid[c.geom1]))
            b = body_object.get(int(self.model.geom_bodyid[c.geom2]))
            if a is not None and b is not None and a is not b and c.dist < -OVERLAP_TOLERANCE_M:
                a, b = sorted((a, b), key=lambda o: o.id)
                raise PlacementOverlap(
                    f"objects {a.id} ({a.category}) and {b.id} ({b.category}) overlap where"
                    f" they are placed ({-c.dist * 1000:.0f} mm deep); move them apart")

    def settle(self, max_s: float | None = None) -> float:
        """Steps physics until the objects rest (or ``max_s``); returns the simulated time."""
        max_s = self.config.settle_s if max_s is None else max_s
        steps = int(round(max_s / self.model.opt.timestep))
        for k in range(steps):
            mujoco.mj_step(self.model, self.data)
            t = (k + 1) * self.model.opt.timestep
            if k % 25 == 24 and t > 0.3 and self.max_object_speed() < 1e-3:
                return t
        return steps * self.model.opt.timestep

    def randomize_appearance(self, rng: np.random.Generator) -> None:
        """Random light directions and strengths and a random table colour (data generation)."""
        model = self.model
        for light in range(model.nlight):
            direction = np.array([rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), -1.0])
            model.light_dir[light] = direction / np.linalg.norm(direction)
            model.light_diffuse[light] = rng.uniform(0.15, 0.55)
        model.vis.headlight.diffuse[:] = rng.uniform(0.15, 0.5)
        model.vis.headlight.ambient[:] = rng.uniform(0.05, 0.25)
        table = model.geom_matid[self.table_geom_id]
        model.mat_rgba[table, :3] = rng.uniform([0.2, 0.2, 0.2], [0.9, 0.85, 0.8])

    def max_object_speed(self) -> float:
        """Largest linear (m/s) or angular (rad/s, x 0.1 m) speed among the objects."""
        if not self.objects:
            return 0.0
        speeds = [np.abs(self.data.qvel[o.dof_adr:o.dof_adr + 6]) * [1, 1, 1, .1, .1, .1]
                  for o in self.objects]
        return float(np.max(speeds))

    def on_table(self, obj: SceneObject) -> bool:
        """Whether the object's centre is over the table top and above it (`sim.table`)."""
        position = self.data.xpos[obj.body_id]
        return over_table(self.config, position[:2]) and position[2] > 0.0

    def T_world_obj(self, obj: SceneObject) -> np.ndarray:
        """Current pose (4, 4) of an object's canonical frame in the world."""
        pose = np.eye(4)
        pose[:3, :3] = self.data.xmat[obj.body_id].reshape(3, 3)
        pose[:3, 3] = self.data.xpos[obj.body_id]
        return pose

    def set_camera(self, T_world_cam: np.ndarray) -> None:
        """Moves the view camera to an OpenCV pose T_world_cam (4, 4)."""
        self.model.cam_pos[self.camera_id] = T_world_cam[:3, 3]
        self.model.cam_quat[self.camera_id] = _wxyz(mujoco_camera_rotation(T_world_cam))
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def T_world_cam(self) -> np.ndarray:
        """Current OpenCV pose (4, 4) of the view camera."""
        return opencv_pose_from_mujoco(self.data.cam_xpos[self.camera_id],
                                       self.data.cam_xmat[self.camera_id])


def _add_object(spec: mujoco.MjSpec, i: int, placement: Placement, inst: ObjectInstance,
                config: WorldConfig) -> None:
    # A pile's objects start parked on the floor (`sim.pile.park`) whatever the pose here.
    pose = placement_pose(placement, inst, 0.0, config.drop_height)
    body = spec.worldbody.add_body(name=f"object_{i}", pos=pose[:3, 3], quat=_wxyz(pose[:3, :3]))
    body.add_freejoint(name=f"object_{i}_free")
    # Mass from the watertight visual meshes with exact inertia: MuJoCo's
    # default (convex hull) over-estimated a mug's mass ~5x. A user mesh that is
    # not watertight carries its mass on its convex collision pieces instead.
    if inst.mass_on_collision:
        visual_density = 0.0
        collision_density = inst.mass_kg / sum(_piece_volume(c) for c in inst.collision)
    else:
        visual_density = inst.mass_kg / sum(p.mesh.volume for p in inst.parts)
        collision_density = 0.0
    for part in inst.parts:
        name = f"object_{i}_{part.name}"
        mesh = spec.add_mesh(name=name, uservert=part.mesh.vertices.astype(np.float32).ravel(),
                             userface=part.mesh.faces.astype(np.int32).ravel(),
                             inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_EXACT)
        if config.textures and part.texture is not None:
            mesh.usertexcoord = part.texture.uv.uv.astype(np.float32).ravel()
            mesh.userfacetexcoord = part.texture.uv.face_uv.astype(np.int32).ravel()
            _add_textured_material(spec, name, part.texture.image, shininess=inst.shininess,
                                   specular=0.3 * inst.shininess)
        else:
            spec.add_material(name=name, rgba=list(part.rgba), shininess=inst.shininess,
                              specular=0.3 * inst.shininess)
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, material=name,
                      contype=0, conaffinity=0, group=VISUAL_GROUP, density=visual_density)
    for k, prim in enumerate(inst.collision):
        name = f"object_{i}_collision_{k}"
        if prim.kind == "mesh":
            spec.add_mesh(name=name, uservert=np.asarray(prim.vertices, np.float32).ravel())
        # condim 6: rolling friction, so a can knocked over or dropped in a pile comes to
        # rest instead of rolling to the table's edge (MuJoCo has no rolling resistance
        # otherwise). The fingers' contacts keep their own condim 4 (priority 1).
        body.add_geom(name=name, **_primitive_geom(prim, name),
                      group=COLLISION_GROUP, density=collision_density, condim=6,
                      friction=[inst.friction, 0.01, ROLLING_FRICTION_M],
                      rgba=[0.8, 0.2, 0.2, 0.4])


def _add_textured_material(spec: mujoco.MjSpec, name: str, image: np.ndarray, **material
                           ) -> None:
    """A material called ``name`` showing ``image`` (H, W, 3) uint8 through UVs."""
    height, width = image.shape[:2]
    texture = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=width,
                               height=height, nchannel=3)
    # MuJoCo's texture rows run bottom-up (v = 0 first); images are stored top-down.
    texture.data = np.ascontiguousarray(image[::-1]).tobytes()
    mat = spec.add_material(name=name, rgba=[1.0, 1.0, 1.0, 1.0], **material)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name


def _piece_volume(prim: Primitive) -> float:
    if prim.kind == "mesh":
        return float(trimesh.convex.convex_hull(prim.vertices).volume)
    raise ValueError(f"mass on collision needs mesh pieces, got {prim.kind}")


def _primitive_geom(prim: Primitive, mesh_name: str) -> dict:
    if prim.kind == "mesh":
        return dict(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, pos=list(prim.pos),
                    quat=list(prim.quat))
    kind = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
            "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE}[prim.kind]
    size = list(prim.size) + [0.0] * (3 - len(prim.size))
    return dict(type=kind, size=size, pos=list(prim.pos), quat=list(prim.quat))
