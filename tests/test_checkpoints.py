"""Checkpoint kinds: each its own tag and reader; one kind's file is refused by another's reader, naming both;
files written before the kinds had their own tags still load."""

import pytest
import torch
from h2r.checkpoints import CheckpointError

from h2r import checkpoints as envelope


def payload(mode: str) -> dict:
    return {"mode": mode, "step": 1, "config": {}, "networks": {"n": {"w": torch.zeros(2)}}}


@pytest.mark.parametrize("kind", list(envelope.KINDS))
def test_each_kind_reads_its_own_and_refuses_the_others(tmp_path, kind):
    path = envelope.save(tmp_path / "own.pt", payload("x"), kind)
    assert envelope.load(path, kind)["kind"] == kind
    writer = envelope.KINDS[kind][0]
    for other in envelope.KINDS:
        if other != kind:
            with pytest.raises(CheckpointError, match=f"expected a {writer} checkpoint \\(kind '{kind}'\\), found "
                                                      f"kind '{other}'"):
                envelope.load(envelope.save(tmp_path / f"{other}.pt", payload("x"), other), kind)


def test_files_from_before_the_tags_load_by_their_mode(tmp_path):
    old_judge = envelope.save(tmp_path / "judge.pt", payload("judge"), envelope.TRANSLATION)
    assert envelope.load(old_judge, envelope.JUDGE)["mode"] == "judge"
    old_joint = envelope.save(tmp_path / "joint.pt", payload("joint"), envelope.TRANSLATION)
    with pytest.raises(CheckpointError, match="\\(mode 'joint'\\)"):
        envelope.load(old_joint, envelope.JUDGE)
    with pytest.raises(ValueError, match="kind must be one of"):
        envelope.save(tmp_path / "x.pt", payload("x"), "h2r_other")


def test_a_checkpoint_with_retired_keys_at_their_defaults_still_converts(tmp_path, tiny_joint):
    """Checkpoints written before the unused options were removed record them at their defaults: they load as they
    did. One that used such an option is refused, naming it."""
    from h2r.conversion.inference import Translator
    from h2r.translation import checkpoint as ckpt_io

    old = ckpt_io.load(tiny_joint)
    old["config"]["model"]["encoder_members"] = 1
    old["config"]["loss"].update(lambda_label=0.0, robot_label_mask=False, robot_label_person_moving=0.0)
    assert Translator.load(ckpt_io.save(tmp_path / "old.pt", old), device="cpu").has_joints
    old["config"]["model"]["encoder_members"] = 3
    with pytest.raises(ValueError, match="model.encoder_members is 3, an option this version no longer has"):
        Translator.load(ckpt_io.save(tmp_path / "used.pt", old), device="cpu")
