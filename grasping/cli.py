"""The ``inkl-grasp`` command line: one tyro subcommand per dataclass below.

Every command prints a clear one-line error and exits non-zero on bad input,
and writes its results atomically.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Literal  # noqa: E402

import tyro  # noqa: E402

Split = Literal["train", "val", "test"]


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def parse_categories(text: str | None) -> tuple[str, ...] | None:
    """'mug,bowl' -> ('mug', 'bowl'), checked against the NOCS categories."""
    from scenes.instance import check_category

    if text is None or not text.strip():
        return None
    return tuple(check_category(c.strip()) for c in text.split(",") if c.strip())


@dataclass
class SceneArgs:
    """Which scene to build."""

    seed: int = 0
    """Scene seed: drives the layout, the instances drawn and anything else random."""
    objects: int = 5
    """Number of objects on the table (1-12)."""
    categories: str | None = None
    """Comma-separated categories to draw from, e.g. 'mug,bowl' (default: all six)."""
    split: Split = "test"
    """Instance split the objects come from; what a user watches was never trained on."""
    scene: Path | None = None
    """A scene file (JSON) of procedural instances and your own meshes; --objects,
    --categories and --split are then unused, --seed still places unplaced objects."""

    def build_world(self):
        from scenes.layout import sample_layout
        from sim.world import World

        if self.scene is not None:
            from scenes.scene_file import load_scene_file, scene_placements

            specs = load_scene_file(self.scene)
            return World.build(scene_placements(specs, self.seed),
                               instances=[s.instance for s in specs])
        placements = sample_layout(self.seed, self.objects, parse_categories(self.categories),
                                   self.split)
        return World.build(placements)


@dataclass
class Render(SceneArgs):
    """Render a scene to rgb.png, depth.npy, instances.png and scene.json."""

    out: Path = Path("out/render")
    """Output folder."""
    depth_noise: bool = False
    """Add the seeded depth-sensor noise model to depth.npy."""

    def run(self) -> None:
        import numpy as np

        from scenes.files import ensure_writable_dir
        from sim.depth_noise import add_depth_noise
        from sim.frame_files import save_frame
        from sim.preview import save_preview
        from sim.render import FrameRenderer

        ensure_writable_dir(self.out)
        start = time.perf_counter()
        world = self.build_world()
        with FrameRenderer(world) as renderer:
            frame = renderer.render()
        if self.depth_noise:
            frame.depth = add_depth_noise(frame.depth, np.random.default_rng(self.seed))
        save_frame(self.out, world, frame)
        save_preview(self.out / "preview.png", frame)
        names = ", ".join(f"{o.id}:{o.category}" for o in world.objects)
        print(f"rendered seed {self.seed} ({names}) in {time.perf_counter() - start:.1f} s"
              f" -> {self.out}/{{rgb.png,depth.npy,instances.png,scene.json,preview.png}}")


@dataclass
class GenData:
    """Render per-object training samples into compressed, resumable shards."""

    out: Path
    """Output folder (shards + meta.json); an interrupted run resumes where it stopped."""
    split: Split = "train"
    """Instance and scene seeds to draw from."""
    frames: int = 1000
    """Number of rendered frames."""
    views_per_scene: int = 4
    """Camera viewpoints per built scene."""
    crop_size: int = 64
    """Side (px) of the RGB crop stored per object (the paper preset uses 224)."""
    depth_noise: bool = True
    """Apply the depth-sensor noise model."""

    def run(self) -> None:
        from perception.data import GenConfig, generate

        if self.frames < 1:
            raise CommandError(f"--frames must be at least 1, got {self.frames}")
        start = time.perf_counter()
        config = GenConfig(split=self.split, frames=self.frames,
                           views_per_scene=self.views_per_scene, crop_size=self.crop_size,
                           depth_noise=self.depth_noise)
        shards = generate(config, self.out)
        print(f"{len(shards)} shards of {self.split} data in {self.out}"
              f" ({time.perf_counter() - start:.0f} s)")


@dataclass
class Train:
    """Train INKL-Pose on gen-data shards (resumes when RUN holds a run)."""

    data: Path
    """gen-data folder of the training split."""
    out: Path
    """Run folder: last/ checkpoint, train_state.pt, log.csv, val.csv, training.png."""
    preset: Literal["cpu", "paper"] = "cpu"
    """Model preset."""
    val: Path | None = None
    """gen-data folder of the validation split, for periodic metrics."""
    hours: float = 4.0
    """Training wall-time budget, summed over resumes."""
    max_steps: int | None = None
    """Stop after this many steps."""
    batch_size: int = 32
    """Objects per step."""
    seed: int = 0
    """Seeds sampling, augmentation and initialisation."""
    threads: int = 2
    """torch CPU threads (1 while another job, e.g. gen-data, uses the other core)."""
    w_sep: float = 10.0
    """Weight of the separation loss (paper: 10; see perception/losses.py on units)."""
    lr_half_cycle: int = 2000
    """Steps from the lowest to the highest cyclical learning rate."""
    lying_weight: float = 1.0
    """Sampling weight of bottles and cans lying on their side, relative to the rest."""

    def run(self) -> None:
        _preload_tcmalloc()
        from perception.config import LossConfig
        from perception.train import TrainConfig, train

        for folder in [self.data] + ([self.val] if self.val else []):
            if not (folder / "meta.json").is_file():
                raise CommandError(f"{folder} is not a gen-data folder (no meta.json);"
                                   " write one with `inkl-grasp gen-data --out`")
        config = TrainConfig(preset=self.preset, hours=self.hours, max_steps=self.max_steps,
                             batch_size=self.batch_size, seed=self.seed, threads=self.threads,
                             lr_half_cycle=self.lr_half_cycle, lying_weight=self.lying_weight)
        last = train(config, self.data, self.out, self.val, loss_config=LossConfig(
            w_sep=self.w_sep), command="inkl-grasp " + " ".join(sys.argv[1:]))
        print(f"checkpoint: {last}  (curves: {self.out / 'training.png'})")


def load_estimator(name: str, checkpoint: Path | None):
    """The pose estimator called ``name``: "inkl-pose" (the network from ``checkpoint`` with
    the table refinement), "inkl-pose-network" (the network alone) or "geometric"."""
    if name == "geometric":
        from perception.baseline import GeometricBaseline

        return GeometricBaseline()
    from perception.estimator import PoseEstimator
    from perception.table_refine import TableRefineConfig

    if name not in ("inkl-pose", "inkl-pose-network"):
        raise CommandError(f"unknown estimator {name!r}: use inkl-pose, inkl-pose-network"
                           " or geometric")
    return PoseEstimator.from_checkpoint(
        checkpoint, table=TableRefineConfig(enabled=name == "inkl-pose"))


@dataclass
class Estimate:
    """Estimate the pose and size of every object of a rendered frame."""

    frame: Path
    """Frame folder written by `inkl-grasp render`."""
    out: Path
    """Output JSON file."""
    estimator: Literal["inkl-pose", "inkl-pose-network", "geometric"] = "inkl-pose"
    """Learned INKL-Pose (with the table refinement), the network alone, or the geometric
    baseline."""
    checkpoint: Path | None = None
    """Checkpoint folder (default: the shipped one)."""

    def run(self) -> None:
        import json

        import numpy as np

        from perception.estimator import Detection
        from scenes.files import atomic_write_text
        from sim.frame_files import load_frame

        frame = load_frame(self.frame)
        objects = frame.scene["objects"]
        detections = [Detection(frame.instances == o["id"], o["category"]) for o in objects]
        est = load_estimator(self.estimator, self.checkpoint)
        start = time.perf_counter()
        estimates = est.estimate(frame.rgb, frame.depth, frame.K, detections)
        seconds = time.perf_counter() - start
        record = {"estimator": self.estimator,
                  "checkpoint": str(getattr(est, "checkpoint", None) or ""),
                  "estimates": [{"object_id": o["id"], **e.to_json()}
                                for o, e in zip(objects, estimates, strict=True)]}
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.out, json.dumps(record, indent=1))
        valid = sum(e.valid for e in estimates)
        print(f"{valid}/{len(estimates)} objects estimated in {seconds * 1000:.0f} ms"
              f" -> {self.out}")
        for o, e in zip(objects, estimates, strict=True):
            t_err = np.linalg.norm(np.asarray(o["t_cam"]) - e.t) * 100 if e.valid else np.nan
            refined = f" ({e.refinement})" if e.refinement else ""
            print(f"  {o['id']}: {o['category']:7s} {'ok' if e.valid else e.reason}{refined}"
                  f"  |t - t_gt| = {t_err:.1f} cm")


@dataclass
class EvalPose:
    """NOCS metrics of the estimator, the geometric baseline and an oracle on rendered frames."""

    out: Path
    """Metrics JSON file; a markdown table is written beside it (.md)."""
    split: Split = "test"
    """Held-out split to render frames from."""
    frames: int = 600
    """Rendered frames (about 3.5 objects each)."""
    checkpoint: Path | None = None
    """Checkpoint folder (default: the shipped one)."""

    def run(self) -> None:
        import json

        from perception.evaluate import evaluate, report
        from scenes.files import atomic_write_text

        if self.frames < 1:
            raise CommandError(f"--frames must be at least 1, got {self.frames}")
        est = load_estimator("inkl-pose", self.checkpoint)
        summary = evaluate(est, self.frames, self.split)
        summary["checkpoint"] = str(est.checkpoint)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.out, json.dumps(summary, indent=1))
        table = report(summary, est.checkpoint)
        atomic_write_text(self.out.with_suffix(".md"), table)
        print(table)


@dataclass
class Pick(SceneArgs):
    """Pick up every object of a scene with the Panda; writes report.json and video.mp4."""

    out: Path = Path("out/pick")
    """Output folder."""
    estimator: Literal["inkl-pose", "inkl-pose-network", "oracle", "geometric"] = "inkl-pose"
    """Where the poses come from: the learned estimator with the table refinement
    (default), the network alone, the simulator's ground truth (oracle, labelled as such),
    or the geometric baseline."""
    checkpoint: Path | None = None
    """Checkpoint folder for inkl-pose (default: the shipped one)."""
    video: bool = True
    """Write video.mp4 of the default camera."""
    record: Path | None = None
    """Also save a viser scene recording (.viser) of the episode."""

    def run(self) -> None:
        import json

        from grasping.episode import Episode, EpisodeReport, OracleEstimator
        from scenes.files import atomic_write, atomic_write_text, ensure_writable_dir

        ensure_writable_dir(self.out)
        world = self.build_world()
        estimator = (OracleEstimator(world) if self.estimator == "oracle"
                     else load_estimator(self.estimator, self.checkpoint))
        recorder = None
        if self.record is not None:
            from sim.viewer import EpisodeRecorder

            recorder = EpisodeRecorder(world)
        episode = Episode(world, estimator, record_video=self.video,
                          on_tick=recorder.tick if recorder else None)
        if recorder:
            recorder.attach(episode)
        results = episode.run()
        episode.close()
        report = EpisodeReport(self.seed, self.estimator, results).to_json()
        atomic_write_text(self.out / "report.json", json.dumps(report, indent=1))
        if self.video and episode.frames:
            import imageio.v2 as imageio

            fps = episode.config.video_fps
            atomic_write(self.out / "video.mp4", lambda p: imageio.mimwrite(
                p, episode.frames, fps=fps, macro_block_size=8))
        if recorder:
            recorder.save(self.record)
        label = " (ground-truth poses)" if self.estimator == "oracle" else ""
        print(f"seed {self.seed}, estimator {self.estimator}{label}:")
        print("| object | category | result | grasp | clean | wall s |")
        print("|---|---|---|---|---|---|")
        for r in results:
            print(f"| {r.object_id} | {r.category} | {'picked' if r.success else r.reason} |"
                  f" {(r.grasp or {}).get('source', '-')} | {'yes' if r.clean else 'no'} |"
                  f" {r.wall_s:.1f} |")
        s = report["summary"]
        print(f"{s['succeeded']}/{s['attempted']} picked -> {self.out / 'report.json'}"
              + (f", {self.out / 'video.mp4'}" if self.video else ""))


@dataclass
class View:
    """Serve the live pick-up in viser's web viewer (prints the URL)."""

    port: int = 8080
    """TCP port."""
    host: str = "127.0.0.1"
    """Interface to listen on; 0.0.0.0 to let other machines connect."""
    seed: int = 0
    """First scene's seed."""
    objects: int = 5
    """First scene's object count."""
    checkpoint: Path | None = None
    """Checkpoint folder for inkl-pose (default: the shipped one)."""
    scene: Path | None = None
    """A scene file for the first scene."""

    def run(self) -> None:
        from grasping.live import LiveApp, LiveConfig

        app = LiveApp(LiveConfig(host=self.host, port=self.port, seed=self.seed,
                                 objects=self.objects,
                                 scene=str(self.scene) if self.scene else None),
                      self.checkpoint)
        print(f"inkl-grasp viewer at {app.url()}  (Ctrl-C stops it)", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            app.stop()


def _preload_tcmalloc() -> None:
    """Re-executes under tcmalloc (~1.5x faster CPU training steps, half the peak memory)."""
    import glob

    libs = glob.glob("/usr/lib/*/libtcmalloc_minimal.so.4")
    if libs and "tcmalloc" not in os.environ.get("LD_PRELOAD", ""):
        env = dict(os.environ, LD_PRELOAD=libs[0])
        os.execve(sys.executable, [sys.executable, "-m", "grasping.cli", *sys.argv[1:]], env)


COMMANDS = {"render": Render, "estimate": Estimate, "gen-data": GenData, "train": Train,
            "eval-pose": EvalPose, "pick": Pick, "view": View}


def _user_errors() -> tuple[type[BaseException], ...]:
    from perception.checkpoint import BadCheckpoint
    from perception.data import BadShard
    from scenes.instance import UnknownCategory
    from scenes.layout import LayoutError
    from scenes.scene_file import SceneFileError
    from sim.menagerie import MenagerieMissing
    from sim.render import NoGLContext

    return (UnknownCategory, LayoutError, SceneFileError, BadShard, BadCheckpoint,
            MenagerieMissing, NoGLContext, PermissionError, FileNotFoundError)


GL_HELP = ("install Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri), or set MUJOCO_GL=osmesa"
           " with libosmesa6 installed")


def _load_mujoco() -> None:
    """Imports MuJoCo, which loads the OpenGL back end named by MUJOCO_GL on import."""
    try:
        import mujoco  # noqa: F401
    except Exception as err:  # the GL back ends raise several unrelated types
        gl = os.environ.get("MUJOCO_GL")
        raise CommandError(f"cannot load MuJoCo with MUJOCO_GL={gl} ({err}); {GL_HELP}") from err


def main(argv: list[str] | None = None) -> int:
    command = tyro.extras.subcommand_cli_from_dict(COMMANDS, prog="inkl-grasp", args=argv)
    try:
        _load_mujoco()
        command.run()
    except Exception as err:
        # CommandError first: the other error types live in modules that need MuJoCo.
        if not isinstance(err, CommandError) and not isinstance(err, _user_errors()):
            raise
        name = next(k for k, v in COMMANDS.items() if isinstance(command, v))
        print(f"inkl-grasp {name}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
