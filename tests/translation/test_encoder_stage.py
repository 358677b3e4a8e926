"""model.encoder_alone (translation/encoder_stage.py): J_E trained alone is the joint run's J_E wherever J_E's one
teacher is the robot labels; it is refused elsewhere; the renderer stage's G joins it into the route's model."""

from __future__ import annotations

import pytest
import torch
from h2r.checkpoints import CheckpointError
from h2r.conversion.inference import Translator
from h2r.datasets.sequences import open_sequences
from h2r.translation import checkpoint as ckpt_io
from h2r.translation.renderer_stage import join
from h2r.translation.trainer import Trainer

from bench.joint_reader import train_reader
from tests.conftest import tiny_train_config

LABELS_ONLY = {"lambda_real": 0.0, "lambda_seq": 0.0, "lambda_joint_cycle": 0.0, "diff_into": "generator",
               "lambda_robot_label": 1.0, "robot_label_batch": 3}


def test_j_e_alone_learns_what_the_joint_runs_j_e_learns(tmp_path, tiny_dataset, tiny_demos, tiny_decoder, capsys):
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder)},
                            loss=LABELS_ONLY, optim={"steps": 3, "decay_steps": 1})
    joint = ckpt_io.Checkpoint.read(Trainer(cfg, tmp_path / "joint").run())
    alone = ckpt_io.Checkpoint.read(train_reader(cfg, tmp_path / "alone", progress=False))
    start = Trainer(cfg, tmp_path / "start").model.nets
    params = dict(start["J_E"].named_parameters())
    assert any(not torch.equal(alone.network("J_E")[k], p) for k, p in params.items())  # it trained
    for k in params:  # the same steps as the joint run's J_E
        assert torch.allclose(alone.network("J_E")[k], joint.network("J_E")[k], atol=1e-5), k
    for name in ("G", "F", "D_X", "D_Y"):  # not its business: as drawn, and recorded so
        assert all(torch.equal(alone.network(name)[k], v) for k, v in start[name].state_dict().items()), name
    assert sorted(alone.untrained) == ["D_X", "D_Y", "F", "G"] and joint.untrained == []
    assert all(torch.equal(alone.network("J_D")[k], v) for k, v in joint.network("J_D").items())  # the pre-trained J_D
    assert alone.config["model"]["encoder_alone"] is True
    capsys.readouterr()
    Translator.load(alone.path, device="cpu")  # converting with it would write G's noise: said, with the way out
    err = capsys.readouterr().err
    assert "its G never trained" in err and "translation join" in err


def test_the_renderer_stage_joins_j_e_alone_into_the_routes_model(tmp_path, tiny_dataset, tiny_demos, tiny_decoder,
                                                                   capsys):
    base = {"model": {"joint_decoder": str(tiny_decoder), "generator_condition": "sketch"}, "loss": LABELS_ONLY,
            "optim": {"steps": 2, "decay_steps": 1}}
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", **base)
    alone = train_reader(cfg, tmp_path / "alone", progress=False)
    renderer_cfg = tiny_train_config(
        tiny_dataset, tiny_demos, "joint", model={**base["model"], "renderer": True, "renderer_init": "fresh"},
        loss={**LABELS_ONLY, "robot_pair_batch": 2}, optim=base["optim"])
    renderer = Trainer(renderer_cfg, tmp_path / "renderer").run()
    from_its_g = tiny_train_config(
        tiny_dataset, tiny_demos, "joint", model={**base["model"], "renderer_of": str(alone)},
        loss={**LABELS_ONLY, "robot_pair_batch": 2}, optim=base["optim"])
    with pytest.raises(CheckpointError, match="never trained"):  # G from a G that never trained: refused
        Trainer(from_its_g, tmp_path / "from_its_g")
    assert sorted(ckpt_io.Checkpoint.read(renderer).untrained) == ["D_X", "D_Y", "F", "J_E"]
    joined = ckpt_io.Checkpoint.read(join(renderer, alone, tmp_path / "model.pt"))
    a, r = ckpt_io.Checkpoint.read(alone), ckpt_io.Checkpoint.read(renderer)
    assert all(torch.equal(joined.network("J_E")[k], v) for k, v in a.network("J_E").items())
    assert all(torch.equal(joined.network("G")[k], v) for k, v in r.network("G").items())
    assert sorted(joined.untrained) == ["D_X", "D_Y", "F"]  # what the route never reads
    frame = next(open_sequences(tiny_demos, split="test")[0].frames())
    capsys.readouterr()
    out = Translator.load(tmp_path / "model.pt", device="cpu").infer([frame], images=True)
    assert out["joints"].shape == (1, 6) and out["G"].shape[0] == 1
    assert "never trained" not in capsys.readouterr().err  # everything the route reads has trained


@pytest.mark.parametrize("change", [
    {"loss": {"lambda_real": 0.1}}, {"loss": {"lambda_seq": 0.1}}, {"loss": {"lambda_joint_cycle": 1.0}},
    {"loss": {"diff_into": "both"}}, {"loss": {"lambda_robot_label": 0.0}},
    {"model": {"renderer": True, "renderer_init": "fresh", "generator_condition": "sketch"},
     "loss": {"robot_pair_batch": 2}}])
def test_a_config_whose_j_e_has_another_teacher_is_refused(change, tiny_dataset, tiny_demos, tiny_decoder):
    with pytest.raises(ValueError, match="the full run's J_E only where its one teacher is the robot labels") as no:
        tiny_train_config(tiny_dataset, tiny_demos, "joint",
                          model={"joint_decoder": str(tiny_decoder), "encoder_alone": True,
                                 **change.get("model", {})},
                          loss={**LABELS_ONLY, **change.get("loss", {})})
    key, value = next(iter(next(iter(change.values())).items()))
    assert f"{key}={value}" in str(no.value)  # it names what is in the way


