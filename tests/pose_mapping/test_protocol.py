"""The CycleAutoencoder protocol: paired data, splits, batched training that learns, tables, bad input."""

import json

import numpy as np
import pytest
from h2r.datasets.format import DatasetFormatError
from h2r.pose_mapping.pairs import PairedPoses, human_features, load_pairs, robot_angles, robot_features, save_pairs
from h2r.pose_mapping.protocol import ProtocolError, TrainSettings, convergence_epoch, splits, train_batched
from h2r.pose_mapping.tables import tables_markdown
from h2r.render.pose_pairs import make_paired_dataset


@pytest.fixture(scope="module")
def pairs():
    return make_paired_dataset(120, seed=1)


def test_built_in_pairs_have_the_papers_representations(pairs):
    assert pairs.human.shape == (120, 18) and pairs.robot.shape == (120, 24)
    vec = pairs.human.reshape(-1, 6, 3)
    assert np.allclose(np.linalg.norm(vec, axis=-1), 1.0)  # unit vectors from the torso
    quat = pairs.robot.reshape(-1, 6, 4)
    assert np.allclose(np.linalg.norm(quat, axis=-1), 1.0)  # unit quaternions
    assert pairs.reach.min() > 0.3 and pairs.reach.max() < 1.0  # metres from the torso to the hand


def test_quaternions_round_trip():
    q = np.random.default_rng(0).uniform(-3.1, 3.1, (50, 6))
    assert np.allclose(robot_angles(robot_features(q)), q)


def test_noise_moves_the_human_side_only():
    clean, noisy = make_paired_dataset(30, seed=2), make_paired_dataset(30, noise=0.1, seed=2)
    assert np.allclose(clean.robot, noisy.robot)
    assert np.abs(clean.human - noisy.human).mean() > 0.02


def test_splits(pairs):
    tr, te = splits(pairs, "accuracy", 0.2, 5, seed=0)
    assert tr.shape == (5, 96) and te.shape == (5, 24)
    for a, b in zip(tr, te, strict=True):
        assert sorted(np.r_[a, b].tolist()) == list(range(120))
    assert not np.array_equal(te[0], te[1])  # repeats get their own split
    tr, te = splits(pairs, "robustness", 0.25, 2, seed=0)
    assert pairs.reach[tr[0]].max() <= pairs.reach[te[0]].min()  # near for training, far for testing


def test_batched_training_learns_and_repeats_are_independent(pairs):
    tr, te = splits(pairs, "accuracy", 0.2, 3, seed=0)
    short = train_batched("cycleae", pairs.human, pairs.robot, tr, te, TrainSettings(epochs=2), seed=0)
    long = train_batched("cycleae", pairs.human, pairs.robot, tr, te, TrainSettings(epochs=60), seed=0)
    assert (long["val_curve"][:, -1] < 0.5 * long["val_curve"][:, 0]).all()
    assert long["rmse_h2r"].mean() < short["rmse_h2r"].mean()
    assert long["rmse_r2h"].shape == (3,) and len(set(np.round(long["rmse_h2r"], 8))) == 3
    direct = train_batched("direct", pairs.human, pairs.robot, tr, te, TrainSettings(epochs=5), seed=0)
    assert "rmse_r2h" not in direct  # Direct maps one way only


def test_convergence_epoch():
    curve = np.array([[10.0, 5.0, 2.0, 1.04, 1.0, 1.0], [3.0, 1.0, 1.0, 1.0, 1.0, 1.0]])
    assert convergence_epoch(curve, 0.05).tolist() == [4, 2]


def test_tables_have_the_papers_layout(pairs):
    from h2r.pose_mapping.protocol import run_protocol
    from h2r.pose_mapping.tables import results_json

    results = run_protocol(pairs, repeats=2, settings=TrainSettings(epochs=2), fractions=(0.1, 0.3),
                           progress=False)
    md = tables_markdown(results, pairs, 2)
    assert "Table I: accuracy" in md and "Table II: robustness" in md
    assert "| CycleAE H→R | CycleAE R→H | ReDa H→R | ReDa R→H | Direct H→R |" in md
    assert md.count("\n| 10 |") == 2 and md.count("\n| 30 |") == 2
    js = json.loads(json.dumps(results_json(results)))
    assert len(js["robustness"]["30"]["direct"]["rmse_h2r"]["per_repeat"]) == 2


def test_own_data_npz_and_csv(tmp_path, pairs):
    save_pairs(tmp_path / "p.npz", pairs)
    back = load_pairs(tmp_path / "p.npz")
    assert np.allclose(back.human, pairs.human) and np.allclose(back.reach, pairs.reach)
    header = [f"human_{i}" for i in range(3)] + [f"robot_{i}" for i in range(2)]
    rows = [",".join(header)] + [",".join(str(v) for v in np.arange(5) + k) for k in range(4)]
    (tmp_path / "p.csv").write_text("\n".join(rows) + "\n")
    csv = load_pairs(tmp_path / "p.csv")
    assert csv.human.shape == (4, 3) and csv.robot.shape == (4, 2)


