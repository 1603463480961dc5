"""Off-screen RGB-D with instance masks from the world's view camera.

Two OpenGL passes a frame: a shaded pass for RGB, and one segmentation pass
whose colour buffer gives geom ids and whose depth buffer gives depth.
`mujoco.Renderer` renders depth and segmentation as two separate passes (it
reads one buffer per pass), so we drive MuJoCo's low-level renderer here; that
saves a third of the frame time on the software rasteriser.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dataclasses import dataclass  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from scenes.errors import UserError  # noqa: E402
from sim.camera import intrinsics  # noqa: E402
from sim.world import World  # noqa: E402

HANDLE_VISIBLE_MIN_PX = 15
"""A mug's handle counts as visible when at least this many of its pixels show ..."""
HANDLE_VISIBLE_MIN_FRACTION = 0.02
"""... and they are at least this share of the mug's mask."""


class NoGLContext(UserError, RuntimeError):
    """No OpenGL context could be created for off-screen rendering."""


@dataclass
class Frame:
    """One rendered view. Camera frame: OpenCV (x right, y down, z forward)."""

    rgb: np.ndarray
    """(H, W, 3) uint8."""
    depth: np.ndarray
    """(H, W) float32 planar depth (m), 0 where there is no return."""
    instances: np.ndarray
    """(H, W) int32 object id, -1 for background, robot and table."""
    K: np.ndarray
    """(3, 3) intrinsics."""
    T_world_cam: np.ndarray
    """(4, 4) OpenCV camera pose in the world."""
    handle_visible: dict[int, bool]
    """Object id -> whether its handle shows (mugs only)."""

    def mask(self, object_id: int) -> np.ndarray:
        """(H, W) bool mask of one object."""
        return self.instances == object_id


class FrameRenderer:
    """Renders `Frame`s of a `World` through its view camera."""

    def __init__(self, world: World, width: int | None = None, height: int | None = None):
        self.world = world
        model = world.model
        self.width = width or world.config.camera.width
        self.height = height or world.config.camera.height
        if self.width > model.vis.global_.offwidth or self.height > model.vis.global_.offheight:
            raise ValueError(f"{self.width}x{self.height} exceeds the off-screen buffer "
                             f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}")
        try:
            self._gl = mujoco.GLContext(self.width, self.height)
            self._gl.make_current()
        except Exception as err:  # the GL back end raises several unrelated types
            raise NoGLContext(
                f"cannot create an OpenGL context with MUJOCO_GL={os.environ.get('MUJOCO_GL')}"
                f" ({err}); install Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri) or"
                " set MUJOCO_GL=osmesa with libosmesa6 installed") from err
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        # Reversed Z (far = 0) keeps depth precise across the table; see _metric_depth.
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=10_000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = world.camera_id
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._rgb = np.empty((self.height, self.width, 3), np.uint8)
        self._ids = np.empty((self.height, self.width, 3), np.uint8)
        self._zbuf = np.empty((self.height, self.width), np.float32)

    @property
    def K(self) -> np.ndarray:
        return intrinsics(self.width, self.height, float(self.world.model.cam_fovy[
            self.world.camera_id]))

    def render(self) -> Frame:
        """RGB, depth, instance ids and camera of the current simulation state."""
        self.update_scene()
        self.shaded_pass()
        self.segment_pass()
        geom_ids = self._segment_geoms()
        instances = np.where(geom_ids >= 0, self.world.geom_to_object[geom_ids], -1)
        depth = np.where(geom_ids >= 0, self._metric_depth(), 0.0).astype(np.float32)
        # OpenGL's rows run bottom-up.
        instances, depth = np.flipud(instances).copy(), np.flipud(depth).copy()
        return Frame(rgb=np.flipud(self._rgb).copy(), depth=depth,
                     instances=instances.astype(np.int32), K=self.K,
                     T_world_cam=self.world.T_world_cam(),
                     handle_visible=self._handle_visibility(np.flipud(geom_ids)))

    def render_rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 of the current state: the shaded pass only (for videos)."""
        self.update_scene()
        self.shaded_pass()
        return np.flipud(self._rgb).copy()

    def update_scene(self) -> None:
        """Copies the simulation state into the visual scene."""
        self._gl.make_current()
        mujoco.mjv_updateScene(self.world.model, self.world.data, self._option, None,
                               self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene)

    def shaded_pass(self) -> None:
        """Renders the lit scene into the RGB buffer."""
        # Re-bind before every pass: freeing another renderer's context (even by
        # garbage collection) unbinds whatever context is current.
        self._gl.make_current()
        self._set_segment_flags(False)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._context)

    def segment_pass(self) -> None:
        """Renders geom-id colours; reads them and the depth buffer of the same pass."""
        self._gl.make_current()
        self._set_segment_flags(True)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._ids, self._zbuf, self._rect, self._context)
        self._set_segment_flags(False)

    def _set_segment_flags(self, on: bool) -> None:
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = on
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = on

    def _segment_geoms(self) -> np.ndarray:
        """(H, W) geom id of each pixel of the segmentation pass, -1 for none."""
        ids = self._ids.astype(np.int32)
        segid = ids[..., 0] + (ids[..., 1] << 8) + (ids[..., 2] << 16)  # 0 = background
        lut = np.full(self._scene.ngeom + 1, -1, dtype=np.int32)
        for k in range(self._scene.ngeom):
            g = self._scene.geoms[k]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        return lut[np.minimum(segid, self._scene.ngeom)]

    def _metric_depth(self) -> np.ndarray:
        """Planar depth (m) from the reversed-Z depth buffer (as `mujoco.Renderer` does)."""
        extent = self.world.model.stat.extent
        znear = np.float32(self.world.model.vis.map.znear * extent)
        zfar = np.float32(self.world.model.vis.map.zfar * extent)
        c = -(zfar + znear) / (zfar - znear)
        d = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c, d = np.float32(-0.5) * c - np.float32(0.5), np.float32(-0.5) * d
        with np.errstate(divide="ignore", invalid="ignore"):  # far-plane pixels; masked later
            return d / (self._zbuf.astype(np.float64) + c)

    def _handle_visibility(self, geom_ids: np.ndarray) -> dict[int, bool]:
        visible = {}
        for obj in self.world.objects:
            if not obj.handle_geom_ids:
                continue
            handle_px = int(np.isin(geom_ids, obj.handle_geom_ids).sum())
            object_px = int(np.isin(geom_ids, obj.geom_ids).sum())
            visible[obj.id] = (handle_px >= HANDLE_VISIBLE_MIN_PX
                               and handle_px >= HANDLE_VISIBLE_MIN_FRACTION * max(object_px, 1))
        return visible

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._context = None

    def __del__(self) -> None:
        # MjrContext frees its GL objects in whatever context is current: left to
        # the garbage collector, it would delete another renderer's buffers.
        if getattr(self, "_context", None) is not None:
            try:
                self.close()
            except Exception:  # interpreter shutdown: EGL may already be gone
                pass

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
