"""Shared fixtures: tiny render configs and one small rendered dataset per test session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from h2r.sim.config import RenderConfig
from h2r.typed_config import from_dict

TINY = {"size": 32, "shard_frames": 20, "motion": {"episode_frames": 10}}


def tiny_config(**extra) -> RenderConfig:
    data = {**TINY, **extra}
    data["motion"] = {**TINY["motion"], **extra.get("motion", {})}
    return from_dict(RenderConfig, data)


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    # Prepared URDFs go to a per-session cache so tests never depend on (or pollute) the user's cache.
    os.environ["H2R_CACHE"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    from h2r.render.robot_dataset import render_dataset

    out = tmp_path_factory.mktemp("robot") / "ds"
    render_dataset(tiny_config(), out, frames=40, seed=3, workers=1, progress=False)
    return out


# Human demos for tests: 64 px so that keypoints can be checked against the mask, short random sequences.
TINY_HUMAN = {"size": 64, "human": {"random_episode_frames": 6, "test_every": 2}}


def tiny_human_config(**human) -> RenderConfig:
    return from_dict(RenderConfig, {**TINY_HUMAN, "human": {**TINY_HUMAN["human"], **human}})


@pytest.fixture(scope="session")
def tiny_demos(tmp_path_factory) -> Path:
    from h2r.render.human_demos import render_human_demos

    out = tmp_path_factory.mktemp("human") / "demos"
    render_human_demos(tiny_human_config(), out, demos=2, random_frames=6, seed=5, workers=1, progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_depth_demos(tmp_path_factory) -> Path:
    """The tiny demos rendered with their depth frames (`--depth=true`)."""
    from h2r.render.human_demos import render_human_demos

    out = tmp_path_factory.mktemp("human_depth") / "demos"
    render_human_demos(tiny_human_config(), out, demos=2, random_frames=6, seed=5, workers=1, progress=False,
                       depth=True)
    return out


def tiny_train_config(robot: Path, human: Path | None = None, mode: str = "cyclegan", **sections):
    """A TrainConfig small enough to run a step in well under a second on a CPU (32 px, 8 filters)."""
    from h2r.translation.train_config import TrainConfig

    data = {"data": {"robot": str(robot), "human": str(human or ""), "load_size": 32, "crop_size": 32},
            "model": {"mode": mode, "ngf": 4, "n_blocks": 1, "ndf": 4, "n_layers_d": 2, "joint_ngf": 4,
                      "joint_max_channels": 16, "encoder_hidden": [16], "decoder_hidden": [16]},
            "optim": {"steps": 6, "decay_steps": 3, "batch_size": 2},
            "loss": {"pool_size": 2},
            # fp32, as on a CPU without bf16 units: the tests that train behave alike on every CPU kind; the ones
            # about precision set it themselves.
            "runtime": {"bf16": False},
            "log": {"every": 1, "image_every": 3, "checkpoint_every": 3, "val_every": 2, "val_batches": 1,
                    "progress": False, "tensorboard": False}}
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    return from_dict(TrainConfig, data)


@pytest.fixture(scope="session")
def tiny_decoder(tmp_path_factory, tiny_dataset) -> Path:
    """A J_D checkpoint (a few joint_decoder steps on the tiny robot dataset)."""
    from h2r.translation.trainer import Trainer

    out = tmp_path_factory.mktemp("jd")
    trainer = Trainer(tiny_train_config(tiny_dataset, mode="joint_decoder"), out)
    return trainer.run()


@pytest.fixture(scope="session")
def tiny_joint(tmp_path_factory, tiny_dataset, tiny_demos, tiny_decoder) -> Path:
    """A `joint` checkpoint (a few steps at 32 px on the tiny robot and human datasets)."""
    from h2r.translation.trainer import Trainer

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder)})
    return Trainer(cfg, tmp_path_factory.mktemp("joint")).run()


@pytest.fixture(scope="session")
def tiny_silhouette_joint(tmp_path_factory, tiny_dataset, tiny_demos, tiny_decoder) -> Path:
    """A `joint` checkpoint whose J_E reads silhouettes against the empty scene, taught by the robot labels."""
    from h2r.translation.trainer import Trainer

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={
        "joint_decoder": str(tiny_decoder), "encoder_input": "silhouette"},
        loss={"lambda_robot_label": 1.0, "robot_label_batch": 3})
    return Trainer(cfg, tmp_path_factory.mktemp("sil_joint")).run()


@pytest.fixture(scope="session")
def tiny_cyclegan(tmp_path_factory, tiny_dataset, tiny_demos) -> Path:
    from h2r.translation.trainer import Trainer

    return Trainer(tiny_train_config(tiny_dataset, tiny_demos, "cyclegan"), tmp_path_factory.mktemp("cg")).run()


@pytest.fixture(scope="session")
def tiny_estimator(tmp_path_factory, tiny_demos) -> Path:
    """A synthetic pose estimator trained for a few steps on the tiny demos (a real checkpoint, not a good one)."""
    from h2r.pose.keypoint_net import KeypointNetConfig, train

    cfg = KeypointNetConfig(input_size=32, width=8, steps=40, batch=8, negatives=4)
    out = tmp_path_factory.mktemp("pose") / "estimator.pt"
    train(tiny_demos, out, cfg, progress=False)
    return out
