"""Fault injection: concurrent writers, a killed parent, bad input and what a kill leaves behind (issue 17).

Each test makes the fault happen for real (a second process, SIGKILL, a zero-byte file, a torn line) and checks
the outcome a user needs: a clear error with exit status 2 naming the file, and nothing earlier lost.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from h2r.datasets import format as fmt
from h2r.datasets.output_lock import OutputLocked, output_lock
from h2r.translation import checkpoint as ckpt_io

import convert
import evaluate
from h2r import checkpoints as envelope
from h2r import typed_config
from tests.conftest import tiny_train_config

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def render_cmd(out: Path, frames: int = 400, workers: int = 1) -> list[str]:
    return [PY, "-m", "render", "robot", "--out", str(out), "--frames", str(frames), "--size", "32", "--seed", "7",
            "--workers", str(workers), "--quiet", "--shard_frames=40", "--motion.episode_frames=10"]


def wait_for(cond, timeout: float = 60.0) -> None:
    deadline = time.time() + timeout
    while not cond():
        if time.time() > deadline:
            raise TimeoutError("the condition never held")
        time.sleep(0.05)


def children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


# -- 1-3: one writer per output folder ---------------------------------------------------------------------------
def test_a_second_render_into_the_same_folder_is_refused_and_the_first_finishes_whole(tmp_path):
    out = tmp_path / "D"
    # 1,600 frames: long enough (tens of seconds) that the second run starts while the first still renders.
    first = subprocess.Popen(render_cmd(out, frames=1600), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        wait_for(lambda: (tmp_path / ".D.lock").exists() and (out / fmt.SHARDS_DIR).is_dir())
        second = subprocess.run(render_cmd(out), cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2
        assert "another run is writing this folder" in second.stderr and "render robot" in second.stderr
        assert f"pid {first.pid}" in second.stderr
        assert first.poll() is None, "the first render ended before the second was refused: no race was tested"
    finally:
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    manifest = json.loads((out / fmt.MANIFEST).read_text())
    assert manifest["complete"] and len(manifest["shards"]) == 40
    check = subprocess.run([PY, "-m", "render", "check", str(out), "--quiet"], cwd=ROOT, capture_output=True,
                           text=True)
    assert check.returncode == 0, check.stderr
    assert not (tmp_path / ".D.lock").exists()  # removed when the run ended


def test_render_workers_die_with_their_parent(tmp_path):
    out = tmp_path / "D"
    parent = subprocess.Popen(render_cmd(out, frames=2000, workers=2), cwd=ROOT, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    # Wait until both workers are rendering (a temporary shard exists), then kill the parent outright.
    wait_for(lambda: len(children(parent.pid)) >= 2 and any((out / fmt.SHARDS_DIR).glob(".shard_*")), 120)
    workers = children(parent.pid)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    wait_for(lambda: not any(alive(w) for w in workers), 10)
    shards = sorted(p.name for p in (out / fmt.SHARDS_DIR).iterdir())
    time.sleep(1.0)
    assert sorted(p.name for p in (out / fmt.SHARDS_DIR).iterdir()) == shards  # nothing written after the kill
    # The next run takes over: the dead run's lock is gone with it, its temporary shards are cleaned up.
    r = subprocess.run(render_cmd(out, frames=80), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


def test_train_convert_and_report_refuse_a_folder_another_run_holds(tmp_path, tiny_dataset, tiny_joint, tiny_demos,
                                                                    capsys):
    from train import main as train_main

    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(typed_config.to_dict(tiny_train_config(tiny_dataset, mode="joint_decoder"))))
    with output_lock(tmp_path / "run", "another train"):
        assert train_main(["--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet"]) == 2
        assert "another run is writing this folder ('another train'" in capsys.readouterr().err
    assert not (tmp_path / "run" / "checkpoints").exists()
    with output_lock(tmp_path / "conv", "another convert"):
        assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out",
                             str(tmp_path / "conv"), "--quiet"]) == 2
        assert "another convert" in capsys.readouterr().err
    with output_lock(tmp_path / "rep", "another report"):
        assert evaluate.main(["report", "--checkpoints", str(tiny_joint), "--demos", str(tiny_demos), "--out",
                              str(tmp_path / "rep"), "--quiet"]) == 2
        assert "another report" in capsys.readouterr().err
    with output_lock(tmp_path / "x", "one"), pytest.raises(OutputLocked):
        with output_lock(tmp_path / "x", "two"):
            pass


# -- 4: report names that slug alike -------------------------------------------------------------------------------
def test_model_names_that_slug_alike_get_their_own_files():
    from h2r.evaluation.report import unique_slugs

    assert unique_slugs(["joint model", "joint_model", "Joint_Model"]) == ["joint_model", "joint_model_2",
                                                                             "Joint_Model_3"]
    assert unique_slugs(["模型", "モデル"]) == ["model", "model_2"]


# -- 5: tracebacks where a message belongs -------------------------------------------------------------------------
def test_outputs_that_cannot_be_written_are_refused_before_any_work(tmp_path, tiny_joint, tiny_demos, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out",
                         str(blocker / "out"), "--quiet"]) == 2
    assert "not writable" in capsys.readouterr().err
    assert evaluate.main(["judge", "--robot", str(tiny_demos), "--out", str(blocker / "judge.pt"), "--quiet"]) == 2
    assert "not writable" in capsys.readouterr().err
    assert blocker.read_text() == "not a folder"


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to run a child as another user")
def test_a_read_only_folder_as_a_non_root_user(tiny_joint, tiny_demos):
    """Root may write anywhere; a user may not. The check asks the OS for the user's permission."""
    import shutil
    import tempfile

    top = Path(tempfile.mkdtemp(prefix="h2r-ro-"))  # /tmp/h2r-ro-*: a user can look in
    try:
        os.chmod(top, 0o755)
        ro = top / "ro"
        ro.mkdir()
        os.chmod(ro, 0o555)
        code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from datasets import format as fmt\n"
                f"try:\n    fmt.check_writable({str(ro / 'out')!r})\n"
                "except PermissionError as e:\n    print(e); sys.exit(2)\n")
        r = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", PY, "-c", code],
                           capture_output=True, text=True)
        if r.returncode not in (0, 2):
            pytest.skip(f"cannot run a child as another user here: {r.stderr[-300:]}")
        assert r.returncode == 2 and "no write permission" in r.stdout, r.stdout + r.stderr
    finally:
        shutil.rmtree(top, ignore_errors=True)


