"""J_E reading depth beside its silhouette (model.encoder_depth): the depth channel, the person prior's drawn depth,
training on rendered RGB-D frames, and conversion that reads a demo's depth/ and refuses a video without any."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from h2r.conversion.inference import Translator
from h2r.datasets.sequences import open_sequences
from h2r.datasets.transforms import Silhouette, depth_code
from h2r.sim.camera import Camera, workspace_depth
from h2r.sim.config import RenderConfig
from h2r.translation.person_prior import PersonPrior, static_depth
from h2r.translation.train_data import DataError, TrainingData
from h2r.translation.trainer import Trainer

import convert
from tests.conftest import tiny_config, tiny_train_config

PRIOR = {"lambda_robot_label": 1.0, "robot_label_batch": 3, "robot_label_person": 0.5,
         "robot_label_person_trunk": "lean", "lambda_real": 0.0, "lambda_seq": 0.0}


@pytest.fixture(scope="module")
def depth_robot(tmp_path_factory):
    from h2r.render.robot_dataset import render_dataset

    out = tmp_path_factory.mktemp("robot_depth") / "ds"
    render_dataset(tiny_config(), out, frames=40, seed=3, workers=1, progress=False, depth=True)
    return out


@pytest.fixture(scope="module")
def depth_demos(tiny_depth_demos):
    return tiny_depth_demos


@pytest.fixture(scope="module")
def depth_joint(tmp_path_factory, depth_robot, depth_demos, tiny_decoder):
    cfg = tiny_train_config(depth_robot, depth_demos, "joint", model={
        "joint_decoder": str(tiny_decoder), "encoder_input": "silhouette", "encoder_depth": True}, loss=PRIOR)
    return Trainer(cfg, tmp_path_factory.mktemp("depth_joint")).run()


def test_the_depth_channel_is_near_bright_far_dark_and_zero_off_the_silhouette():
    z = np.array([[0.5, 1.0, 2.0, np.nan, 9.0]], np.float32)
    code = depth_code(z, 1.0, 2.0)
    assert code.tolist() == [[255, 255, 1, 0, 1]]  # clipped at both ends; a hole is 0
    empty = np.zeros((1, 5, 3), np.uint8)
    frame = empty.copy()
    frame[0, 1:3] = 200  # two pixels stand out of the empty scene
    sil = Silhouette(empty, 24, (1.0, 2.0))(frame, "f", np.full((1, 5), 1.5, np.float32))
    assert sil[0, :, 0].tolist() == [0, 255, 255, 0, 0] and sil[0, :, 2].tolist() == [0, 128, 128, 0, 0]
    with pytest.raises(ValueError, match="reads depth beside the silhouette"):
        Silhouette(empty, 24, (1.0, 2.0))(frame, "f")
    with pytest.raises(ValueError, match="depth frame of 4x1 for a colour frame of 5x1"):
        Silhouette(empty, 24, (1.0, 2.0))(frame, "f", np.ones((1, 4), np.float32))
    plain = Silhouette(empty, 24)(frame, "f")  # without a depth range: the silhouette in every channel, as before
    assert (plain[..., 2] == plain[..., 0]).all()


def test_the_workspace_depth_range_holds_the_table_and_the_person():
    cfg = RenderConfig()
    near, far = workspace_depth(cfg)
    cam = Camera.from_config(cfg.camera, 128)
    table = np.array([[*cfg.scene.table_center, cfg.scene.table_height]])
    person = np.array([[*cfg.human.stand_position, 1.3]])
    assert near < cam.depth(table)[0] < far and near < cam.depth(person)[0] < far


def test_the_person_prior_draws_the_arm_at_the_depth_of_its_world_points():
    cfg = RenderConfig()
    cam = Camera.from_config(cfg.camera, 128)
    span = workspace_depth(cfg)
    body = np.zeros((128, 128), bool)
    body[40:90, 55:70] = True
    body_z = np.where(body, 2.0, np.nan).astype(np.float32)
    prior = PersonPrior([body], cam, np.zeros(3), lean=True, depths=[body_z], depth_range=span)
    tcp = np.array([0.7, 0.1, 0.9])
    robot = np.zeros((128, 128, 3), np.uint8)
    out = prior.frame(robot, np.zeros((128, 128), bool), tcp, np.random.default_rng(0))
    u, v = np.round(cam.project(tcp[None])[0]).astype(int)
    assert out[v, u, 0] == 255
    want = depth_code(np.array([cam.depth(tcp[None])[0] - 0.04]), *span)[0]  # the forearm's near surface
    assert abs(int(out[v, u, 2]) - int(want)) <= 6
    assert ((out[..., 2] > 0) == (out[..., 0] > 0)).all()  # depth exactly where the silhouette is
    # The static depth of a video: the median over the frames that hold the pixel.
    sil = np.zeros((3, 2, 2), bool)
    sil[:, 0, 0] = True
    sil[0, 1, 1] = True
    depth = np.stack([np.full((2, 2), v, np.float32) for v in (1.0, 2.0, 4.0)])
    got = static_depth(sil, depth)
    assert got[0, 0] == 2.0 and got[1, 1] == 1.0 and np.isnan(got[0, 1])


def test_a_depth_reader_trains_converts_and_reads_the_depth(tmp_path, capsys, depth_joint, depth_demos):
    model = Translator.load(depth_joint, device="cpu")
    assert model.reads_depth and model.silhouette.depth_range is not None
    seq = open_sequences(depth_demos, split="test", random_frames=False)[0]
    frames = [seq.frame(i) for i in range(4)]
    with pytest.raises(ValueError, match="reads each frame's depth"):
        model.infer(frames, images=False)
    depth = seq.depth()[:4]
    a = model.infer(frames, images=False, depth=depth)["joints"]
    b = model.infer(frames, images=False, depth=depth + 0.5)["joints"]  # everything half a metre farther
    assert a.shape == (4, 6) and not np.allclose(a, b)  # it reads the depth channel
    # convert.py reads each demo's depth/ by itself, and says what a video without depth lacks
    out = tmp_path / "conv"
    assert convert.main(["--checkpoint", str(depth_joint), "--input", str(depth_demos), "--split", "test",
                         "--out", str(out), "--videos=false", "--quiet"]) == 0
    traj = json.loads(next(out.glob("*/trajectory.json")).read_text())
    assert np.isfinite(np.asarray(traj["joints_rad"], float)).all() and len(traj["joints_rad"]) == len(seq)
    capsys.readouterr()
    assert convert.main(["--checkpoint", str(depth_joint), "--input", str(depth_demos), "--split", "test",
                         "--out", str(tmp_path / "none"), "--videos=false", "--depth", "none", "--quiet"]) == 2
    said = capsys.readouterr().err
    assert "reads each frame's depth" in said and "convert.py --depth" in said


def test_encoder_depth_needs_depth_frames_and_a_silhouette_reader(tiny_dataset, depth_robot, depth_demos,
                                                                  tiny_demos, tiny_decoder):
    model = {"joint_decoder": str(tiny_decoder), "encoder_input": "silhouette", "encoder_depth": True}
    with pytest.raises(DataError, match="--depth=true"):
        TrainingData(tiny_train_config(tiny_dataset, depth_demos, "joint", model=model, loss=PRIOR))
    with pytest.raises(DataError, match="sequences have none"):
        TrainingData(tiny_train_config(depth_robot, tiny_demos, "joint", model=model, loss=PRIOR))
    with pytest.raises(ValueError, match="needs model.mode: joint and model.encoder_input: silhouette"):
        tiny_train_config(depth_robot, depth_demos, "joint",
                          model={**model, "encoder_input": "rgb"}, loss={"robot_label_person": 0.0})
    data = TrainingData(tiny_train_config(depth_robot, depth_demos, "joint", model=model, loss=PRIOR))
    batch = data.batch(0)
    enc = batch["human_enc"]
    on, off = enc[:, 0] > 0, enc[:, 0] == -1  # (resizing blends the silhouette's edge)
    assert on.any() and (enc[:, 2][off] == -1).all() and (enc[:, 2][on] > -1).any()  # depth where the person is
    assert torch.isfinite(batch["label_robot"]).all()
