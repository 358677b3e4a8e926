"""Training end to end on tiny rendered data: every mode steps, resumes exactly, and fails clearly."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from h2r.translation import checkpoint as ckpt_io
from h2r.translation.trainer import Trainer

from h2r import checkpoints as envelope
from tests.conftest import tiny_train_config


def joint_config(robot, human, decoder, **sections):
    return tiny_train_config(robot, human, "joint", model={"joint_decoder": str(decoder)}, **sections)


def run_recording(trainer: Trainer, until=None) -> dict[int, dict[str, float]]:
    seen = {}
    trainer.run(until=until, on_step=lambda step, losses: seen.__setitem__(step, losses))
    return seen


@pytest.mark.parametrize("mode", ["cyclegan", "joint_decoder", "joint"])
def test_every_mode_trains_and_writes_its_outputs(mode, tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    extra = {"model": {"joint_decoder": str(tiny_decoder)}} if mode == "joint" else {}
    cfg = tiny_train_config(tiny_dataset, tiny_demos, mode, log={"tensorboard": True}, **extra)
    seen = run_recording(trainer := Trainer(cfg, tmp_path / "run"))
    trainer.close()
    assert sorted(seen) == list(range(1, 7))
    expected = {"cyclegan": {"G_gan", "cycle_human", "cycle_robot", "idt_robot", "D_X", "D_Y"},
                "joint_decoder": {"l2"},
                "joint": {"G_gan", "cycle_human", "diff", "real", "seq", "plain_real", "D_Y"}}[mode]
    assert expected <= set(seen[6])
    ckpt = ckpt_io.load(tmp_path / "run" / "checkpoints" / "final.pt")
    assert ckpt["step"] == 6 and ckpt["mode"] == mode
    assert ckpt["joints"]["names"][0] == "shoulder_pan_joint" and len(ckpt["joints"]["lower"]) == 6
    assert ckpt["joint_bank"].shape == (40, 6)
    for name in ("loss_curves.png", "samples/latest.png", "metrics.jsonl", "config.yaml"):
        assert (tmp_path / "run" / name).is_file(), name
    assert list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))


def test_resume_continues_exactly(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    cfg = joint_config(tiny_dataset, tiny_demos, tiny_decoder, optim={"steps": 8, "decay_steps": 4})
    straight = run_recording(Trainer(cfg, tmp_path / "a"))
    first = Trainer(cfg, tmp_path / "b")
    path = first.run(until=4)
    assert path == envelope.step_path(tmp_path / "b" / "checkpoints", 4)
    del first
    resumed = run_recording(Trainer(cfg, tmp_path / "b", resume=path))
    assert sorted(resumed) == [5, 6, 7, 8]
    for step in resumed:
        for k, v in straight[step].items():
            assert resumed[step][k] == pytest.approx(v, abs=1e-6), (step, k)
    a = ckpt_io.load(tmp_path / "a" / "checkpoints" / "final.pt")["networks"]
    b = ckpt_io.load(tmp_path / "b" / "checkpoints" / "final.pt")["networks"]
    for net in a:
        for k in a[net]:
            assert torch.allclose(a[net][k], b[net][k], atol=1e-6), (net, k)


def test_gradients_flow_where_documented(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """L_JE reaches J_E only; L_diff reaches G and J_E; the pre-trained J_D stays frozen."""
    def one_step(**loss):
        plain = {"lambda_identity": 0.0, "real_tolerance": 0.0, "seq_tolerance": 0.0}  # no hinges: every loss bites
        t = Trainer(joint_config(tiny_dataset, tiny_demos, tiny_decoder, loss={**plain, **loss}),
                    tmp_path / str(sorted(loss.items())))
        before = {k: {n: p.detach().clone() for n, p in v.named_parameters()} for k, v in t.model.nets.items()}
        t.run(until=1)
        return before, {k: dict(v.named_parameters()) for k, v in t.model.nets.items()}

    def changed(pair, net):
        before, after = pair
        return any(not torch.equal(before[net][n], after[net][n]) for n in before[net])

    base = one_step()
    assert changed(base, "J_E") and changed(base, "G") and not changed(base, "J_D")
    no_je = one_step(lambda_real=0.0, lambda_seq=0.0)
    no_diff = one_step(lambda_diff=0.0)
    for n in base[1]["G"]:  # L_JE does not touch G: G's step is the same with or without it
        assert torch.equal(base[1]["G"][n], no_je[1]["G"][n])
    assert any(not torch.equal(base[1]["G"][n], no_diff[1]["G"][n]) for n in base[1]["G"])  # L_diff does
    assert any(not torch.equal(base[1]["J_E"][n], no_je[1]["J_E"][n]) for n in base[1]["J_E"])


def test_bf16_and_channels_last_train_with_fp32_weights(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    cfg = joint_config(tiny_dataset, tiny_demos, tiny_decoder, runtime={"bf16": True, "channels_last": True},
                       optim={"steps": 2, "decay_steps": 1})
    t = Trainer(cfg, tmp_path / "bf16")
    seen = run_recording(t)
    assert all(v == v and abs(v) < 1e4 for losses in seen.values() for v in losses.values())
    assert all(p.dtype == torch.float32 for p in t.model.nets.parameters())


def test_batches_are_a_function_of_seed_rank_and_step(tiny_dataset, tiny_demos):
    from h2r.translation.train_data import TrainingData

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "cyclegan")
    a, b, other_rank = TrainingData(cfg), TrainingData(cfg), TrainingData(cfg, rank=1)
    assert torch.equal(a.batch(5)["human"], b.batch(5)["human"])
    assert not torch.equal(a.batch(5)["human"], a.batch(6)["human"])
    assert not torch.equal(a.batch(5)["robot"], other_rank.batch(5)["robot"])
    # Test-split demos never reach training.
    assert {s.name for s in a.human}.isdisjoint(set(a.robot.manifest.get("splits", {}).get("test", [])))


def test_joint_decoder_holds_out_whole_episodes(tiny_dataset):
    from h2r.translation.train_data import TrainingData

    data = TrainingData(tiny_train_config(tiny_dataset, mode="joint_decoder"))
    episode = data.robot.labels["episode"]
    assert len(data.robot_val) and len(data.robot_train)
    assert set(episode[data.robot_val]).isdisjoint(set(episode[data.robot_train]))
    assert len(data.robot_val) + len(data.robot_train) == len(data.robot)


def test_robot_frames_load_masks_only_when_asked(tiny_dataset):
    from h2r.datasets.robot_frames import RobotFrames

    assert not RobotFrames(tiny_dataset, load_masks=False).load_masks
    with pytest.raises(ValueError, match="masks were not loaded"):
        RobotFrames(tiny_dataset, load_masks=False).mask(0)


def test_robot_label_person_lays_the_persons_body_and_an_arm_into_the_labelled_frames(tiny_dataset, tiny_demos,
                                                                                       tiny_decoder):
    """loss.robot_label_person: that share of J_E's labelled robot silhouettes shows the person's static body (from
    the unlabelled human videos) with an arm drawn to the robot's TCP; the same step draws the same batch; 0 leaves
    the batch as it was; a share outside [0, 1] or a J_E that reads frames is refused."""
    from h2r.translation.train_data import DataError, TrainingData

    def data(**loss) -> TrainingData:
        cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={
            "joint_decoder": str(tiny_decoder), "encoder_input": "silhouette"},
            loss={"lambda_robot_label": 1.0, "robot_label_batch": 8, "robot_label_augment": 0, **loss})
        return TrainingData(cfg)

    plain = data().batch(5)["label_robot"]
    assert torch.equal(data(robot_label_person=0.0).batch(5)["label_robot"], plain)
    person = data(robot_label_person=1.0)
    body = person.person.bodies[0]
    assert body.any()
    drawn = person.batch(5)["label_robot"]
    assert torch.equal(person.batch(5)["label_robot"], drawn) and not torch.equal(drawn, plain)
    # The body is where the person stood in every frame: white there in the labelled frames (at the crop's size),
    # but for the cut-outs; the robot's own silhouettes cover much less of it.
    import cv2
    import numpy as np

    h, w = person.robot.size  # the body laid into a robot frame, at its size
    full = np.repeat(cv2.resize(body.astype(np.uint8) * 255, (w, h), interpolation=cv2.INTER_NEAREST)[..., None], 3, -1)
    seen = person.preprocess(full)[0] > 0
    on_body = lambda x: (x[:, 0][:, seen] > 0).float().mean().item()  # noqa: E731
    assert on_body(drawn) > 0.85 and on_body(plain) < 0.5
    # A leant trunk: the same frames drawn otherwise, the body's legs still in them.
    lean = data(robot_label_person=1.0, robot_label_person_trunk="lean")
    assert lean.person.lean and not person.person.lean
    leant = lean.batch(5)["label_robot"]
    assert not torch.equal(leant, drawn) and on_body(leant) > on_body(plain)
    # The trunk turned as well, to bring the reaching shoulder forward: other frames again.
    twist = data(robot_label_person=1.0, robot_label_person_trunk="lean", robot_label_person_twist=30)
    assert twist.person.twist_max == pytest.approx(np.radians(30)) and lean.person.twist_max == 0
    assert not torch.equal(twist.batch(5)["label_robot"], leant)
    for bad, match in (({"robot_label_person": 1.5}, "in \\[0, 1\\]"),
                       ({"robot_label_person_twist": 120}, "in \\[0, 90\\]"),
                       ({"robot_label_person": 0.5, "lambda_robot_label": 0.0}, "need")):
        with pytest.raises(DataError, match=match):
            data(**bad)
    from h2r.typed_config import ConfigError

    with pytest.raises(ConfigError, match="robot_label_person_trunk: expected one of \\['upright', 'lean'\\]"):
        data(robot_label_person=0.5, robot_label_person_trunk="bent")
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder)},
                            loss={"lambda_robot_label": 1.0, "robot_label_person": 0.5})
    with pytest.raises(DataError, match="encoder_input: silhouette"):
        TrainingData(cfg)


def test_silhouette_encoder_trains_on_robot_labels_and_converts_the_same(tmp_path, tiny_dataset, tiny_demos,
                                                                         tiny_decoder):
    """model.encoder_input: silhouette with loss.lambda_robot_label: J_E reads silhouettes against the empty scene
    and learns the robot frames' joints (J_E only: G and F take the same step as without the label); the checkpoint
    carries the empty scene, and conversion feeds J_E the silhouettes training fed it."""
    import numpy as np
    from h2r.conversion.inference import Translator
    from h2r.datasets.transforms import Silhouette
    from h2r.translation.train_data import TrainingData

    def one_step(name, **loss):
        cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", loss=loss, model={
            "joint_decoder": str(tiny_decoder), "encoder_input": "silhouette"})
        t = Trainer(cfg, tmp_path / name)
        seen = run_recording(t, until=1)
        params = {k: {n: p.detach().clone() for n, p in v.named_parameters()} for k, v in t.model.nets.items()}
        return t, seen[1], params

    _, base_losses, base = one_step("base")
    trainer, losses, after = one_step("label", lambda_robot_label=1.0, robot_label_batch=3)
    assert "robot_label" in losses and "robot_label" not in base_losses and losses["robot_label"] > 0
    for net in ("G", "F"):
        for n in base[net]:
            assert torch.equal(base[net][n], after[net][n]), (net, n)
    assert any(not torch.equal(base["J_E"][n], after["J_E"][n]) for n in base["J_E"])

    data: TrainingData = trainer.data
    batch = data.batch(3)
    assert batch["label_robot"].shape == (3, 3, 32, 32) and batch["label_joints"].shape == (3, 6)
    assert set(torch.unique(batch["human_enc"]).tolist()) - {-1.0, 1.0}  # area-resized silhouettes: grey edges
    assert batch["human_enc"].shape == batch["human"].shape
    assert (batch["human_enc"] > 0).any()  # the person stands out of the empty scene

    path = trainer.run()
    model = Translator.load(path, device="cpu", bf16=False)
    assert model.silhouette is not None and model.silhouette.background.shape == data.silhouette.background.shape
    frames = [data.human[0].frame(t) for t in range(3)]
    x = torch.stack([data.preprocess(Silhouette(data.silhouette.background)(f)) for f in frames])
    with torch.inference_mode():
        direct = model.nets["J_E"](x, fp32_head=True).numpy()
    np.testing.assert_allclose(model.infer(frames, images=False)["joints"], direct, atol=1e-5)
    from h2r.datasets.transforms import to_uint8

    assert np.array_equal(model.infer(frames)["J_E_input"], to_uint8(x))  # the silhouettes J_E read, as pictures
    with pytest.raises(ValueError, match="empty scene"):  # a frame of another camera's shape is refused, clearly
        model.infer([np.zeros((40, 90, 3), np.uint8)], images=False)
    # convert.py --background: the user's own empty scene replaces the stored render.
    import cv2

    cv2.imwrite(str(tmp_path / "same.png"), data.silhouette.background[:, :, ::-1])
    model.use_background(tmp_path / "same.png")
    same = model.infer(frames, images=False)
    np.testing.assert_allclose(same["joints"], direct, atol=1e-5)
    cv2.imwrite(str(tmp_path / "other.png"), np.zeros_like(data.silhouette.background))
    model.use_background(tmp_path / "other.png")
    other = model.infer(frames, images=False)
    assert not np.allclose(other["joints"], direct, atol=1e-5)
    # A wrong empty scene makes most of the crop foreground: conversion flags those frames `scene_mismatch`.
    assert (same["foreground"] < 0.5).all() and (other["foreground"] > 0.5).all()
    import json

    import convert

    for name, extra, flagged in (("right", [], False), ("wrong", ["--background", tmp_path / "other.png"], True)):
        argv = ["--checkpoint", path, "--input", tiny_demos, "--out", tmp_path / name, "--videos=false", "--quiet",
                *extra]
        assert convert.main([str(a) for a in argv]) == 0
        meta = json.loads(next((tmp_path / name).glob("*/trajectory.json")).read_text())
        n = len(meta["raw_joints_norm"])
        assert meta["flag_counts"].get("scene_mismatch", 0) == (n if flagged else 0), name
    # --background median: each input's empty scene is the median of its own frames, written beside the trajectory.
    from h2r.datasets.images import read_image
    from h2r.datasets.transforms import MEDIAN_MIN_FRAMES, median_background

    seq = data.human[0]
    clip = [seq.frame(t % len(seq)) for t in range(MEDIAN_MIN_FRAMES + 5)]
    folder = tmp_path / "clip"
    folder.mkdir()
    for t, f in enumerate(clip):
        cv2.imwrite(str(folder / f"{t:03d}.png"), f[:, :, ::-1])
    argv = ["--checkpoint", path, "--input", folder, "--out", tmp_path / "median", "--quiet", "--background",
            "median", "--precision", "fp32"]  # as `model` computes
    assert convert.main([str(a) for a in argv]) == 0
    from h2r.datasets.video import read_video  # the side-by-side video shows what J_E read: one panel more

    sbs = next(iter(read_video(tmp_path / "median/clip/side_by_side.mp4")))
    h, w = clip[0].shape[:2]
    width = round(w * 256 / h) + 4 * 256
    assert sbs.shape[:2] == (256, width + width % 2)
    empty = median_background(iter(clip), len(clip))
    assert np.array_equal(read_image(tmp_path / "median/clip/background.png"), empty)
    meta = json.loads((tmp_path / "median/clip/trajectory.json").read_text())
    assert "median of its frames" in meta["empty_scene"]
    model.use_background(empty)
    np.testing.assert_allclose(meta["raw_joints_norm"], model.infer(clip, images=False)["joints"], atol=1e-5)
    # Too few frames to estimate a scene from: refused before anything is written.
    argv[argv.index(folder)] = folder_short = tmp_path / "short"
    folder_short.mkdir()
    for t in range(3):
        cv2.imwrite(str(folder_short / f"{t:03d}.png"), clip[t][:, :, ::-1])
    argv[argv.index(tmp_path / "median")] = tmp_path / "median_short"
    assert convert.main([str(a) for a in argv]) == 2
    assert not (tmp_path / "median_short").exists()


def test_diff_into_generator_leaves_j_e_to_its_own_losses(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """loss.diff_into: generator: L_diff pulls G(x) towards J(x) and does not reach J_E (J as the teacher)."""
    def one_step(name, **loss):
        cfg = joint_config(tiny_dataset, tiny_demos, tiny_decoder, loss={"lambda_real": 0.0, "lambda_seq": 0.0,
                                                                         **loss})
        t = Trainer(cfg, tmp_path / name)
        before = {k: {n: p.detach().clone() for n, p in v.named_parameters()} for k, v in t.model.nets.items()}
        seen = run_recording(t, until=1)
        after = {k: {n: p.detach().clone() for n, p in v.named_parameters()} for k, v in t.model.nets.items()}
        return seen[1], before, after

    losses, before, after = one_step("generator", diff_into="generator")
    assert losses["diff"] > 0
    assert all(torch.equal(before["J_E"][n], after["J_E"][n]) for n in before["J_E"])  # no gradient reached J_E
    _, before, after = one_step("both", diff_into="both")
    assert any(not torch.equal(before["J_E"][n], after["J_E"][n]) for n in before["J_E"])


def test_grounded_generator_reads_j_and_draws_over_the_empty_scene(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """model.generator_condition: joints and model.generator_composite: G reads J(x) beside x, its output is the
    robot scene wherever it draws no coverage, the scene is kept in G's weights, and conversion loads and runs it."""
    from h2r.conversion.inference import Translator
    from h2r.datasets.transforms import to_uint8
    from h2r.translation.generator import GroundedGenerator

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint",
                            model={"joint_decoder": str(tiny_decoder), "generator_condition": "joints",
                                   "generator_composite": True},
                            loss={"lambda_real": 0.0, "lambda_seq": 0.0, "diff_arm_weight": 10.0})
    t = Trainer(cfg, tmp_path / "run")
    G = t.model.nets["G"]
    assert isinstance(G, GroundedGenerator) and G.net.model[1].in_channels == 6
    scene = t.data.robot_background
    assert torch.equal(G.background[0], scene) and scene.std() > 0  # the rendered empty scene, not zeros
    x, c = torch.rand(2, 3, 32, 32) * 2 - 1, torch.rand(2, 3, 32, 32) * 2 - 1
    with pytest.raises(ValueError, match="condition"):
        G(x)
    with torch.no_grad():  # no coverage anywhere: the output is the empty scene, whatever x and J(x) are
        last = G.net.model[-2]
        last.weight[3].zero_()
        last.bias[3].fill_(-50.0)
        assert torch.allclose(G(x, c), scene.expand(2, -1, -1, -1), atol=1e-6)
    seen = run_recording(t)
    assert all(s["diff"] > 0 for s in seen.values())
    tr = Translator.load(t.run())
    assert tr.conditioned and torch.equal(tr.nets["G"].background[0], scene)
    frames = [to_uint8(torch.rand(3, 32, 32) * 2 - 1)] * 2
    out = tr.infer(frames, joints=False)
    assert out["G"].shape == (2, 32, 32, 3) and "joints" not in out


