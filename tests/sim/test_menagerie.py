import shutil
import zipfile

import pytest

from sim import menagerie


def test_provisioned_panda_verifies():
    robot_dir = menagerie.verify()
    assert (robot_dir / "panda.xml").is_file()
    assert len(menagerie.expected_checksums()) == 70  # 3 XML files + 67 meshes


def test_altered_file_is_detected(tmp_path):
    copy = tmp_path / menagerie.ROBOT
    shutil.copytree(menagerie.verify(), copy)
    (copy / "hand.xml").write_text("<mujoco/>")
    with pytest.raises(menagerie.MenagerieMissing, match="hand.xml"):
        menagerie.verify(tmp_path)


def test_provision_extracts_and_checks_a_wheel(tmp_path):
    source = menagerie.verify()
    wheel = tmp_path / "wheels" / "genesis_world-1.4.5-py3-none-any.whl"
    wheel.parent.mkdir()
    with zipfile.ZipFile(wheel, "w") as zf:
        for rel in menagerie.expected_checksums():
            zf.write(source / rel, f"genesis/assets/xml/{menagerie.ROBOT}/{rel}")
    root = tmp_path / "root"
    assert menagerie.provision(root, wheel_dir=wheel.parent) == root / menagerie.ROBOT
    assert menagerie.verify(root) == root / menagerie.ROBOT
