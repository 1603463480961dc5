"""The MuJoCo world in the viser web viewer, and generic overlays drawn on top.

`SceneView` owns an mjviser `ViserMujocoScene` (robot, table, objects as viser
meshes, updated from MjData) and draws what a caller asks for: camera
frustums, images, point clouds, boxes as 12 line segments, keypoints, and
gripper glyphs. It knows nothing about pose estimation or grasping: the
episode runner decides what to show (docs/design.md).
"""

from __future__ import annotations

import numpy as np
import viser
from mjviser import ViserMujocoScene
from scipy.spatial.transform import Rotation

from sim.world import World

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
_BOX_EDGES = np.array([(i, j) for i in range(8) for j in range(i + 1, 8)
                       if np.count_nonzero(_CORNERS[i] != _CORNERS[j]) == 1])
# A parallel-gripper glyph in the TCP frame: fingers along +z to the TCP, palm bar, wrist stem.
_GRIPPER = np.array([
    [[0, -0.04, -0.05], [0, -0.04, 0.0]], [[0, 0.04, -0.05], [0, 0.04, 0.0]],
    [[0, -0.04, -0.05], [0, 0.04, -0.05]], [[0, 0, -0.05], [0, 0, -0.1]]])
PRED_COLOR, GT_COLOR = (255, 140, 0), (40, 200, 80)
GRASP_COLOR, CHOSEN_COLOR = (120, 120, 255), (255, 40, 200)


def box_segments(T: np.ndarray, size: np.ndarray) -> np.ndarray:
    """(12, 2, 3) world segments of the edges of a posed box of extents ``size``."""
    corners = (_CORNERS * np.asarray(size) / 2) @ T[:3, :3].T + T[:3, 3]
    return corners[_BOX_EDGES]


def nocs_error_colours(errors: np.ndarray, max_error: float = 0.2) -> np.ndarray:
    """(N, 3) uint8: green at 0 to red at ``max_error`` (the paper's keypoint figures)."""
    t = np.clip(np.asarray(errors) / max_error, 0, 1)[:, None]
    return ((1 - t) * np.array([0, 200, 0]) + t * np.array([230, 0, 0])).astype(np.uint8)


def _wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


class SceneView:
    """A world shown in a viser server, with named overlays."""

    def __init__(self, server: viser.ViserServer, world: World):
        self.server = server
        self.scene: ViserMujocoScene | None = None
        self.set_world(world)

    def set_world(self, world: World) -> None:
        """Shows another world (a new scene): the old meshes and overlays go."""
        self.world = world
        self.server.scene.reset()
        self.scene = ViserMujocoScene(self.server, world.model, num_envs=1)
        self.update()

    def update(self) -> None:
        """Moves the meshes to the simulation's current state."""
        self.scene.update_from_mjdata(self.world.data)

    def set_initial_camera(self, position=(1.6, -1.1, 1.1), look_at=(0.45, 0.0, 0.1)) -> None:
        """Where new clients start: the default view is too far away to see the table."""
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    # -- overlays -------------------------------------------------------------------------
    def show_camera(self, name: str, K: np.ndarray, T_world_cam: np.ndarray, width: int,
                    height: int, image: np.ndarray | None = None) -> None:
        """A camera frustum at an OpenCV pose, optionally textured with its image."""
        fovy = 2 * np.arctan(height / (2 * K[1, 1]))
        self.server.scene.add_camera_frustum(
            f"/overlays/{name}", fov=float(fovy), aspect=width / height, scale=0.12,
            thickness=0.003, image=image, wxyz=_wxyz(T_world_cam[:3, :3]),
            position=T_world_cam[:3, 3])

    def show_points(self, name: str, points: np.ndarray, colours: np.ndarray | tuple,
                    size: float = 0.004) -> None:
        """World points (N, 3), one colour or (N, 3) uint8 colours."""
        self.server.scene.add_point_cloud(f"/overlays/{name}", points=np.asarray(points,
                                                                                 np.float32),
                                          colors=colours, point_size=size)

    def show_boxes(self, name: str, boxes: list[tuple[np.ndarray, np.ndarray]],
                   colour: tuple[int, int, int]) -> None:
        """Posed boxes (T (4, 4), size (3,)) as 12-edge line segments each."""
        if not boxes:
            self.clear(name)
            return
        segments = np.concatenate([box_segments(T, s) for T, s in boxes])
        self.server.scene.add_line_segments(f"/overlays/{name}", points=segments.astype(
            np.float32), colors=colour, thickness=0.002)

    def show_grasps(self, name: str, poses: list[np.ndarray], chosen: int | None = None,
                    colours: list[tuple[int, int, int]] | None = None) -> None:
        """Gripper glyphs at TCP poses (4, 4); the chosen one highlighted; ``colours`` (one
        per pose) in place of the candidates' one colour."""
        self.clear(name)
        for k, T in enumerate(poses):
            seg = _GRIPPER @ T[:3, :3].T + T[:3, 3]
            colour = CHOSEN_COLOR if k == chosen else (
                colours[k] if colours is not None else GRASP_COLOR)
            self.server.scene.add_line_segments(
                f"/overlays/{name}/{k}", points=seg.astype(np.float32), colors=colour,
                thickness=0.004 if k == chosen else 0.0015)

    def clear(self, name: str) -> None:
        """Removes an overlay (and its children) if it exists."""
        try:
            self.server.scene.remove_by_name(f"/overlays/{name}")
        except (KeyError, AttributeError):
            pass


class EpisodeRecorder:
    """Records a scene's motion into a .viser file that viser's client plays back."""

    def __init__(self, world: World, fps: float = 15.0):
        self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self.view = SceneView(self.server, world)
        self.view.set_initial_camera()
        self.serializer = self.server.get_scene_serializer()
        self.period = 1.0 / fps
        self._since = 0.0
        self._dt = 0.01

    def attach(self, episode) -> None:
        self._dt = episode.config.controller.control_dt

    def tick(self) -> None:
        self._since += self._dt
        if self._since >= self.period - 1e-9:
            self._since = 0.0
            self.view.update()
            self.serializer.insert_sleep(self.period)

    def save(self, path) -> None:
        from pathlib import Path

        from scenes.files import atomic_write

        data = self.serializer.serialize()
        atomic_write(Path(path), lambda p: p.write_bytes(data))
        self.server.stop()