def test_robot_pair_draws_a_robot_frame_from_its_own_sketch(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """loss.lambda_robot_pair: G reads the batch's human frame with the robot frame's own sketch, and its output is
    scored against that robot frame, weighted where the arm is; it trains G and not J_E."""
    from h2r.translation import losses as L

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint",
                            model={"joint_decoder": str(tiny_decoder), "generator_condition": "sketch",
                                   "generator_composite": True},
                            loss={"lambda_real": 0.0, "lambda_seq": 0.0, "lambda_diff": 0.0, "lambda_cycle": 0.0,
                                  "lambda_identity": 0.0, "diff_arm_weight": 4.0, "lambda_robot_pair": 3.0})
    t = Trainer(cfg, tmp_path / "run")
    m, batch = t.model, t.data.batch(0)
    x, y = m.prepare_images(batch["human"]), m.prepare_images(batch["robot"])
    with torch.no_grad():
        out = m._before_translation(batch)
        terms = m._generator_terms(batch, x, y, {**out, **m._translate(batch, x, y)})
        drawn = m.nets["G"](x, batch["joints"])
        expected = 3.0 * L.arm_weighted_l1(drawn, y, m.background, 4.0)
    assert float(terms["robot_pair"]) == pytest.approx(float(expected), rel=1e-5) and float(expected) > 0
    plain = float(L.reconstruction_loss(drawn, y))
    assert float(L.arm_weighted_l1(drawn, y, m.background, 0.0)) == pytest.approx(plain)
    encoder = {k: v.clone() for k, v in m.nets["J_E"].state_dict().items()}
    generator = {k: v.clone() for k, v in m.nets["G"].state_dict().items()}
    seen = run_recording(t, until=1)
    assert seen[1]["robot_pair"] > 0
    assert all(torch.equal(encoder[k], v) for k, v in m.nets["J_E"].state_dict().items())  # no robot label: J_E idle
    assert any(not torch.equal(generator[k], v) for k, v in m.nets["G"].state_dict().items())
    with pytest.raises(ValueError, match="generator_condition"):
        tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder)},
                          loss={"lambda_robot_pair": 1.0})
    # robot_pair_batch more robot frames: drawn after the rest of the batch, which stays as it was
    more = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint",
                                     model={"joint_decoder": str(tiny_decoder), "generator_condition": "sketch"},
                                     loss={"lambda_real": 0.0, "lambda_seq": 0.0, "lambda_robot_pair": 1.0,
                                           "robot_pair_batch": 3}), tmp_path / "more")
    b = more.data.batch(0)
    assert b["pair_robot"].shape == (3, 3, 32, 32) and b["pair_joints"].shape == (3, 6)
    assert all(torch.equal(b[k], batch[k]) for k in batch)
    assert run_recording(more, until=1)[1]["robot_pair"] > 0


