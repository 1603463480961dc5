"""The live pick-up in the browser: `inkl-grasp view`.

A viser server shows the world (through `sim.viewer.SceneView`) and a GUI:
new scene (seed, objects, categories), perceive, pick one, pick all, pause /
step / speed, the estimator (learned with the table refinement, the network
alone, oracle, geometric), where the masks come from (the learned detector,
or the renderer's, labelled so), and a status panel
with success counters. Perceiving draws the camera frustum with its image,
RGB / depth images and the masks in the GUI (each detection tinted, with its
category and score), the observed points, predicted boxes
(orange) beside the ground-truth boxes (green), keypoints coloured by NOCS
error (green 0 to red 0.2), and candidate grasps with the chosen one
highlighted. Actions run one at a time on a worker thread; every viewer
client sees the same scene. A bad GUI value shows its reason in the status
panel and never stops the server.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
import viser

from grasping.episode import Episode
from grasping.perceive import OracleEstimator
from grasping.planner import candidate_grasps
from perception.estimation.registry import load_estimator
from scenes.instance import parse_categories
from scenes.layout import LAYOUTS, MAX_OBJECTS
from sim.preview import colourise_depth, colourise_instances, draw_labelled_masks
from sim.sensor import SensorModel
from sim.viewer import GRASP_COLOR, GT_COLOR, PRED_COLOR, SceneView, nocs_error_colours
from sim.world import World, WorldConfig

REFUSAL_COLOURS = {"too_wide": (230, 60, 60), "table": (140, 90, 40),
                   "neighbour": (255, 160, 0), "target": (255, 230, 0),
                   "nothing_in_sweep": (150, 150, 150), "off_centre": (200, 120, 255),
                   "approach_from_below": (90, 200, 255), "repeats_a_failure": (60, 60, 60)}
"""The colour of a refused candidate in the viewer, by the filter that refused it
(`grasping.planner.REFUSALS`)."""

ESTIMATORS = ("inkl-pose", "inkl-pose-network", "oracle", "geometric")
MASK_SOURCES = ("detector", "renderer")


@dataclass(frozen=True)
class LiveConfig:
    """The viewer server."""

    host: str = "127.0.0.1"
    """Interface to listen on (127.0.0.1: this machine only)."""
    port: int = 8080
    """TCP port."""
    update_hz: float = 25.0
    """Viewer updates per simulated second while the arm moves."""
    seed: int = 0
    """First scene's seed."""
    objects: int = 5
    """First scene's object count."""
    scene: str | None = None
    """A scene file for the first scene (instead of seed and objects)."""
    layout: str = "spread"
    """First scene's layout: spread, packed or pile."""
    textures: bool = True
    """Textured objects, tables and floors (off: flat colours)."""
    sensor: bool = True
    """Perceive through the sensor models (depth noise, RGB exposure and noise)."""
    masks: str = "detector"
    """Where the first episode's masks come from: detector (learned) or renderer."""
    detector: str | None = None
    """Detector checkpoint folder (None: the shipped one)."""

    def world_config(self, seed: int) -> WorldConfig:
        return WorldConfig(textures=self.textures, look_seed=seed)


