"""Fault injection, second round (issue 33): manifest names that leave their dataset, a lock taken through a
symlink, a finished run trained into, numeric values out of range, `pose train`'s output checked first, camera
files that are no camera, what killed runs leave, a cache that is a file, and what the messages say.

Each fault is made for real and each test fails on the code before the fix: the outcome checked is a clear error
(exit status 2) naming the key, the value and the file, with nothing outside --out written or removed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from h2r.datasets import format as fmt
from h2r.datasets.output_lock import OutputLocked, output_lock

import convert
from h2r import typed_config
from tests.conftest import tiny_train_config

ROOT = Path(__file__).resolve().parents[1]


def _edit_manifest(src: Path, dst: Path, edit) -> Path:
    shutil.copytree(src, dst)
    manifest = json.loads((dst / fmt.MANIFEST).read_text())
    edit(manifest)
    (dst / fmt.MANIFEST).write_text(json.dumps(manifest))
    return dst


@pytest.mark.parametrize("bad", ["ABSOLUTE", "../../elsewhere/demo_x", "demo_000/../../x", ".."])
def test_a_demo_name_that_leaves_the_dataset_is_refused_and_nothing_outside_is_touched(tmp_path, tiny_demos,
                                                                                      tiny_joint, capsys, bad):
    victim = tmp_path / "victim"  # a real demo folder elsewhere, which conversion must not replace
    victim.mkdir()
    (victim / "keep.txt").write_text("mine")
    name = str(victim) if bad == "ABSOLUTE" else bad

    def edit(m):
        m["demos"][0]["name"] = name
        m["splits"]["test"] = [name]

    ds = _edit_manifest(tiny_demos, tmp_path / "ds", edit)
    out = tmp_path / "out"
    for route in (["--checkpoint", str(tiny_joint)], ["--route", "pose", "--estimator", "mediapipe"]):
        code = convert.main([*route, "--input", str(ds), "--out", str(out), "--videos=false", "--quiet"])
        assert code == 2
        err = capsys.readouterr().err
        assert "dataset.json" in err and "plain folder name" in err and repr(name) in err
    assert sorted(p.name for p in victim.iterdir()) == ["keep.txt"] and (victim / "keep.txt").read_text() == "mine"
    assert not (tmp_path / "elsewhere").exists()


def test_a_shard_outside_the_robot_dataset_is_refused(tmp_path, tiny_dataset):
    from h2r.datasets.robot_frames import RobotFrames

    outside = tmp_path / "outside_shard"
    shutil.copytree(tiny_dataset / fmt.SHARDS_DIR / "shard_00000", outside)

    def edit(m):
        m["shards"][0] = str(outside)

    ds = _edit_manifest(tiny_dataset, tmp_path / "ds", edit)
    with pytest.raises(fmt.DatasetFormatError, match=r"shards\[0\] is .*outside_shard.*plain folder name"):
        RobotFrames(ds)
    r = subprocess.run([sys.executable, "-m", "render", "check", str(ds)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2 and "shards[0]" in r.stderr


def test_an_output_folder_that_is_a_symlink_out_of_out_is_refused(tmp_path, tiny_demos, tiny_joint, capsys):
    from h2r.datasets.human_demos import read_manifest

    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("mine")
    name = read_manifest(tiny_demos)["splits"]["test"][0]
    (out / name).symlink_to(elsewhere)
    code = convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out", str(out),
                         "--videos=false", "--quiet"])
    assert code == 2 and "outside" in capsys.readouterr().err
    assert sorted(p.name for p in elsewhere.iterdir()) == ["keep.txt"]


def test_the_lock_is_the_real_folders_so_a_symlink_to_it_is_refused(tmp_path):
    real, alias = tmp_path / "real", tmp_path / "alias"
    real.mkdir()
    alias.symlink_to(real)
    with output_lock(real, "first"):
        with pytest.raises(OutputLocked, match="another run is writing"):
            with output_lock(alias, "second"):
                pass


def _train(*args):
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)


def test_a_finished_run_is_not_trained_into_without_resume_or_overwrite(tmp_path, tiny_dataset):
    cfg = tmp_path / "jd.yaml"
    cfg.write_text(yaml.safe_dump(typed_config.to_dict(tiny_train_config(tiny_dataset, mode="joint_decoder"))))
    run = tmp_path / "run"
    assert _train("--config", cfg, "--out", run, "--quiet").returncode == 0
    final = run / "checkpoints" / "final.pt"
    before, lines = final.read_bytes(), (run / "metrics.jsonl").read_text()
    r = _train("--config", cfg, "--out", run, "--quiet")
    assert r.returncode == 2 and "finished run" in r.stderr and str(final) in r.stderr and "--resume" in r.stderr
    assert final.read_bytes() == before and (run / "metrics.jsonl").read_text() == lines
    # --overwrite trains anew: no old step checkpoint is left beside the new ones.
    r = _train("--config", cfg, "--out", run, "--quiet", "--overwrite", "--optim.steps=4", "--optim.decay_steps=2",
               "--log.checkpoint_every=4")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["final.pt", "step_0000004.pt"]
    assert [json.loads(ln)["step"] for ln in (run / "metrics.jsonl").read_text().splitlines()] == [1, 2, 3, 4]


@pytest.mark.parametrize("override, message", [
    ("--optim.lr=.nan", "optim.lr must be a finite number above 0, found nan"),
    ("--optim.steps=0", "optim.steps must be at least 1, found 0"),
    ("--optim.steps=-5", "optim.steps must be at least 1, found -5"),
    ("--optim.batch_size=0", "optim.batch_size must be at least 1"),
    ("--optim.beta1=1.5", "optim.beta1 must lie in [0, 1)"),
    ("--runtime.threads=-1", "runtime.threads must be 0"),
])
def test_training_values_out_of_range_are_refused_with_their_range(tmp_path, tiny_dataset, override, message):
    cfg = tmp_path / "jd.yaml"
    cfg.write_text(yaml.safe_dump(typed_config.to_dict(tiny_train_config(tiny_dataset, mode="joint_decoder"))))
    r = _train("--config", cfg, "--out", tmp_path / "run", "--quiet", "--optim.decay_steps=0", override)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert not (tmp_path / "run" / "checkpoints").exists() or not any((tmp_path / "run" / "checkpoints").iterdir())


def test_pose_train_checks_its_output_before_training(tmp_path, tiny_demos):
    def pose_train(*args):
        return subprocess.run([sys.executable, "-m", "pose", "train", "--data", str(tiny_demos), "--quiet",
                               "--steps=2", "--batch=2", "--input_size=32", "--width=4", *map(str, args)], cwd=ROOT,
                              capture_output=True, text=True, timeout=300)

    folder = tmp_path / "a_folder"
    folder.mkdir()
    r = pose_train("--out", folder)
    assert r.returncode == 2 and "found a folder" in r.stderr and "pose estimator:" not in r.stderr
    blocked = tmp_path / "file"
    blocked.write_text("")
    r = pose_train("--out", blocked / "estimator.pt")
    assert r.returncode == 2 and "not writable" in r.stderr and "pose estimator:" not in r.stderr
    r = pose_train("--out", tmp_path / "e.pt", "--steps=0")
    assert r.returncode == 2 and "steps must be at least 1, found 0" in r.stderr


@pytest.mark.parametrize("override, message", [
    ("motion.fps=0", "motion.fps must be a frame rate from 1 to 240, found 0"),
    ("motion.fps=-15", "motion.fps must be a frame rate from 1 to 240, found -15"),
    ("motion.fps=.nan", "motion.fps must be a frame rate from 1 to 240, found nan"),
    ("human.fps=0", "human.fps must be a frame rate"),
    ("camera.fov_deg=0", "camera.fov_deg must be the vertical field of view"),
])
def test_render_values_out_of_range_are_refused_before_any_folder_is_made(tmp_path, override, message):
    out = tmp_path / "ds"
    r = subprocess.run([sys.executable, "-m", "render", "robot", "--out", str(out), "--frames", "20", "--size", "32",
                        "--quiet", f"--{override}"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


def test_postprocess_values_are_checked_with_their_range():
    from h2r.conversion.postprocess import PostprocessConfig

    with pytest.raises(ValueError, match="odd number of frames .* found 4"):
        PostprocessConfig(savgol_window=4)
    with pytest.raises(ValueError, match="clearance must be a finite number of at least 0"):
        PostprocessConfig(clearance=-1)
    with pytest.raises(ValueError, match="velocity_scale must be a finite number above 0"):
        PostprocessConfig(velocity_scale=float("nan"))


@pytest.mark.parametrize("content, message", [
    (b"width: 64\nheight: 64\neye: &a [2, -1, 1]\ntarget: *a\nfov_deg: 50\n", "anchors and aliases"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not a text file"),
    (b"width: 64\nheight: 64\nK: [[100, 100, 32], [0, 100, 32], [0, 0, 1]]\n"
     b"camera_T_world: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n", "skew s under a tenth of fx"),
    (b"width: 64\nheight: 64\nK: [[100, 0, 32], [100, 100, 32], [0, 0, 1]]\n"
     b"camera_T_world: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n", "K must be"),
])
def test_camera_files_that_cannot_be_a_camera_are_named(tmp_path, content, message):
    from h2r.datasets import camera_file as calibration

    path = tmp_path / "camera.yaml"
    path.write_bytes(content)
    with pytest.raises(calibration.CalibrationError, match=message) as info:
        calibration.from_file(path)
    assert str(path) in str(info.value)


def test_a_camera_file_too_large_is_not_read(tmp_path):
    from h2r.datasets import camera_file as calibration

    path = tmp_path / "camera.yaml"
    path.write_bytes(b"# " + b"x" * (calibration.MAX_FILE_BYTES + 10))
    with pytest.raises(calibration.CalibrationError, match="at most"):
        calibration.from_file(path)


def test_temporaries_of_dead_runs_are_removed_and_live_ones_kept(tmp_path):
    from h2r.conversion import outputs

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (tmp_path / f".demo_000.tmp-{dead}").mkdir()
    (tmp_path / f".demo_000.old-{dead}").mkdir()
    (tmp_path / f".demo_001.tmp-{dead}.png").write_bytes(b"")
    live = tmp_path / f".demo_002.tmp-{os.getpid()}"
    live.mkdir()
    keep = tmp_path / ".demo_003.lock"
    keep.write_text("")
    outputs.remove_dead_temporaries(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, keep.name])


def test_a_cache_that_is_a_file_or_unwritable_is_named(tmp_path, monkeypatch):
    from h2r.robot import assets

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv("H2R_CACHE", str(blocker))
    with pytest.raises(assets.RobotAssetError, match="H2R_CACHE.*is a file, not a folder.*set H2R_CACHE"):
        assets.cache_root()


def test_checkpoint_messages_name_the_command_that_writes_them_and_what_differs(tmp_path, tiny_dataset):
    from h2r.evaluation.judge import Judge
    from h2r.translation import checkpoint as ckpt_io

    from h2r import checkpoints as envelope

    empty = tmp_path / "judge.pt"
    empty.write_bytes(b"")
    with pytest.raises(ckpt_io.CheckpointError, match="written by evaluate.py judge"):
        Judge.load(empty)
    try:
        torch_module = __import__("torch")
        torch_module.nn.Linear(2, 3).load_state_dict(torch_module.nn.Linear(2, 4).state_dict())
    except RuntimeError as exc:
        text = envelope.reason(exc)
    assert text.startswith("Error(s) in loading state_dict for Linear:") and "size mismatch" in text


def test_pose_estimate_on_a_zero_byte_video_is_a_clear_error(tmp_path):
    video, camera = tmp_path / "empty.mp4", tmp_path / "camera.yaml"
    video.write_bytes(b"")
    camera.write_text("width: 128\nheight: 128\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0, 1.0]\nfov_deg: 55\n")
    r = subprocess.run([sys.executable, "-m", "pose", "estimate", "--input", str(video), "--out", str(tmp_path / "o"),
                        "--estimator", "mediapipe", "--camera", str(camera)], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr and f"{video}: not a readable video" in r.stderr


def _with_file_size_limit(limit: int):
    """A child process whose writes past `limit` bytes per file fail as a full disk's do (EFBIG, with SIGXFSZ
    ignored): the kernel refuses the write, nothing is mocked."""
    import resource
    import signal

    def start():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return start


@pytest.mark.parametrize("command", ["render", "judge", "convert"])
def test_out_of_space_is_one_clear_message_and_no_temporary_stays(tmp_path, tiny_dataset, tiny_joint, tiny_demos,
                                                                   command):
    """Disk full (issue 33 #4): render, train-like checkpoint writers (the judge) and conversion exit 2 with one
    message naming the folder and what to do, no traceback; no temporary file or folder is left."""
    from h2r.robot.assets import prepare_urdf, robot_spec

    prepare_urdf(robot_spec("ur10"), 0.1)  # the mesh cache is written before the limit applies
    out = tmp_path / "out"
    argv = {"render": ["-m", "render", "robot", "--out", str(out), "--frames", "40", "--size", "64", "--workers", "1",
                       "--quiet"],
            "judge": ["evaluate.py", "judge", "--robot", str(tiny_dataset), "--steps", "2", "--out",
                      str(out / "judge.pt"), "--quiet"],
            "convert": ["convert.py", "--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out", str(out),
                        "--quiet"]}[command]
    r = subprocess.run([sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=300,
                       preexec_fn=_with_file_size_limit(20_000))
    assert r.returncode == 2, r.stderr[-2000:]
    # the limit stands in for a full disk, and the message says which of the two it is (faults round 3, item 3)
    assert "file-size limit (`ulimit -f`: EFBIG), not a full disk" in r.stderr, r.stderr[-2000:]
    assert "Traceback" not in r.stderr and str(out) in r.stderr
    left = [p for p in out.rglob("*") if ".tmp-" in p.name] if out.exists() else []
    assert left == []
    assert not (out / "judge.pt").exists() and not (out / fmt.MANIFEST).exists()


def test_a_checkpoint_whose_network_does_not_match_its_config_names_the_network(tiny_joint, tmp_path):
    """A G saved from another generator than its config builds: a CheckpointError naming the network and why (it
    raised AttributeError from the message's own helper before)."""
    import torch
    from h2r.checkpoints import CheckpointError
    from h2r.conversion.inference import Translator
    from h2r.translation import checkpoint as ckpt_io

    payload = torch.load(tiny_joint, weights_only=True)
    payload["networks"]["G"] = {"model.1.weight": torch.zeros(1)}
    bad = ckpt_io.save(tmp_path / "bad.pt", {k: v for k, v in payload.items() if k not in ("kind", "format_version")})
    with pytest.raises(CheckpointError, match="network G does not match its config"):
        Translator.load(bad, "cpu")
