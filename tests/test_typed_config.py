import pytest
from h2r.sim.config import RenderConfig
from h2r.typed_config import ConfigError, load


def test_defaults_and_overrides(tmp_path):
    cfg = load(RenderConfig, None, ["--motion.fps=30", "size=64", "camera.eye=[1, 2, 3]"])
    assert cfg.motion.fps == 30.0 and cfg.size == 64 and cfg.camera.eye == (1.0, 2.0, 3.0)
    assert load(RenderConfig, None, ["--motion.fps=3e1"]).motion.fps == 30.0  # YAML 1.1 reads 3e1 as a string


def test_unknown_key_names_the_closest(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("motion:\n  episode_frame: 10\n")
    with pytest.raises(ConfigError, match=r"c.yaml.motion: unknown key 'episode_frame' \(closest valid key: "
                                          r"'episode_frames'\)"):
        load(RenderConfig, path)
    with pytest.raises(ConfigError, match="unknown key 'szie'.*'size'"):
        load(RenderConfig, None, ["szie=3"])


def test_wrong_types_are_errors(tmp_path):
    with pytest.raises(ConfigError, match="motion.fps: expected a number, found str"):
        load(RenderConfig, None, ["motion.fps=fast"])
    with pytest.raises(ConfigError, match=r"camera.eye: expected 3 values, found 2"):
        load(RenderConfig, None, ["camera.eye=[1, 2]"])
    with pytest.raises(ConfigError, match="shard_frames .* multiple of motion.episode_frames"):
        load(RenderConfig, None, ["shard_frames=30"])


def test_every_shipped_config_loads():
    """Each config in configs/ is valid for what reads it: a typo in one would only show when a user runs it."""
    from pathlib import Path

    from h2r.translation.train_config import TrainConfig

    root = Path(__file__).resolve().parents[1] / "configs"
    train, render = sorted(root.glob("*.yaml")), sorted((root / "render").glob("*.yaml"))
    assert len(train) >= 9 and len(render) >= 3
    for path in train:
        assert load(TrainConfig, path).model.mode in ("cyclegan", "joint", "joint_decoder"), path
    for path in render:
        load(RenderConfig, path)


def test_a_config_starts_from_its_base(tmp_path):
    (tmp_path / "a.yaml").write_text("size: 96\ncamera:\n  fov_deg: 40\n  near: 0.05\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.yaml").write_text("base: ../a.yaml\ncamera:\n  fov_deg: 50\n")
    cfg = load(RenderConfig, tmp_path / "sub" / "b.yaml", ["camera.far=9"])
    # the base's keys, the file's own over them (sections merged key by key), the command line over both
    assert (cfg.size, cfg.camera.fov_deg, cfg.camera.near, cfg.camera.far) == (96, 50, 0.05, 9)
    (tmp_path / "c.yaml").write_text("base: missing.yaml\n")
    with pytest.raises(ConfigError, match="config file not found: .*missing.yaml \\(the base of .*c.yaml\\)"):
        load(RenderConfig, tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("base: e.yaml\n")
    (tmp_path / "e.yaml").write_text("base: d.yaml\n")
    with pytest.raises(ConfigError, match="base: chain comes back to itself"):
        load(RenderConfig, tmp_path / "d.yaml")


def test_the_commands_take_settings_in_one_dialect(capsys):
    import argparse

    from h2r.typed_config import parse_bool, parse_with_settings

    p = argparse.ArgumentParser(prog="x")
    p.add_argument("--out")
    p.add_argument("--reference", type=parse_bool, default=True)
    args, settings = parse_with_settings(p, ["--out", "o", "--camera.fov_deg=40", "--reference=false", "--fps=3"])
    assert args.out == "o" and args.reference is False and settings == ["--camera.fov_deg=40", "--fps=3"]
    with pytest.raises(SystemExit):
        parse_with_settings(p, ["--out", "o", "--set", "camera.fov_deg=40"])
    assert "settings are given as --section.key=value" in capsys.readouterr().err
