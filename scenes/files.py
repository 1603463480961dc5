"""Atomic file writes: a result is either complete on disk or absent, never half-written.
And the one way training logs grow: a CSV row appended at a time (`append_csv_row`)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

from scenes.errors import UserError

_UMASK = os.umask(0)
os.umask(_UMASK)


class OutputError(UserError, PermissionError):
    """An output path that results cannot be written to."""


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Calls ``write(tmp_path)`` on a temporary file beside ``path``, then renames it over.

    The temporary file keeps ``path``'s suffix so writers that pick a format
    from the name (PNG, NPY, ...) still work.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are ordinary files
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Writes ``text`` to ``path`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def append_csv_row(path: str | Path, row: Mapping[str, object]) -> None:
    """Appends ``row``'s values (each as `str` gives it: format floats before) as a line
    of the CSV file ``path``, its keys first as the header where the file is new. A log
    appended to while training: a row cut off by a kill is the last line's loss alone."""
    path = Path(path)
    new = not path.exists()
    with path.open("a") as f:
        if new:
            f.write(",".join(row) + "\n")
        f.write(",".join(str(v) for v in row.values()) + "\n")


def check_writable_dir(path: str | Path) -> Path:
    """Checks that ``path`` is, or can be made, a folder to write results in, creating nothing:
    a run that fails before it writes leaves no empty folder behind."""
    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"cannot write to output folder {path}: {existing} is a file;"
                          " choose another --out")
    try:  # a probe file, not os.access: root passes os.access on read-only mounts
        tempfile.NamedTemporaryFile(dir=existing, prefix=".write-test.").close()
    except OSError as err:
        raise OutputError(f"cannot write to output folder {path} ({err.strerror});"
                          " choose another --out") from err
    return path


def check_writable_file(path: str | Path) -> Path:
    """Checks that a result file can be written at ``path`` (not a folder), creating nothing."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"--out {path} is a folder; give a file name, e.g. {path}/out.json")
    check_writable_dir(path.parent)
    return path


def ensure_writable_dir(path: str | Path) -> Path:
    """Creates ``path`` if needed (after `check_writable_dir`): call it when results are
    ready to be written."""
    path = check_writable_dir(path)
    path.mkdir(parents=True, exist_ok=True)
    return path
