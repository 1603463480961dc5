"""A training run's log: CSV rows, TensorBoard scalars and the curves picture.

- ``RUN/log.csv``: every ``log_every`` steps, the mean of each loss term since the last
  row, with the step, samples seen, wall and CPU hours and the learning rate;
- ``RUN/val.csv``: one row per validation set and validation (network alone, %);
- ``RUN/tensorboard/``: the same figures (``tensorboard --logdir RUN``);
- ``RUN/training.png``: losses and each set's 10 deg 5 cm against samples seen.
"""

from __future__ import annotations

import csv
from pathlib import Path

from scenes.files import append_csv_row, atomic_write

VAL_METRICS = ("iou50", "iou75", "5deg2cm", "5deg5cm", "10deg5cm")
"""The accuracies each validation row carries."""


class TrainingLog:
    """Writes a run's log; does nothing where not ``enabled`` (the other ranks of DDP)."""

    def __init__(self, run: Path, keypoint_losses: str = "inkl", enabled: bool = True):
        self.run, self.enabled = run, enabled
        self.names = (["surf", "sep"] if keypoint_losses == "inkl" else ["ocd", "div"]) + \
            ["sim", "map", "pose", "total"]
        self._sums: dict[str, float] = {}
        self._count = 0
        self._writer = None
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(run / "tensorboard"))

    def add_losses(self, terms: dict) -> None:
        for k in self.names:
            self._sums[k] = self._sums.get(k, 0.0) + float(terms[k].detach())
        self._count += 1

    def losses(self, step: int, samples: int, elapsed_s: float, cpu_s: float,
               lr: float) -> dict[str, float]:
        """Writes the mean loss terms since the last row; returns them."""
        means = {k: self._sums[k] / max(self._count, 1) for k in self.names}
        self._sums, self._count = {}, 0
        if self.enabled:
            append_csv_row(self.run / "log.csv", {
                "step": step, "samples": samples, "hours": f"{elapsed_s / 3600:.4f}",
                "cpu_hours": f"{cpu_s / 3600:.4f}", "lr": f"{lr:.3g}",
                **{k: f"{means[k]:.5g}" for k in self.names}})
            for k, v in means.items():
                self._writer.add_scalar(f"loss/{k}", v, step)
            self._writer.add_scalar("lr", lr, step)
            self._writer.add_scalar("samples_seen", samples, step)
            self._writer.add_scalar("cpu_hours", cpu_s / 3600, step)
        return means

    def validation(self, step: int, samples: int, elapsed_s: float, cpu_s: float,
                   means: dict[str, dict]) -> None:
        """One row per set (``means``: set name -> its summary's mean row)."""
        if not self.enabled:
            return
        for name, mean in means.items():
            append_csv_row(self.run / "val.csv", {
                "step": step, "samples": samples, "hours": f"{elapsed_s / 3600:.4f}",
                "cpu_hours": f"{cpu_s / 3600:.4f}", "set": name,
                **{k: f"{mean[k]:.2f}" for k in VAL_METRICS}})
            for k in VAL_METRICS:
                self._writer.add_scalar(f"val/{name}/{k}", mean[k], step)
        self._writer.flush()

    def close(self) -> None:
        if self.enabled:
            self._writer.close()
            plot_training(self.run)


def plot_training(run: str | Path, out: str | Path | None = None) -> Path | None:
    """``RUN/training.png`` (or ``out``): loss terms, and each validation set's 10 deg 5 cm,
    against samples seen; None when the run has no log yet."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run)
    if not (run / "log.csv").exists():
        return None
    log = list(csv.DictReader((run / "log.csv").open()))
    if not log:
        return None
    val = list(csv.DictReader((run / "val.csv").open())) if (run / "val.csv").exists() else []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    x = [int(r["samples"]) / 1000 for r in log]
    for key in [k for k in log[0] if k not in ("step", "samples", "hours", "cpu_hours", "lr")]:
        axes[0].plot(x, [float(r[key]) for r in log], label=key, linewidth=0.8)
    axes[0].set(yscale="log", xlabel="samples seen (k)", title="training losses")
    axes[0].legend(fontsize=8)
    for name in dict.fromkeys(r["set"] for r in val):
        rows = [r for r in val if r["set"] == name]
        axes[1].plot([int(r["samples"]) / 1000 for r in rows],
                     [float(r["10deg5cm"]) for r in rows], marker=".", label=name)
    axes[1].set(xlabel="samples seen (k)", ylabel="% within 10 deg 5 cm", ylim=(0, 100),
                title="validation, network alone (mean over categories)")
    if val:
        axes[1].legend(fontsize=8)
    fig.tight_layout()
    path = Path(out) if out is not None else run / "training.png"
    atomic_write(path, lambda p: fig.savefig(p, dpi=90, format="png"))
    plt.close(fig)
    return path
