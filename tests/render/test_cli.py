"""The real command line, end to end, as scripts and the docs use it."""

import subprocess
import sys
from pathlib import Path

from h2r.datasets.robot_frames import RobotFrames


def _run(*args):
    # From another working directory on purpose: the UR10 must be found wherever the package is installed (from
    # outside the checkout the package is h2r.render).
    return subprocess.run([sys.executable, "-m", "h2r.render", *args], cwd=Path.home(), capture_output=True,
                          text=True, timeout=300)


def test_render_robot_command_writes_a_readable_dataset(tmp_path):
    out = tmp_path / "cli"
    args = ["robot", "--out", str(out), "--frames", "30", "--size", "32", "--workers", "2", "--seed", "1",
            "--quiet", "--motion.episode_frames=10", "--shard_frames=10"]
    first = _run(*args)
    assert first.returncode == 0, first.stderr
    assert "30 frames of ur10 at 32x32" in first.stdout and "shards present: 3/3" in first.stdout
    ds = RobotFrames(out)
    assert len(ds) == 30 and ds[29]["meta"]["episode"] == 2
    again = _run(*args)  # finished shards are skipped
    assert again.returncode == 0 and "this run: 0 frames" in again.stdout


def test_bad_config_key_is_a_clear_error(tmp_path):
    res = _run("robot", "--out", str(tmp_path / "x"), "--frames", "10", "--camera.fov=40")
    assert res.returncode == 2
    assert "unknown key 'fov'" in res.stderr and "fov_deg" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "x").exists()
