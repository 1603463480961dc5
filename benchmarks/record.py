"""A benchmark's results file: what it printed, under the command, commit and machine behind it.

    record = Record("grasp", enabled=args.record)   # made at the start: its wall time
    ...                                             # the measurements
    with record:
        print(table)                               # printed, and kept for the file
        record.figure("inkl-pose.single", 99.2)    # a figure the README quotes, by key

With ``--record`` the printed text is written whole to
``benchmarks/results/NAME.md`` (atomically), opening with the command, the
commit (marked where the tree held changes), the machine and the wall time,
and ending with the figures, each under its key. The README links a figure
as ``[99.2](benchmarks/results/grasp.md "inkl-pose.single")``, and
``tests/test_docs.py`` checks that the file holds that figure under that key.
"""

from __future__ import annotations

import contextlib
import io
import os
import platform
import shlex
import subprocess
import sys
import time
from pathlib import Path

from scenes.files import atomic_write_text

RESULTS = Path(__file__).resolve().parent / "results"
"""Where the recorded results files live."""
ROOT = RESULTS.parent.parent


def shown_argument(argument: str) -> str:
    """A command-line argument as a results file shows it: an absolute path outside the
    repository (where this machine put a copy, ``--out /tmp/x.json``) by its name alone,
    one inside it relative to the repository; the file names no path outside it."""
    if not argument.startswith("/"):
        return argument
    path = Path(argument).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else path.name


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, text: str) -> int:
        for stream in self.streams:
            stream.write(text)
        return len(text)

    def flush(self) -> None:
        for stream in self.streams:
            stream.flush()


def commit() -> str:
    """The checkout's commit, with "+ changes" where its tracked files differ from it."""
    root = RESULTS.parent.parent

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True,
                              check=False).stdout.strip()

    head = git("rev-parse", "--short=10", "HEAD") or "unknown"
    return head + (" + changes" if git("status", "--porcelain", "--untracked-files=no")
                   else "")


def machine() -> str:
    """The CPU model and core count (and the GPU torch sees, if any)."""
    model = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model}, {os.cpu_count()} cores"


class Record:
    """Keeps what a benchmark prints; with ``enabled``, writes its results file on exit."""

    def __init__(self, name: str, enabled: bool = False, folder: Path = RESULTS):
        self.path = folder / f"{name}.md"
        self.enabled = enabled
        self.figures: dict[str, str] = {}
        self._buffer = io.StringIO()
        self._redirect = None
        self._start = time.perf_counter()  # the wall time covers the work before the prints

    def figure(self, key: str, value: float | str, digits: int = 1) -> None:
        """A figure the README may quote, under ``key`` (a number is rounded to ``digits``)."""
        self.figures[key] = f"{value:.{digits}f}" if isinstance(value, float) else str(value)

    def __enter__(self) -> Record:
        self._redirect = contextlib.redirect_stdout(_Tee(sys.stdout, self._buffer))
        self._redirect.__enter__()
        return self

    def __exit__(self, kind, value, traceback) -> None:
        self._redirect.__exit__(kind, value, traceback)
        if kind is not None or not self.enabled:
            return
        argv = [shown_argument(a) for a in sys.argv[1:]]
        command = "python -m " + " ".join(
            shlex.quote(a) for a in [sys.modules["__main__"].__spec__.name, *argv]) \
            if getattr(sys.modules["__main__"], "__spec__", None) else shlex.join(
                [shown_argument(sys.argv[0]), *argv])
        header = (f"`{command}`\n\ncommit {commit()}; {machine()}; "
                  f"{time.strftime('%Y-%m-%d')}; {time.perf_counter() - self._start:.0f} s\n\n")
        figures = ""
        if self.figures:
            figures = "\n\n## Figures\n\n| key | value |\n|---|---|\n" + "".join(
                f"| `{k}` | {v} |\n" for k, v in self.figures.items())
        text = self._buffer.getvalue().rstrip() + "\n"
        title, _, body = text.partition("\n")
        if not title.startswith("# "):
            title, body = f"# {self.path.stem}", text
        atomic_write_text(self.path, f"{title}\n\n{header}{body.lstrip()}{figures}")
        print(f"results: {self.path}")


def figures_of(path: Path) -> dict[str, str]:
    """The figures a results file holds, by key (its "Figures" table)."""
    out, inside = {}, False
    for line in Path(path).read_text().splitlines():
        if line.startswith("## "):
            inside = line.strip() == "## Figures"
        elif inside and line.startswith("| `"):
            key, value = (cell.strip() for cell in line.strip("|").split("|")[:2])
            out[key.strip("`")] = value
    return out
