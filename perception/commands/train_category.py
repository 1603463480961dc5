"""`inkl-grasp train-category`: the detector's crop classifier on rendered frames, resumable."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scenes.errors import UserError
from sim.commands.scene import ParallelFlags

SHIPPED_RECIPE = Path(__file__).resolve().parents[1] / "recipes" / "category.toml"
"""The recipe of the shipped crop classifier (`perception/checkpoints/detector/category.*`)."""


@dataclass
class TrainCategory(ParallelFlags):
    """Train the crop classifier that names each detection's category a second time
    (`perception.detector.category_net`): every stage of a recipe (default: the shipped
    classifier's), or one run on --data by hand (resumes when RUN holds a run). Copy
    RUN/last/category.* into a detector checkpoint folder to use it."""

    out: Path
    """Run folder (a recipe: one per stage): last/ (category.safetensors, category.json),
    train_state.pt, val.csv."""
    recipe: Path = SHIPPED_RECIPE
    """Recipe file: stages, their frames (rendered from seeds where missing), settings and
    starting weights. Unused with --data."""
    data_root: Path = Path("data")
    """Where a recipe's frame folders live (rendered there when missing)."""
    data: tuple[Path, ...] = ()
    """By hand: folders of training frames (gen-data --target detector), one set."""
    val: Path | None = None
    """By hand: folder of validation frames, whose detections choose the weight of the
    detector's votes beside the classifier (required with --data)."""
    detector: Path | None = None
    """Detector checkpoint folder whose detections validate the classifier (None: the
    shipped one)."""
    epochs: int = 6
    """Passes over the crops (the learning-rate schedule spans them)."""
    batch_size: int = 128
    """Crops per step."""
    lr: float = 2e-3
    """Peak learning rate (one-cycle)."""
    threads: int = 2
    """torch CPU threads."""
    seed: int = 0
    """Seeds the crops' framing, sampling, augmentation and initialisation."""
    detector_crops: bool = False
    """Also train on the detector's detections on the training frames that match an object
    (the masks it sees at run time)."""
    crop_seed: int | None = None
    """Seeds the crops' framing alone (None: --seed)."""
    colour_jitter: bool = False
    """Recolour the crops at random at every step (channels shuffled, some grey, contrast
    and brightness)."""
    init: Path | None = None
    """Classifier checkpoint folder a new run starts from (fine-tuning, a schedule of its
    own): a run's last/ or a detector checkpoint folder that holds one."""

    def run(self) -> None:
        if not self.data:
            return self._recipe()
        if self.val is None:
            raise UserError("--data needs --val (the frames that choose the votes' weight)")
        from perception.detector.category_train import CategoryTrainConfig, train_category
        from perception.detector.data import load_detector_shard
        from perception.detector.instances import SHIPPED_DETECTOR, load_detector_checkpoint
        from perception.detector.train import check_distinct_frames
        from scenes.files import ensure_writable_dir

        for name, value in (("--epochs", self.epochs), ("--batch-size", self.batch_size),
                            ("--threads", self.threads)):
            if value < 1:
                raise UserError(f"{name} must be at least 1, got {value}")
        if not self.lr > 0:
            raise UserError(f"--lr must be positive, got {self.lr}")
        for folder in (*self.data, self.val):
            shards = sorted(Path(folder).glob("frames_*.npz"))
            if not shards:
                raise UserError(f"{folder} holds no detector frames; write them with"
                                " `inkl-grasp gen-data --target detector --out`")
            load_detector_shard(shards[0])
        detector = self.detector if self.detector is not None else SHIPPED_DETECTOR
        load_detector_checkpoint(detector)
        if self.init is not None:
            from perception.detector.category_net import load_category_checkpoint

            load_category_checkpoint(self.init)
        check_distinct_frames(self.data)
        ensure_writable_dir(self.out)
        config = CategoryTrainConfig(epochs=self.epochs, batch_size=self.batch_size,
                                     lr=self.lr, threads=self.threads, seed=self.seed,
                                     detector_crops=self.detector_crops,
                                     crop_seed=self.crop_seed,
                                     colour_jitter=self.colour_jitter)
        last = train_category(config, self.data, self.val, detector, self.out,
                              init=self.init)
        print(f"category classifier checkpoint: {last}")

    def _recipe(self) -> None:
        from perception.detector.category_train import train_category
        from perception.detector.instances import SHIPPED_DETECTOR
        from perception.training.recipe import (
            load_recipe,
            project_path,
            run_stages,
            stage_progress,
        )

        def train_stage(stage, data, val, run, init):
            if not val:
                raise UserError(f"stage {stage.name} has no [[stage.val]] frames to choose the"
                                " votes' weight on")
            detector = project_path(stage.detector) if stage.detector else SHIPPED_DETECTOR
            return train_category(stage.train, data, val[0], detector, run, init=init)

        def finished(stage, run):
            return stage_progress(run, "category.json", "epoch") >= stage.train.epochs

        last = run_stages(load_recipe(self.recipe, "category"), self.out, self.data_root,
                          self.parallelism(), train_stage, finished)
        if last is not None:
            print(f"category classifier checkpoint: {last}")