class LiveApp:
    """Server, GUI and the worker that runs perception and picks."""

    def __init__(self, config: LiveConfig = LiveConfig(), checkpoint=None):
        self.config = config
        self.checkpoint = checkpoint
        # The first world before the server: a bad scene file fails before anything listens.
        if config.scene is not None:
            self.world = World.from_scene_file(config.scene, config.seed,
                                               config.world_config(config.seed))
        else:
            self.world = World.from_layout(config.seed, config.objects, layout=config.layout,
                                           config=config.world_config(config.seed))
        self.scene_seed = config.seed
        self.server = viser.ViserServer(host=config.host, port=config.port, verbose=False)
        self.server.gui.configure_theme(dark_mode=False)
        self.actions: queue.Queue = queue.Queue()
        self.paused = threading.Event()
        self.step_budget = 0
        self.speed = 1.0
        self.counters = {"attempted": 0, "succeeded": 0}
        self._estimators: dict = {}
        self._ticks = 0
        self.episode: Episode | None = None
        self._build_gui()
        self.view = SceneView(self.server, self.world)
        self.view.set_initial_camera()
        # OpenGL contexts belong to the thread that made them: every renderer
        # (inside an Episode) is created and used on the worker thread only.
        self.worker = threading.Thread(target=self._work, daemon=True)
        self.worker.start()
        self.actions.put("episode")

    # -- GUI ----------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Scene"):
            self.seed_in = gui.add_number("seed", initial_value=self.config.seed, step=1)
            self.objects_in = gui.add_number("objects", initial_value=self.config.objects,
                                             step=1)
            self.categories_in = gui.add_text("categories", initial_value="")
            self.layout_in = gui.add_dropdown("layout", LAYOUTS, initial_value=self.config.layout)
            gui.add_button("new scene").on_click(lambda _: self.actions.put("new"))
        with gui.add_folder("Pick"):
            self.estimator_in = gui.add_dropdown("estimator", ESTIMATORS,
                                                 initial_value="inkl-pose")
            self.masks_in = gui.add_dropdown("masks", MASK_SOURCES,
                                             initial_value=self.config.masks)
            gui.add_button("perceive").on_click(lambda _: self.actions.put("perceive"))
            gui.add_button("pick").on_click(lambda _: self.actions.put("pick"))
            gui.add_button("pick all").on_click(lambda _: self.actions.put("pick all"))
        with gui.add_folder("Playback"):
            self.pause_in = gui.add_checkbox("pause", initial_value=False)
            self.pause_in.on_update(lambda _: self.paused.set() if self.pause_in.value
                                    else self.paused.clear())
            gui.add_button("step").on_click(lambda _: self._step())
            self.speed_in = gui.add_slider("speed", min=0.25, max=8.0, step=0.25,
                                           initial_value=1.0)
            self.speed_in.on_update(lambda _: setattr(self, "speed", self.speed_in.value))
        self.status = gui.add_markdown("starting...")
        blank = np.zeros((60, 80, 3), np.uint8)
        with gui.add_folder("Camera"):
            self.rgb_img = gui.add_image(blank, label="rgb")
            self.depth_img = gui.add_image(blank, label="depth")
            self.mask_img = gui.add_image(blank, label="masks")

    def _step(self) -> None:
        self.step_budget += 10  # ten control ticks: 0.1 s of simulation

    def set_status(self, text: str) -> None:
        c = self.counters
        self.status.content = (f"**{text}**\n\npicked {c['succeeded']} / {c['attempted']}"
                               f" attempted")

    # -- worker -------------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            action = self.actions.get()
            if action is None:
                return
            try:
                {"new": self._new_scene, "perceive": self._perceive, "pick": self._pick,
                 "pick all": self._pick_all, "episode": self._new_episode}[action]()
            except Exception as err:  # a failed action must never stop the server
                self.set_status(f"{action} failed: {err}")
            finally:
                self.actions.task_done()

    def wait_idle(self) -> None:
        """Blocks until every queued action has run."""
        self.actions.join()

    def _scene_inputs(self) -> tuple[int, int, tuple[str, ...] | None]:
        n = int(self.objects_in.value)
        if not 1 <= n <= MAX_OBJECTS:
            raise ValueError(f"objects must be 1-{MAX_OBJECTS}, got {n}")
        return int(self.seed_in.value), n, parse_categories(self.categories_in.value)

    def _new_scene(self) -> None:
        seed, n, cats = self._scene_inputs()
        self.set_status("building the scene...")
        if self.episode is not None:
            self.episode.close()
        self.world = World.from_layout(seed, n, cats, layout=self.layout_in.value,
                                       config=self.config.world_config(seed))
        self.scene_seed = seed
        self.view.set_world(self.world)
        self.counters = {"attempted": 0, "succeeded": 0}
        self._new_episode()
        self.set_status(f"scene {seed}: {', '.join(o.category for o in self.world.objects)}")

    def _estimator(self):
        name = self.estimator_in.value
        if name == "oracle":
            return OracleEstimator(self.world)
        if name not in self._estimators:
            self._estimators[name] = load_estimator(name, self.checkpoint)
        return self._estimators[name]

    def _new_episode(self) -> None:
        try:
            estimator, note = self._estimator(), "ready"
        except Exception as err:  # e.g. no checkpoint: say so, keep serving
            self.estimator_in.value = "geometric"
            estimator, note = self._estimator(), f"inkl-pose unavailable ({err}); using geometric"
        self.episode = Episode(self.world, estimator, on_tick=self._tick,
                               sensor=SensorModel() if self.config.sensor else None,
                               seed=self.scene_seed,
                               on_plan=self._show_plan, detector=self._detector())
        self.set_status(note)

    def _detector(self):
        if self.masks_in.value == "renderer":
            return None
        from perception.estimation.registry import shared_detector

        return shared_detector(self.config.detector)

    def _sync_estimator(self) -> None:
        estimator = self._estimator()
        if self.episode.estimator is not estimator:
            self.episode.estimator = estimator
        self.episode.detector = self._detector()

    def _perceive(self) -> None:
        self._sync_estimator()
        beliefs, _ = self.episode.perceive()
        self._show_perception()
        self.set_status(f"perceived {len(beliefs)} objects with {self.estimator_in.value}"
                        f" ({self.masks_in.value} masks)")

    def _pick(self) -> None:
        self._sync_estimator()
        results = self.episode.pick_next()
        if not results:
            self.set_status("every object was tried: press new scene")
            return
        for r in results:
            self.counters["attempted"] += 1
            self.counters["succeeded"] += int(r.success)
        last = results[-1]
        self.set_status(f"{last.category}: {'picked' if last.success else last.reason}")

    def _pick_all(self) -> None:
        """A clearing round (VGN's protocol) of what is left on the table."""
        self._sync_estimator()
        self.set_status("clearing the table...")
        cleared = self.episode.clear()
        self.counters["attempted"] += len(cleared.attempts)
        self.counters["succeeded"] += cleared.removed
        self.set_status(f"cleared {cleared.removed} of {len(self.world.objects)}"
                        f" ({cleared.stopped})")
        left = [self.episode.last_beliefs[o["object_id"]] for o in cleared.left
                if o["object_id"] in self.episode.last_beliefs]
        if cleared.stopped == "no grasp found" and left:  # why not: the first one's candidates
            self._show_plan(left[0], self.episode.neighbours(self.episode.last_beliefs,
                                                             left[0]), None)

    # -- drawing ------------------------------------------------------------------------
    def _tick(self) -> None:
        """Called every control tick of a pick: pacing, pause and step, viewer updates."""
        dt = self.episode.config.controller.control_dt
        while self.paused.is_set() and self.step_budget <= 0:
            time.sleep(0.02)
        if self.step_budget > 0:
            self.step_budget -= 1
        self._ticks += 1
        every = max(1, int(round(1.0 / (self.config.update_hz * dt))))
        if self._ticks % every == 0:
            self.view.update()
            time.sleep(max(0.0, every * dt / self.speed - 0.002))

    def _show_perception(self) -> None:
        ep, frame = self.episode, self.episode.last_frame
        small = (slice(None, None, 2), slice(None, None, 2))
        self.rgb_img.image = frame.rgb[small]
        self.depth_img.image = colourise_depth(frame.depth)[small]
        if ep.last_perception.get("masks") != "detector":
            self.mask_img.image = colourise_instances(frame.instances)[small]
        else:
            dets = list(ep.last_detections.values())
            self.mask_img.image = draw_labelled_masks(
                frame.rgb, [d.mask for d in dets],
                [f"{d.category} {d.score:.2f}" for d in dets])[small]
        h, w = frame.depth.shape
        self.view.show_camera("camera", frame.K, frame.T_world_cam, w, h, frame.rgb[small])
        beliefs = ep.last_beliefs
        points = [b.points_world for b in beliefs.values() if b.points_world is not None]
        if points:
            cloud = np.concatenate(points)
            self.view.show_points("points", cloud[:: max(1, len(cloud) // 20000)],
                                  (90, 160, 255))
        self.view.show_boxes("predicted", [(b.T_world_obj, b.size) for b in beliefs.values()],
                             PRED_COLOR)
        gt = [(self.world.T_world_obj(o), o.instance.size) for o in self.world.objects
              if o.id in beliefs]
        self.view.show_boxes("ground_truth", gt, GT_COLOR)
        self._show_keypoints(frame)

    def _show_keypoints(self, frame) -> None:
        """Keypoints coloured by their NOCS error against the ground truth (display only)."""
        kpts, colours = [], []
        for i, e in self.episode.last_estimates.items():
            if not e.valid or not len(e.keypoints):
                continue
            obj = self.world.objects[i]
            T = np.linalg.inv(frame.T_world_cam) @ self.world.T_world_obj(obj)
            gt_nocs = (e.keypoints - T[:3, 3]) @ T[:3, :3] / obj.instance.scale
            colours.append(nocs_error_colours(np.linalg.norm(e.keypoints_nocs - gt_nocs,
                                                             axis=1)))
            kpts.append(e.keypoints @ frame.T_world_cam[:3, :3].T + frame.T_world_cam[:3, 3])
        if kpts:
            self.view.show_points("keypoints", np.concatenate(kpts), np.concatenate(colours),
                                  size=0.008)
        else:
            self.view.clear("keypoints")

    def _show_plan(self, target, others, grasp) -> None:
        self._show_perception()
        from grasping.controller import home_tcp_pose

        refused: list = []
        candidates = candidate_grasps(target, others, home_tcp_pose(self.world),
                                      refused_poses=refused)[:12]
        poses = [g.T_world_tcp for g in candidates]
        colours = [GRASP_COLOR] * len(poses)
        chosen = None
        if grasp is not None:
            poses.append(grasp.T_world_tcp)
            colours.append(GRASP_COLOR)
            chosen = len(poses) - 1
        else:  # nothing to try: the candidates as the filter that refused each one colours it
            poses += [pose for pose, _ in refused]
            colours += [REFUSAL_COLOURS.get(why, GRASP_COLOR) for _, why in refused]
            self.set_status(f"{target.category}: no grasp; refused: " + ", ".join(
                f"{why} {n}" for why, n in Counter(why for _, why in refused).most_common()))
        self.view.show_grasps("grasps", poses, chosen, colours)

    def url(self) -> str:
        return f"http://{self.config.host}:{self.server.get_port()}"

    def stop(self) -> None:
        self.actions.put(None)
        self.server.stop()