def test_the_renderer_stage_trains_g_alone_from_a_joint_run_and_keeps_its_trajectory(tmp_path, tiny_dataset,
                                                                                    tiny_demos, tiny_decoder):
    """model.renderer_of: a finished joint run's networks, then G alone on robot pairs; J_E, J_D, F and the
    discriminators stay the joint run's, and the checkpoint converts like any joint one. A joint run of another model,
    or a checkpoint of another kind, is refused by name."""
    from h2r.conversion.inference import Translator

    model = {"joint_decoder": str(tiny_decoder), "generator_condition": "sketch", "generator_composite": True}
    losses = {"lambda_real": 0.0, "lambda_seq": 0.0, "diff_arm_weight": 4.0}
    joint = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model=model, loss=losses,
                                      optim={"steps": 2, "decay_steps": 0}), tmp_path / "joint").run()
    theirs = ckpt_io.load(joint)["networks"]
    stage = {"model": {**model, "renderer_of": str(joint)}, "loss": {**losses, "robot_pair_batch": 3},
             "optim": {"steps": 2, "decay_steps": 0}}
    t = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", **stage), tmp_path / "renderer")
    assert all(torch.equal(theirs["G"][k], v) for k, v in t.model.nets["G"].state_dict().items())
    assert "label_robot" not in t.data.batch(0) and t.data.batch(0)["pair_robot"].shape[0] == 3
    seen = run_recording(t)
    assert set(seen[1]) == {"robot_pair"} and seen[1]["robot_pair"] > 0
    assert set(t.model.learning_rates()) == {"G"}
    out = ckpt_io.load(t.ckpt_dir / "final.pt")
    assert out["mode"] == "joint" and out["config"]["model"]["renderer_of"] == str(joint)
    for name, net in out["networks"].items():
        same = all(torch.equal(theirs[name][k], v) for k, v in net.items())
        assert same == (name != "G"), name
    frames = [t.data.human[0].frame(i) for i in range(2)]
    a = Translator.load(joint, device="cpu").infer(frames)
    b = Translator.load(t.ckpt_dir / "final.pt", device="cpu").infer(frames)
    assert np.array_equal(a["joints"], b["joints"]) and not np.array_equal(a["G"], b["G"])  # the joint run's
    # loss.renderer_gan: D_Y judges the drawings and learns beside G (pix2pix's recipe)
    gan = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", **{
        **stage, "loss": {**stage["loss"], "renderer_gan": 0.5}}), tmp_path / "gan")
    seen = run_recording(gan, until=1)
    assert set(seen[1]) == {"robot_pair", "renderer_gan", "D_Y"} and set(gan.model.learning_rates()) == {"G", "D"}
    assert not all(torch.equal(theirs["D_Y"][k], v) for k, v in gan.model.nets["D_Y"].state_dict().items())
    assert all(torch.equal(theirs["D_X"][k], v) for k, v in gan.model.nets["D_X"].state_dict().items())
    with pytest.raises(ValueError, match="renderer_gan"):
        joint_config(tiny_dataset, tiny_demos, tiny_decoder, loss={"renderer_gan": 0.5})
    fresh = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", **{
        **stage, "model": {**stage["model"], "renderer_init": "fresh"}}), tmp_path / "fresh")
    assert not all(torch.equal(theirs["G"][k], v) for k, v in fresh.model.nets["G"].state_dict().items())
    assert all(torch.equal(theirs["J_E"][k], v) for k, v in fresh.model.nets["J_E"].state_dict().items())
    with pytest.raises(envelope.CheckpointError, match=r"model.ngf \(this run 8, the joint run 4\)"):
        Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", **{
            **stage, "model": {**stage["model"], "ngf": 8}}), tmp_path / "other")
    with pytest.raises(envelope.CheckpointError, match="found a 'joint_decoder' one"):
        Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", **{
            **stage, "model": {**stage["model"], "renderer_of": str(tiny_decoder)}}), tmp_path / "decoder")
    with pytest.raises(envelope.CheckpointError, match="found a renderer stage one"):
        Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", **{
            **stage, "model": {**stage["model"], "renderer_of": str(t.ckpt_dir / "final.pt")}}), tmp_path / "again")
    with pytest.raises(ValueError, match="robot_pair_batch of 1 or more"):
        tiny_train_config(tiny_dataset, tiny_demos, "joint", **{**stage, "loss": losses})