def test_bad_paired_data(tmp_path):
    np.savez(tmp_path / "rows.npz", human=np.zeros((5, 18)), robot=np.zeros((4, 24)))
    with pytest.raises(DatasetFormatError, match="rows.npz: expected one robot row per human row, found 5 human "
                                                 "rows and 4 robot rows"):
        load_pairs(tmp_path / "rows.npz")
    human = np.zeros((5, 18))
    human[3, 2] = np.nan
    np.savez(tmp_path / "nan.npz", human=human, robot=np.zeros((5, 24)))
    with pytest.raises(DatasetFormatError, match="nan.npz: 1 human rows hold NaN.*row 3"):
        load_pairs(tmp_path / "nan.npz")
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(DatasetFormatError, match="bad.csv: expected columns named human_\\* and robot_\\*"):
        load_pairs(tmp_path / "bad.csv")
    tiny = PairedPoses(np.zeros((3, 2)), np.zeros((3, 2)), np.arange(3.0), "tiny")
    with pytest.raises(ProtocolError, match="leaves 0 for training"):
        splits(tiny, "accuracy", 0.9, 1, seed=0)


def test_cli_writes_tables_and_plots(tmp_path, capsys):
    from evaluate import main

    np.savez(tmp_path / "p.npz", human=np.random.default_rng(0).normal(size=(40, 6)),
             robot=np.random.default_rng(1).normal(size=(40, 8)))
    assert main(["cycleae", "--out", str(tmp_path / "r"), "--repeats", "2", "--epochs", "2", "--data",
                 str(tmp_path / "p.npz"), "--quiet"]) == 0
    for name in ("tables.md", "results.json", "loss_curves.png"):
        assert (tmp_path / "r" / name).stat().st_size > 0
    assert main(["cycleae", "--out", str(tmp_path / "r2"), "--data", str(tmp_path / "missing.npz")]) == 2
    assert "missing.npz: expected a paired-data file" in capsys.readouterr().err


def test_human_features_from_demo_keypoints(tiny_demos):
    from h2r.datasets.human_demos import load_truth

    truth = load_truth(tiny_demos, "demo_00000")
    feats, reach = human_features(truth["keypoints_3d"])
    assert feats.shape == (len(truth["phase"]), 18) and np.isfinite(feats).all() and (reach > 0.2).all()


def test_results_do_not_depend_on_the_number_of_workers(pairs):
    from h2r.pose_mapping.protocol import run_protocol

    kw = dict(repeats=2, settings=TrainSettings(epochs=2), fractions=(0.2,), methods=("cycleae", "direct"),
              progress=False)
    one, two = run_protocol(pairs, workers=1, **kw), run_protocol(pairs, workers=2, **kw)
    for criterion in ("accuracy", "robustness"):
        for method in ("cycleae", "direct"):
            a, b = one[criterion]["20"][method], two[criterion]["20"][method]
            np.testing.assert_allclose(a["val_curve"], b["val_curve"], rtol=1e-5)
            np.testing.assert_allclose(a["rmse_h2r"], b["rmse_h2r"], rtol=1e-5)


def test_cli_saves_a_model_for_the_pose_route(tmp_path, pairs, capsys):
    """`--save-model` writes the CycleAutoencoder the pose route loads (--mapping cycleae --checkpoint)."""
    from h2r.pose.mapping import CycleAEMapping
    from h2r.pose_mapping.pairs import save_pairs
    from h2r.translation.checkpoint import CheckpointError

    from evaluate import main

    save_pairs(tmp_path / "p.npz", pairs)
    assert main(["cycleae", "--out", str(tmp_path / "r"), "--repeats", "1", "--epochs", "2", "--data",
                 str(tmp_path / "p.npz"), "--save-model", str(tmp_path / "cae.pt"), "--workers", "1",
                 "--quiet"]) == 0
    cae = CycleAEMapping.load(tmp_path / "cae.pt")
    assert cae.info["pairs"] == len(pairs) and cae.info["dims"] == [18, 24]
    # Pairs of other sizes make a model the UR10 pose route cannot use: refused when loaded, by name.
    np.savez(tmp_path / "q.npz", human=np.zeros((20, 6)), robot=np.ones((20, 8)))
    assert main(["cycleae", "--out", str(tmp_path / "r2"), "--repeats", "1", "--epochs", "1", "--data",
                 str(tmp_path / "q.npz"), "--save-model", str(tmp_path / "other.pt"), "--workers", "1",
                 "--quiet"]) == 0
    with pytest.raises(CheckpointError, match="needs 18 -> 24"):
        CycleAEMapping.load(tmp_path / "other.pt")
