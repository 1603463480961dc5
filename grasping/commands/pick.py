"""`inkl-grasp pick`: the Panda picks every object of a scene; report.json and video.mp4."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from perception.commands.masks import MaskFlags
from sim.commands.scene import SceneArgs


@dataclass
class Pick(SceneArgs, MaskFlags):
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
    protocol: Literal["clear", "once"] = "clear"
    """clear: VGN's clearing round (until the table is clear, no grasp is found, or two
    attempts in a row fail; failed objects may be tried again); once: every object once."""
    moves: bool = False
    """With clear: push what no grasp can take (slide it free of its neighbours, tip it
    over), each push one action of the round's 2n + 2; GSR stays over grasps."""

    def run(self) -> None:
        import json

        from grasping.episode import Episode
        from grasping.perceive import OracleEstimator
        from grasping.report import EpisodeReport
        from perception.estimation.registry import load_estimator
        from scenes.files import (
            atomic_write,
            atomic_write_text,
            check_writable_dir,
            ensure_writable_dir,
        )

        check_writable_dir(self.out)  # before the work; created when results are ready
        world = self.build_world()
        estimator = (OracleEstimator(world) if self.estimator == "oracle"
                     else load_estimator(self.estimator, self.checkpoint))
        detector = self.load_detector() if self.estimator != "oracle" else None
        recorder = None
        if self.record is not None:
            from sim.viewer import EpisodeRecorder

            recorder = EpisodeRecorder(world)
        episode = Episode(world, estimator, record_video=self.video,
                          on_tick=recorder.tick if recorder else None, sensor=self.sensor(),
                          seed=self.seed, detector=detector)
        if recorder:
            recorder.attach(episode)
        clearing = episode.clear(moves=self.moves) if self.protocol == "clear" else None
        results = clearing.attempts if clearing is not None else episode.run()
        episode.close()
        masks = "ground truth (oracle)" if self.estimator == "oracle" else self.masks
        report = EpisodeReport(self.seed, self.estimator, results,
                               {**self.world_record(), "masks": masks}, clearing).to_json()
        ensure_writable_dir(self.out)
        atomic_write_text(self.out / "report.json", json.dumps(report, indent=1))
        if self.video and episode.frames:
            import imageio.v2 as imageio

            fps = episode.config.video_fps
            atomic_write(self.out / "video.mp4", lambda p: imageio.mimwrite(
                p, episode.frames, fps=fps, macro_block_size=8))
        if recorder:
            recorder.save(self.record)
        label = " (ground-truth poses and shapes)" if self.estimator == "oracle" else ""
        world = ", ".join([("textured" if self.textures else "flat colours"),
                           ("sensor noise" if self.depth_noise else "perfect images"),
                           f"{masks} masks"])
        print(f"seed {self.seed}, estimator {self.estimator}{label} ({world}):")
        print("| object | category | result | grasp | clean | wall s |")
        print("|---|---|---|---|---|---|")
        for r in results:
            print(f"| {r.object_id} | {r.category} | {'picked' if r.success else r.reason} |"
                  f" {(r.grasp or {}).get('source', '-')} | {'yes' if r.clean else 'no'} |"
                  f" {r.wall_s:.1f} |")
        s = report["summary"]
        if clearing is not None:
            gsr = "-" if s["gsr"] is None else f"{100 * s['gsr']:.0f} %"
            print(f"cleared {s['removed']}/{s['objects']} objects in {s['attempted']} attempts"
                  f" (GSR {gsr}, DR {100 * s['dr']:.0f} %; stopped: {s['stopped']})")
            if clearing.moves:
                print(f"  pushes: {s['pushed']}, {s['made_graspable']} followed by a grasp of"
                      " the object pushed")
            for left in s["left"]:
                if left.get("refused"):
                    why = ", ".join(f"{k} {v}" for k, v in left["refused"].items())
                    print(f"  object {left['object_id']} ({left['category']}): no grasp;"
                          f" candidates refused: {why}")
                if left.get("pushes_refused"):
                    why = ", ".join(f"{k} {v}" for k, v in left["pushes_refused"].items())
                    print(f"  object {left['object_id']} ({left['category']}): no push;"
                          f" candidates refused: {why}")
        print(f"{s['succeeded']}/{s['attempted']} picked -> {self.out / 'report.json'}"
              + (f", {self.out / 'video.mp4'}" if self.video else ""))