def test_j_e_alone_trains_without_j_d_and_the_join_puts_the_pre_trained_one_in(tmp_path, tiny_dataset, tiny_demos,
                                                                               tiny_decoder):
    base = {"model": {"generator_condition": "sketch"}, "loss": LABELS_ONLY, "optim": {"steps": 2, "decay_steps": 1}}
    with_jd = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={**base["model"],
                                "joint_decoder": str(tiny_decoder)}, loss=LABELS_ONLY, optim=base["optim"])
    without = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={**base["model"], "encoder_alone": True},
                                loss=LABELS_ONLY, optim=base["optim"])
    a = ckpt_io.Checkpoint.read(train_reader(with_jd, tmp_path / "with", progress=False))
    b = ckpt_io.Checkpoint.read(Trainer(without, tmp_path / "without").run())
    for k, v in a.network("J_E").items():  # J_E reads nothing of J_D
        assert torch.equal(b.network("J_E")[k], v), k
    assert sorted(b.untrained) == ["D_X", "D_Y", "F", "G", "J_D"]
    renderer_cfg = tiny_train_config(
        tiny_dataset, tiny_demos, "joint", model={**base["model"], "renderer": True, "renderer_init": "fresh"},
        loss={**LABELS_ONLY, "robot_pair_batch": 2}, optim=base["optim"])
    renderer = Trainer(renderer_cfg, tmp_path / "renderer").run()
    with pytest.raises(CheckpointError, match="without J_D.*--joint-decoder"):  # no J_D to be had: said, with the way
        join(renderer, b.path, tmp_path / "no_jd.pt")
    assert not (tmp_path / "no_jd.pt").exists()
    with pytest.raises(CheckpointError, match="model.joint_decoder must be a joint_decoder checkpoint"):
        join(renderer, b.path, tmp_path / "wrong.pt", joint_decoder=renderer)
    joined = ckpt_io.Checkpoint.read(join(renderer, b.path, tmp_path / "model.pt", joint_decoder=tiny_decoder))
    want = ckpt_io.Checkpoint.read(join(renderer, a.path, tmp_path / "model_with.pt"))  # J_D loaded at the start
    for name in want["networks"]:
        assert all(torch.equal(joined.network(name)[k], v) for k, v in want.network(name).items()), name
    assert sorted(joined.untrained) == ["D_X", "D_Y", "F"]
    assert joined.config["model"]["joint_decoder"] == str(tiny_decoder)
    # a joint run with its own J_D takes no other one
    other = ckpt_io.Checkpoint.read(tiny_decoder)
    other["networks"]["J_D"] = {k: v + 1 for k, v in other.network("J_D").items()}
    ckpt_io.save(tmp_path / "other_jd.pt", dict(other))
    with pytest.raises(CheckpointError, match="the joint run's J_D is not"):
        join(renderer, a.path, tmp_path / "mixed.pt", joint_decoder=tmp_path / "other_jd.pt")


def test_a_renderer_stage_of_another_g_size_joins_and_draws(tmp_path, tiny_dataset, tiny_demos, tiny_decoder,
                                                            tiny_joint):
    """model.g_ngf / g_blocks size G alone (F keeps ngf / n_blocks): a fresh G of another size joins the joint run,
    and the route's model draws with it; starting G from the joint run's own G needs its size, so it is refused."""
    base = {"model": {"joint_decoder": str(tiny_decoder), "generator_condition": "sketch"}, "loss": LABELS_ONLY,
            "optim": {"steps": 2, "decay_steps": 1}}
    alone = train_reader(tiny_train_config(tiny_dataset, tiny_demos, "joint", **base), tmp_path / "alone",
                         progress=False)
    sized = {**base["model"], "g_ngf": 8, "g_blocks": 2}
    renderer = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint",
                                         model={**sized, "renderer": True, "renderer_init": "fresh"},
                                         loss={**LABELS_ONLY, "robot_pair_batch": 2}, optim=base["optim"]),
                       tmp_path / "renderer").run()
    joined = ckpt_io.Checkpoint.read(join(renderer, alone, tmp_path / "model.pt"))
    g, f = joined.network("G"), joined.network("F")
    assert sum(v.numel() for v in g.values()) > 2 * sum(v.numel() for v in f.values())  # G of its own size
    frame = next(open_sequences(tiny_demos, split="test")[0].frames())
    out = Translator.load(tmp_path / "model.pt", device="cpu").infer([frame], images=True)
    assert out["G"].shape[0] == 1 and torch.isfinite(torch.as_tensor(out["G"], dtype=torch.float32)).all()
    g_of_the_joint_run = tiny_train_config(tiny_dataset, tiny_demos, "joint",
                                           model={**sized, "renderer_of": str(tiny_joint)},
                                           loss={**LABELS_ONLY, "robot_pair_batch": 2}, optim=base["optim"])
    with pytest.raises(CheckpointError, match=r"G's size must be its own.*model.g_ngf \(this run 8, the joint run 0\)"):
        Trainer(g_of_the_joint_run, tmp_path / "from_its_g")
    with pytest.raises(ValueError, match="model.g_blocks sizes joint mode's G"):
        tiny_train_config(tiny_dataset, mode="cyclegan", model={"g_blocks": 2})
