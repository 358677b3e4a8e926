"""bench/joint_reader.py: J_E trained alone is the joint run's J_E wherever J_E's one teacher is the robot labels."""

from __future__ import annotations

import pytest
import torch
from h2r.translation import checkpoint as ckpt_io
from h2r.translation.trainer import Trainer

from bench.joint_reader import check_reader_only, train_reader
from tests.conftest import tiny_train_config

LABELS_ONLY = {"lambda_real": 0.0, "lambda_seq": 0.0, "lambda_joint_cycle": 0.0, "diff_into": "generator",
               "lambda_robot_label": 1.0, "robot_label_batch": 3}


def test_the_reader_learns_what_the_joint_runs_j_e_learns(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder)},
                            loss=LABELS_ONLY, optim={"steps": 3, "decay_steps": 1})
    joint = ckpt_io.load(Trainer(cfg, tmp_path / "joint").run())["networks"]
    reader = ckpt_io.load(train_reader(cfg, tmp_path / "reader", progress=False))["networks"]
    start = Trainer(cfg, tmp_path / "start").model.nets
    params = dict(start["J_E"].named_parameters())
    assert any(not torch.equal(reader["J_E"][k], p) for k, p in params.items())  # it trained
    for k in params:  # the same steps as the joint run's J_E (running statistics aside: J_E also reads x there)
        assert torch.allclose(reader["J_E"][k], joint["J_E"][k], atol=1e-5), k
    assert all(torch.equal(reader["G"][k], v) for k, v in start["G"].state_dict().items())  # G is not its business


@pytest.mark.parametrize("change", [
    {"loss": {"lambda_real": 0.1}}, {"loss": {"lambda_seq": 0.1}}, {"loss": {"lambda_joint_cycle": 1.0}},
    {"loss": {"diff_into": "both"}}, {"loss": {"lambda_robot_label": 0.0}},
    {"model": {"renderer_of": "joint.pt", "generator_condition": "sketch"}, "loss": {"robot_pair_batch": 2}}])
def test_a_config_whose_j_e_has_another_teacher_is_refused(change, tiny_dataset, tiny_demos, tiny_decoder):
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint",
                            model={"joint_decoder": str(tiny_decoder), **change.get("model", {})},
                            loss={**LABELS_ONLY, **change.get("loss", {})})
    with pytest.raises(SystemExit, match="robot labels alone") as refused:
        check_reader_only(cfg)
    key, value = next(iter(next(iter(change.values())).items()))
    assert f"{key}={value}" in str(refused.value)  # it names what is in the way
