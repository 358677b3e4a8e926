"""train.py from the command line: its outputs, and a clear error for each kind of bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from h2r.translation import checkpoint as ckpt_io

from h2r import checkpoints as envelope
from h2r import typed_config
from tests.conftest import tiny_train_config

ROOT = Path(__file__).resolve().parents[2]


def write_config(path: Path, cfg) -> Path:
    path.write_text(yaml.safe_dump(typed_config.to_dict(cfg)))
    return path


def train(*args, cwd=ROOT):
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_cli_trains_prints_the_checkpoint_and_resumes(tmp_path, tiny_dataset):
    cfg = write_config(tmp_path / "jd.yaml", tiny_train_config(tiny_dataset, mode="joint_decoder"))
    r = train("--config", cfg, "--out", tmp_path / "run", "--optim.steps=4", "--optim.decay_steps=2", "--quiet")
    assert r.returncode == 0, r.stderr
    final = Path(r.stdout.strip().splitlines()[-1])
    assert final == tmp_path / "run" / "checkpoints" / "final.pt" and ckpt_io.load(final)["step"] == 4
    assert "optim.steps" in r.stderr  # the changed-from-default keys are listed
    # Resume from the newest step checkpoint with a longer schedule given as an override.
    r = train("--resume", "auto", "--out", tmp_path / "run", "--optim.steps=6", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "resuming from" in r.stderr and "final.pt" in r.stderr
    resumed = ckpt_io.load(final)
    assert resumed["step"] == 6
    # The longer schedule holds: constant for 6 - 2 steps, then decaying, never below zero.
    assert 0 < resumed["optimizers"]["J_D"]["param_groups"][0]["lr"] < 2e-4


@pytest.mark.parametrize("override, message", [
    ("--loss.lamda_cycle=5", "unknown key 'lamda_cycle' in loss (closest valid key: 'lambda_cycle')"),
    ("--optim.stesp=5", "closest valid key: 'steps'"),
    ("--model.mode=pix2pix", "expected one of ['cyclegan', 'joint_decoder', 'joint']"),
    ("--data.robot=/nonexistent/robot", "data.robot: expected a robot dataset"),
    ("--data.flip_robot=true --model.mode=joint_decoder", "would break their labels"),
])
def test_bad_config_is_a_clear_error(tmp_path, tiny_dataset, override, message):
    cfg = write_config(tmp_path / "c.yaml", tiny_train_config(tiny_dataset, mode="joint_decoder"))
    r = train("--config", cfg, "--out", tmp_path / "run", *override.split())
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_missing_human_folder(tmp_path, tiny_dataset):
    from h2r.translation.train_data import DataError, TrainingData

    with pytest.raises(DataError, match="data.human: .*nothing"):
        TrainingData(tiny_train_config(tiny_dataset, tmp_path / "missing", "cyclegan"))


def test_joint_count_mismatch_and_corrupt_checkpoints(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    from h2r.translation.trainer import Trainer

    ckpt = ckpt_io.load(tiny_decoder)
    ckpt["joints"]["names"] = ckpt["joints"]["names"][:5]
    five = tmp_path / "five_joints.pt"
    torch.save(ckpt, five)
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(five)})
    with pytest.raises(ckpt_io.CheckpointError, match="trained for 5 joints .* has 6"):
        Trainer(cfg, tmp_path / "run")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(Path(tiny_decoder).read_bytes()[:5000])
    for bad in (junk, truncated):
        with pytest.raises(ckpt_io.CheckpointError, match=f"{bad.name}: not a readable checkpoint"):
            ckpt_io.load(bad)


class Payload:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_loading_never_executes_code(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"kind": envelope.TRANSLATION, "format_version": 1, "payload": Payload()}, path)
    with pytest.raises(ckpt_io.CheckpointError, match="not a readable checkpoint"):
        ckpt_io.load(path)


def test_a_run_that_dies_keeps_its_last_good_checkpoint(tmp_path, tiny_dataset):
    from h2r.translation.trainer import Trainer

    t = Trainer(tiny_train_config(tiny_dataset, mode="joint_decoder", log={"checkpoint_every": 2}), tmp_path / "r")

    def die(step, losses):
        if step == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        t.run(on_step=die)
    folder = tmp_path / "r" / "checkpoints"
    assert sorted(p.name for p in folder.iterdir()) == ["step_0000002.pt", "step_0000004.pt"]
    assert ckpt_io.load(folder / "step_0000004.pt")["step"] == 4


def test_plain_cyclegan_on_image_folders(tmp_path, tiny_dataset):
    import cv2
    from h2r.translation.trainer import Trainer

    rng = np.random.default_rng(0)
    for name in ("trainA", "trainB"):
        (tmp_path / name).mkdir()
        for i in range(3):
            cv2.imwrite(str(tmp_path / name / f"{i}.jpg"), rng.integers(0, 255, (40, 50, 3), dtype=np.uint8))
    cfg = tiny_train_config("", "", "cyclegan", data={"folder_a": str(tmp_path / "trainA"),
                                                      "folder_b": str(tmp_path / "trainB"), "load_size": 36,
                                                      "flip_human": True, "flip_robot": True},
                            optim={"steps": 2, "decay_steps": 1})
    path = Trainer(cfg, tmp_path / "run").run()
    assert ckpt_io.load(path)["step"] == 2
    (tmp_path / "trainA" / "notes.txt").write_text("x")
    from h2r.translation.train_data import DataError

    with pytest.raises((DataError, ValueError), match="notes.txt"):
        Trainer(cfg, tmp_path / "run2")