def test_the_renderer_stage_trained_alone_then_joined_is_the_stage_started_from_the_joint_run(
        tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """model.renderer without renderer_of: G trained alone (nothing of the joint run read, so it can run beside it),
    then `python -m translation join` puts it into the finished joint run: network for network the checkpoint the
    stage writes when it starts from the joint run. The stage alone is refused by conversion and by join unfinished;
    join refuses a joint run of another model, and a stage that is not alone."""
    import subprocess
    import sys
    from pathlib import Path

    from h2r.conversion.inference import Translator
    from h2r.translation.renderer_stage import join

    model = {"joint_decoder": str(tiny_decoder), "generator_condition": "sketch", "generator_composite": True}
    losses = {"lambda_real": 0.0, "lambda_seq": 0.0, "diff_arm_weight": 4.0, "robot_pair_batch": 3}
    optim = {"steps": 2, "decay_steps": 0}
    joint = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model=model, loss=losses, optim=optim),
                    tmp_path / "joint").run()
    stage = {**model, "renderer_init": "fresh"}
    started = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model={**stage, "renderer_of": str(joint)},
                                        loss=losses, optim=optim), tmp_path / "started").run()
    alone_t = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model={
        **stage, "renderer": True, "joint_decoder": str(tmp_path / "never_read.pt")}, loss=losses, optim=optim),
        tmp_path / "alone")
    assert alone_t._monitored is None and set(alone_t.model.visuals(alone_t._preview)) == {"G(x, sketch(y))", "y"}
    alone = alone_t.run()
    with pytest.raises(envelope.CheckpointError, match="python -m translation join"):
        Translator.load(alone, device="cpu")
    joined = join(alone, joint, tmp_path / "model.pt")
    a, b = ckpt_io.load(started), ckpt_io.load(joined)
    assert b["config"]["model"]["renderer_of"] == str(joint)
    assert {**a["config"]["model"], "joint_decoder": ""} == {**b["config"]["model"], "joint_decoder": ""}
    for name, net in a["networks"].items():
        assert all(torch.equal(v, b["networks"][name][k]) for k, v in net.items()), name
    frames = [alone_t.data.human[0].frame(i) for i in range(2)]
    ours = Translator.load(joined, device="cpu").infer(frames)
    assert np.array_equal(ours["joints"], Translator.load(joint, device="cpu").infer(frames)["joints"])
    # refusals, each naming its file
    unfinished = ckpt_io.load(alone)
    unfinished["step"] = 1  # as a step checkpoint of the stage records itself
    ckpt_io.save(tmp_path / "half.pt", unfinished)
    with pytest.raises(envelope.CheckpointError, match="at step 1 of 2"):
        join(tmp_path / "half.pt", joint, tmp_path / "x.pt")
    with pytest.raises(envelope.CheckpointError, match="started from its joint run"):
        join(started, joint, tmp_path / "x.pt")
    other = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model={**model, "ngf": 8}, loss=losses,
                                      optim=optim), tmp_path / "other").run()
    with pytest.raises(envelope.CheckpointError, match=r"model.ngf \(this run 4, the joint run 8\)"):
        join(alone, other, tmp_path / "x.pt")
    assert not (tmp_path / "x.pt").exists()
    r = subprocess.run([sys.executable, "-m", "translation", "join", "--renderer", str(joint), "--joint-run",
                        str(joint), "--out", str(tmp_path / "y.pt")], capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parents[2])
    assert r.returncode == 2 and f"{joint}: join takes a renderer stage trained alone" in r.stderr
    # G alone must read nothing of the joint run: a fresh G drawing from the arm sketch
    for bad in ({"renderer_init": "joint_run"}, {"generator_condition": "joints"}):
        with pytest.raises(ValueError, match="trains G alone, before its joint run exists"):
            tiny_train_config(tiny_dataset, tiny_demos, "joint", model={**stage, "renderer": True, **bad},
                              loss=losses, optim=optim)