def test_checkpoints_that_cannot_be_used_are_named(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(ckpt_io.CheckpointError, match="empty.pt: the file is empty"):
        ckpt_io.load(empty)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(os.urandom(64))
    with pytest.raises(ckpt_io.CheckpointError, match="junk.pt: not a readable checkpoint"):
        ckpt_io.load(junk)
    # A J_D of other network sizes: a message, not a size-mismatch traceback.
    from h2r.translation.trainer import Trainer

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder),
                                                                "joint_ngf": 8})
    with pytest.raises(ckpt_io.CheckpointError, match="cannot load J_D into this config's networks"):
        Trainer(cfg, tmp_path / "run")


def test_bad_values_on_the_command_line(tmp_path, tiny_dataset, capsys):
    from h2r.render.__main__ import main as render_main

    from train import main as train_main

    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(typed_config.to_dict(tiny_train_config(tiny_dataset, mode="joint_decoder"))))
    assert train_main(["--config", str(cfg), "--out", str(tmp_path / "run"), "--optim.steps=[1"]) == 2
    assert "is not valid YAML" in capsys.readouterr().err
    assert render_main(["robot", "--out", str(tmp_path / "big"), "--frames", "10", "--size", "100000"]) == 2
    assert "size must be 16 to 4096 px" in capsys.readouterr().err
    assert render_main(["robot", "--out", str(tmp_path / "w"), "--frames", "10", "--workers", "0"]) == 2
    assert "--workers must be" in capsys.readouterr().err
    assert not (tmp_path / "big").exists() and not (tmp_path / "w").exists()
    for fps in ("0", "-5"):
        with pytest.raises(SystemExit):
            convert.main(["--replay", str(tmp_path / "t.npy"), "--out", str(tmp_path / "o"), f"--fps={fps}"])
        assert "--fps: expected a frame rate from 0.1 to 1000 frames/s" in capsys.readouterr().err


