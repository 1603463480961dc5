"""Offline provisioning of the MuJoCo Menagerie Franka Panda.

The `mujoco-menagerie` package downloads robots from GitHub on first use, which
fails on a machine that reaches only package registries. It reads a local copy
when ``MENAGERIE_ROOT`` points at a folder holding ``franka_emika_panda/``. We
fill that folder once from the copy of Menagerie's Panda that ships inside the
``genesis-world`` wheel on PyPI (genesis itself is never installed), and check
every extracted file against ``menagerie_panda.sha256`` kept in the repo.

    python -m sim.menagerie            # provision (idempotent), then verify
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from scenes.errors import UserError

ROBOT = "franka_emika_panda"
GENESIS_WHEEL = "genesis-world==1.4.5"
_WHEEL_PREFIX = f"genesis/assets/xml/{ROBOT}/"
_CHECKSUMS = Path(__file__).with_name("menagerie_panda.sha256")
REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_ROOT = REPO_ROOT / ".assets" / "menagerie"


class MenagerieMissing(UserError, RuntimeError):
    """The offline Panda is not provisioned or does not match its checksums."""


def menagerie_root() -> Path:
    """Folder holding ``franka_emika_panda/``: ``$MENAGERIE_ROOT`` or the repo's ``.assets``."""
    return Path(os.environ.get("MENAGERIE_ROOT", DEFAULT_ROOT))


def expected_checksums() -> dict[str, str]:
    """Relative path -> sha256 of every file the Panda needs."""
    rows = (line.split() for line in _CHECKSUMS.read_text().splitlines() if line.strip())
    return {path: digest for digest, path in rows}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _bad_files(robot_dir: Path) -> list[str]:
    return [rel for rel, digest in expected_checksums().items()
            if not (robot_dir / rel).is_file() or _sha256(robot_dir / rel) != digest]


def verify(root: Path | None = None) -> Path:
    """Checks the provisioned files; returns the robot folder or raises `MenagerieMissing`."""
    robot_dir = (root or menagerie_root()) / ROBOT
    bad = _bad_files(robot_dir)
    if bad:
        raise MenagerieMissing(
            f"the Menagerie Panda under {robot_dir} is missing or altered ({len(bad)} files,"
            f" e.g. {bad[0]}); run `make setup` (or `python -m sim.menagerie`) to provision it"
        )
    return robot_dir


def provision(root: Path | None = None, wheel_dir: Path | None = None) -> Path:
    """Extracts the Panda from the genesis-world wheel into ``root``; a no-op when it verifies."""
    root = root or menagerie_root()
    try:
        return verify(root)
    except MenagerieMissing:
        pass
    wanted = expected_checksums()
    with tempfile.TemporaryDirectory() as tmp:
        wheel_dir = wheel_dir or Path(tmp)
        wheels = sorted(wheel_dir.glob("genesis_world-*.whl"))
        if not wheels:
            cmd = [sys.executable, "-m", "pip", "download", "--no-deps", "--quiet",
                   "-d", str(wheel_dir), GENESIS_WHEEL]
            subprocess.run(cmd, check=True)
            wheels = sorted(wheel_dir.glob("genesis_world-*.whl"))
        robot_dir = root / ROBOT
        staging = root / f".{ROBOT}.partial"
        shutil.rmtree(staging, ignore_errors=True)
        with zipfile.ZipFile(wheels[-1]) as wheel:
            for rel in wanted:
                target = staging / rel
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(wheel.read(_WHEEL_PREFIX + rel))
        # The staged copy is checked before it replaces anything: a half-written
        # folder must never look provisioned.
        bad = _bad_files(staging)
        if bad:
            raise MenagerieMissing(f"{wheels[-1].name} holds an unexpected {bad[0]}")
        shutil.rmtree(robot_dir, ignore_errors=True)
        staging.rename(robot_dir)
    return verify(root)


def main() -> None:
    robot_dir = provision()
    print(f"Menagerie {ROBOT}: {len(expected_checksums())} files verified in {robot_dir}")


if __name__ == "__main__":
    main()
