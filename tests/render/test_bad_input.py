import json

import pytest
from h2r.datasets import format as fmt
from h2r.render.__main__ import main
from h2r.render.motion import UnsatisfiableMotionError
from h2r.render.robot_dataset import render_dataset
from h2r.robot.assets import RobotAssetError

from tests.conftest import tiny_config


def _empty(path):
    return not path.exists() or not any(p for p in path.rglob("*") if p.is_file())


def test_unknown_robot(tmp_path):
    with pytest.raises(RobotAssetError, match="unknown robot 'ur11'.*ur10"):
        render_dataset(tiny_config(robot={"name": "ur11"}), tmp_path / "o", 20, 0, progress=False)
    assert _empty(tmp_path / "o")


def test_missing_urdf(tmp_path):
    with pytest.raises(RobotAssetError, match="URDF not found: .*nope.urdf"):
        render_dataset(tiny_config(robot={"urdf": str(tmp_path / "nope.urdf")}), tmp_path / "o", 20, 0,
                       progress=False)
    assert _empty(tmp_path / "o")


def test_joint_limits_outside_the_urdf(tmp_path):
    limits = [[-1, 1], [-2, 0], [-4.0, 4.0], [-1, 1], [-1, 1], [-1, 1]]  # elbow is +-pi in the URDF
    with pytest.raises(ValueError, match="elbow_joint.*outside the URDF"):
        render_dataset(tiny_config(robot={"joint_limits": limits}), tmp_path / "o", 20, 0, progress=False)
    assert _empty(tmp_path / "o")


def test_unsatisfiable_workspace(tmp_path):
    # A 3 m clearance from the floor cannot be kept by any pose.
    cfg = tiny_config(motion={"clearance": 3.0, "max_tries": 30})
    with pytest.raises(UnsatisfiableMotionError, match="leave \\(almost\\) no free space"):
        render_dataset(cfg, tmp_path / "o", 20, 0, progress=False)
    assert _empty(tmp_path / "o")


def test_unwritable_output(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(PermissionError, match="not writable"):
        render_dataset(tiny_config(), blocker / "out", 20, 0, progress=False)
    assert blocker.read_text() == "not a folder"


def test_other_format_version_is_refused(tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    (out / fmt.MANIFEST).write_text(json.dumps({"format_version": 0, "kind": "robot_frames"}))
    with pytest.raises(fmt.DatasetFormatError, match="format_version 0"):
        render_dataset(tiny_config(), out, 20, 0, progress=False)
    assert [p.name for p in out.rglob("*")] == [fmt.MANIFEST]


def test_cli_reports_errors_without_traceback(tmp_path, capsys):
    assert main(["robot", "--out", str(tmp_path / "o"), "--frames", "20", "--robot.nmae=ur10"]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'nmae'" in err and "closest valid key: 'name'" in err
    with pytest.raises(SystemExit):
        main(["robot", "--out", str(tmp_path / "o"), "--shard", "3/2"])
    assert "expected 0 <= I < N" in capsys.readouterr().err