def test_trajectory_files_that_cannot_be_replayed(tmp_path, capsys):
    base = {"kind": "h2r_trajectory", "format_version": 1, "fps": 15, "joints_rad": [[0.0] * 6]}
    for name, body, message in (("nojoints.json", base, "missing ['joints']"),
                                ("v9.json", {**base, "format_version": 9, "joints": {"names": []}},
                                 "format_version 9")):
        (tmp_path / name).write_text(json.dumps(body))
        assert convert.main(["--replay", str(tmp_path / name), "--out", str(tmp_path / "o"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert message in err and name in err


# -- 6: silent acceptance --------------------------------------------------------------------------------------------
def test_frames_of_mixed_sizes_are_refused_naming_the_file(tmp_path, tiny_joint, capsys):
    import cv2

    frames = tmp_path / "frames"
    frames.mkdir()
    for i in range(3):
        cv2.imwrite(str(frames / f"{i:04d}.png"), np.zeros((32, 32 if i != 2 else 40, 3), np.uint8))
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(frames), "--out", str(tmp_path / "o"),
                         "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "0002.png: a frame of 40x32 px" in err and not (tmp_path / "o").exists()


def test_nan_labels_and_corrupt_images_are_found(tmp_path, tiny_dataset):
    import shutil

    from h2r.datasets.check import check_dataset
    from h2r.datasets.robot_frames import RobotFrames

    ds = tmp_path / "ds"
    shutil.copytree(tiny_dataset, ds)
    check_dataset(ds, progress=False)  # a good copy passes
    # A PNG cut in half: the readers open the dataset without looking at it; check decodes it and names it.
    png = sorted((ds / fmt.SHARDS_DIR).glob("shard_*/rgb/*.png"))[3]
    png.write_bytes(png.read_bytes()[: png.stat().st_size // 2])
    RobotFrames(ds)
    with pytest.raises(fmt.DatasetFormatError, match=f"{png.name}: not a readable image"):
        check_dataset(ds, progress=False)
    # NaN in the end-effector positions (not only in the joints).
    labels = sorted((ds / fmt.SHARDS_DIR).glob("shard_*"))[0] / fmt.LABELS
    arrays = dict(np.load(labels))
    arrays["ee_position"][1, 0] = np.nan
    np.savez(labels, **arrays)
    with pytest.raises(fmt.DatasetFormatError, match="'ee_position' holds NaN"):
        RobotFrames(ds)
    r = subprocess.run([PY, "-m", "render", "check", str(ds), "--quiet"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "ee_position" in r.stderr


# -- 7: what a kill leaves behind ------------------------------------------------------------------------------------
def test_resume_after_a_kill_mid_write(tmp_path, tiny_dataset):
    """A partial checkpoint and sample grid are removed, a corrupt newest checkpoint is skipped for the one before,
    a torn metrics line is dropped, and the first line after the resume averages the same steps as an unbroken
    run's."""
    from h2r.translation.trainer import Trainer

    log = {"every": 2, "checkpoint_every": 3, "image_every": 100}
    cfg = tiny_train_config(tiny_dataset, mode="joint_decoder", log=log)
    whole = Trainer(cfg, tmp_path / "whole")
    whole.run()
    run = tmp_path / "run"
    t = Trainer(cfg, run)
    t.run(until=4)  # checkpoints at 3 and 4 (where it stopped)
    ck = run / "checkpoints"
    (ck / ".step_0000005.pt.tmp-999").write_bytes(b"partial")
    (run / "samples").mkdir(exist_ok=True)
    (run / "samples" / ".latest.tmp-42.png").write_bytes(b"partial")
    good = envelope.step_path(ck, 3)
    newest = envelope.step_path(ck, 4)
    newest.write_bytes(newest.read_bytes()[:100])  # corrupt, and the most recent
    os.utime(newest)
    with open(run / "metrics.jsonl", "a") as f:
        f.write('{"step": 5, "loss/l2": 0.')  # torn by the kill
    assert envelope.latest(ck) == good
    resumed = Trainer(cfg, run, resume=envelope.latest(ck))
    assert not (ck / ".step_0000005.pt.tmp-999").exists()
    assert not (run / "samples" / ".latest.tmp-42.png").exists()
    resumed.run()
    lines = [json.loads(ln) for ln in (run / "metrics.jsonl").read_text().splitlines()]
    ref = [json.loads(ln) for ln in (tmp_path / "whole" / "metrics.jsonl").read_text().splitlines()]
    assert [ln["step"] for ln in lines] == [ln["step"] for ln in ref]
    for a, b in zip(lines, ref, strict=True):  # step 4's window spans the resume: steps 3 and 4
        assert a["loss/l2"] == pytest.approx(b["loss/l2"], rel=1e-5)


# -- 8: JSON without NaN -----------------------------------------------------------------------------------------------
def test_json_written_by_the_project_has_no_nan(tmp_path):
    fmt.write_json_atomic(tmp_path / "m.json", {"a": float("nan"), "b": [1.0, float("inf")], "c": np.float64(2)})
    text = (tmp_path / "m.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [1.0, None], "c": 2.0}
