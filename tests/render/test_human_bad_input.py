"""Settings that cannot give demonstrations fail first, with the reason, and write nothing."""

import pytest
from h2r.render.__main__ import main
from h2r.render.human_demos import DemoConfigError, render_human_demos

from tests.conftest import tiny_human_config


def _nothing_written(path):
    return not path.exists() or not any(p.is_file() for p in path.rglob("*"))


def test_zero_demos(tmp_path, capsys):
    with pytest.raises(ValueError, match="--demos must be at least 1, found 0"):
        render_human_demos(tiny_human_config(), tmp_path / "o", demos=0, random_frames=0, seed=0, progress=False)
    assert main(["human-demos", "--out", str(tmp_path / "o"), "--demos", "0", "--quiet"]) == 2
    assert "--demos must be at least 1" in capsys.readouterr().err
    assert _nothing_written(tmp_path / "o")


def test_goal_off_the_table(tmp_path):
    cfg = tiny_human_config(goal_x=(0.5, 1.6))
    with pytest.raises(DemoConfigError, match=r"goal region corner \(1.6, -0.45\).*off the table"):
        render_human_demos(cfg, tmp_path / "o", demos=1, random_frames=0, seed=0, progress=False)
    assert _nothing_written(tmp_path / "o")


def test_goal_out_of_the_persons_reach(tmp_path):
    # The person steps 0.7 m back from the table: the far goal corners are beyond any lean.
    cfg = tiny_human_config(stand_position=(-0.7, 0.0))
    with pytest.raises(DemoConfigError, match=r"out of reach of the demonstrator .*cm short"):
        render_human_demos(cfg, tmp_path / "o", demos=1, random_frames=0, seed=0, progress=False)
    assert _nothing_written(tmp_path / "o")


def test_goal_out_of_the_robots_reach(tmp_path):
    # A pan range of +-0.3 rad cannot point the arm at the corners of the table.
    limits = [[-0.3, 0.3], [-2.6, 0.0], [-2.6, 2.6], [-3.14159, 3.14159], [-3.14159, 3.14159], [-3.14159, 3.14159]]
    from h2r.sim.config import RenderConfig
    from h2r.typed_config import from_dict

    cfg = from_dict(RenderConfig, {"size": 64, "robot": {"joint_limits": limits}})
    with pytest.raises(DemoConfigError, match="out of reach of the ur10: no IK solution within the joint limits"):
        render_human_demos(cfg, tmp_path / "o", demos=1, random_frames=0, seed=0, progress=False)
    assert _nothing_written(tmp_path / "o")


def test_camera_that_misses_the_table(tmp_path):
    from h2r.sim.config import RenderConfig
    from h2r.typed_config import from_dict

    cfg = from_dict(RenderConfig, {"size": 64, "camera": {"target": [3.0, -4.0, 1.9]}})
    with pytest.raises(DemoConfigError, match="does not see the table: block location .* outside the image"):
        render_human_demos(cfg, tmp_path / "o", demos=1, random_frames=0, seed=0, progress=False)
    assert _nothing_written(tmp_path / "o")


def test_cli_renders_and_summarises(tmp_path, capsys):
    code = main(["human-demos", "--out", str(tmp_path / "d"), "--demos", "1", "--random-frames", "3", "--size", "32",
                 "--workers", "1", "--seed", "2", "--quiet", "--reference=false"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "1 pick-and-place demos" in out and "3 frames of random human motion" in out
    assert (tmp_path / "d" / "demos" / "demo_00000" / "video.mp4").is_file()
    assert not (tmp_path / "d" / "demos" / "demo_00000" / "reference").exists()