def test_grounded_generator_options_are_joint_mode_only(tiny_dataset):
    with pytest.raises(ValueError, match="levers of joint mode"):
        tiny_train_config(tiny_dataset, mode="cyclegan", model={"generator_composite": True})
    with pytest.raises(ValueError, match="diff_arm_weight"):
        tiny_train_config(tiny_dataset, mode="cyclegan", loss={"diff_arm_weight": -1.0})
    with pytest.raises(ValueError, match="decoder_arm_weight"):
        tiny_train_config(tiny_dataset, mode="cyclegan", loss={"decoder_arm_weight": 5.0})


def test_decoder_arm_weight_weighs_j_ds_pretraining_where_the_arm_is(tmp_path, tiny_dataset):
    """loss.decoder_arm_weight: J_D's Eq. 5 weighted against the robot scene; the held-out L2 stays the plain one."""
    plain = Trainer(tiny_train_config(tiny_dataset, mode="joint_decoder"), tmp_path / "plain")
    weighted = Trainer(tiny_train_config(tiny_dataset, mode="joint_decoder", loss={"decoder_arm_weight": 10.0}),
                       tmp_path / "weighted")
    assert plain.model.background is None
    assert torch.equal(weighted.model.background[0], weighted.data.robot_background)
    a, b = run_recording(plain, until=1)[1], run_recording(weighted, until=1)[1]
    assert b["l2"] > a["l2"] > 0  # the same first batch and weights: the arm's pixels count 11 times


def test_arm_sketch_lies_on_the_robot_and_conditions_g(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """model.generator_condition: sketch: the kinematic skeleton drawn at a robot frame's own joints lies on that
    frame's robot (its render mask), G reads it, and a converted checkpoint draws the same sketch."""
    import numpy as np
    from h2r.conversion.inference import Translator
    from h2r.datasets.robot_frames import RobotFrames
    from h2r.datasets.transforms import to_uint8

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint",
                            model={"joint_decoder": str(tiny_decoder), "generator_condition": "sketch"},
                            loss={"lambda_real": 0.0, "lambda_seq": 0.0})
    t = Trainer(cfg, tmp_path / "run")
    sketch = t.model.nets["G"].sketch
    frames = RobotFrames(tiny_dataset, load_masks=True)
    idx = list(range(0, len(frames), max(1, len(frames) // 8)))
    z = torch.as_tensor(np.stack([frames.labels["joints_norm"][i] for i in idx]), dtype=torch.float32)
    drawn = sketch(z)
    lit = (drawn > -0.5).any(1).numpy()  # [N, S, S]
    masks = np.stack([t.data.preprocess(np.repeat(frames.mask(i)[..., None] * 255, 3, -1).astype(np.uint8))[0]
                      > -1 for i in idx])
    grown = torch.nn.functional.max_pool2d(torch.as_tensor(masks, dtype=torch.float32)[:, None], 3, 1, 1)[:, 0] > 0
    assert lit.sum() > 0 and (lit & grown.numpy()).sum() / lit.sum() > 0.8  # the sketch is where the robot is
    assert not torch.equal(sketch(z[:1]), sketch(z[1:2]))  # other joints, another sketch
    run_recording(t)
    tr = Translator.load(t.run())
    assert tr.conditioned and torch.equal(tr.nets["G"].sketch(z), drawn)
    out = tr.infer([to_uint8(torch.rand(3, 32, 32) * 2 - 1)] * 2)
    assert out["G"].shape == (2, 32, 32, 3)
