"""Converted demos -> a LeRobot v3.0 dataset (conversion/lerobot.py), read back with pyarrow: every column's type,
shape and values, the metadata, the videos, and the refusals."""

import json
import os
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest
from h2r.conversion import lerobot
from h2r.conversion.__main__ import main as conversion_main
from h2r.datasets.video import read_video, video_info

import convert

DATA = "data/chunk-000/file-000.parquet"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"


@pytest.fixture(scope="module")
def converted(tmp_path_factory, tiny_joint, tiny_demos):
    """The tiny demos' test split through the joint route, with videos, and the demo folders' trajectories."""
    out = tmp_path_factory.mktemp("converted") / "out"
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out", str(out),
                         "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, converted):
    out = tmp_path_factory.mktemp("lerobot") / "ds"
    assert conversion_main(["lerobot", str(converted), "--out", str(out), "--images", "both", "--quiet",
                            "--task", "pick up the block and place it"]) == 0
    return out


def trajectories(converted):
    index = json.loads((converted / "index.json").read_text())["sequences"]
    return [json.loads((converted / s["name"] / "trajectory.json").read_text()) for s in index]


def test_every_frame_is_a_row_with_the_joints_the_gripper_and_the_next_command(dataset, converted):
    info = json.loads((dataset / "meta/info.json").read_text())
    trajs = trajectories(converted)
    table = pq.read_table(dataset / DATA)
    schema = table.schema
    assert str(schema.field("observation.state").type) == "fixed_size_list<element: float>[7]"
    assert str(schema.field("action").type) == "fixed_size_list<element: float>[7]"
    assert str(schema.field("timestamp").type) == "float"
    assert all(str(schema.field(k).type) == "int64" for k in ("frame_index", "episode_index", "index", "task_index"))
    rows = table.to_pydict()
    state, action = np.array(rows["observation.state"]), np.array(rows["action"])
    episode = np.array(rows["episode_index"])
    assert state.shape == (info["total_frames"], 7) and rows["index"] == list(range(info["total_frames"]))
    fps = info["fps"]
    assert fps == trajs[0]["source_fps"] and info["total_episodes"] == len(trajs)
    for e, traj in enumerate(trajs):
        mine = episode == e
        t, q = np.array(traj["time_s"]), np.array(traj["joints_rad"])
        n = int(np.floor(t[-1] * fps + 1e-3)) + 1  # the trajectory at the dataset's clock, its own timing kept
        if traj["time_scale"] == 1:
            assert n == len(t)  # not slowed: every frame, once
        assert mine.sum() == n and np.array(rows["frame_index"])[mine].tolist() == list(range(n))
        times = np.arange(n) / fps
        np.testing.assert_allclose(np.array(rows["timestamp"])[mine], times, atol=1e-6)
        want = np.stack([np.interp(times, t, q[:, j]) for j in range(6)], axis=1)
        np.testing.assert_allclose(state[mine][:, :6], want, atol=1e-5)
        nearest = np.clip(np.round(np.interp(times, t, np.arange(len(t)))).astype(int), 0, len(t) - 1)
        np.testing.assert_allclose(state[mine][:, 6], np.array(traj["gripper"])[nearest])  # a switch: not blended
        np.testing.assert_allclose(action[mine][:-1], state[mine][1:])  # the next frame's command
        np.testing.assert_allclose(action[mine][-1], state[mine][-1])  # the last holds
    assert set(rows["task_index"]) == {0}
    assert info["features"]["observation.state"]["names"] == [*trajs[0]["joints"]["names"], "gripper"]
    assert info["features"]["action"]["names"][-1] == "gripper"
    assert info["codebase_version"] == "v3.0" and info["splits"] == {"train": f"0:{len(trajs)}"}
    assert json.loads(schema.metadata[b"huggingface"])["info"]["features"]["action"]["length"] == 7


def test_the_episodes_say_where_their_frames_are_and_what_made_them(dataset, converted, tiny_joint):
    ep = pq.read_table(dataset / EPISODES).to_pylist()
    trajs = trajectories(converted)
    assert [e["h2r/demo"] for e in ep] == [t["source"]["name"] for t in trajs]
    start = 0
    for e, row in enumerate(ep):
        assert row["episode_index"] == e and row["tasks"] == ["pick up the block and place it"]
        assert (row["dataset_from_index"], row["dataset_to_index"]) == (start, start + row["length"])
        assert row["h2r/route"] == "joint" and json.loads(row["h2r/made_by"])["path"] == str(tiny_joint)
        assert json.loads(row["h2r/events"]) == trajs[e]["events"]
        for key in ("observation.images.render", "observation.images.translated"):
            assert row[f"videos/{key}/from_timestamp"] == pytest.approx(start / 15)
            assert row[f"videos/{key}/to_timestamp"] == pytest.approx((start + row["length"]) / 15)
        start += row["length"]
    tasks = pq.read_table(dataset / "meta/tasks.parquet")
    assert tasks.column("task_index").to_pylist() == [0]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["__index_level_0__"]


def test_the_videos_hold_the_frames_each_row_shows_and_the_stats_are_the_datas(dataset, converted):
    info = json.loads((dataset / "meta/info.json").read_text())
    stats = json.loads((dataset / "meta/stats.json").read_text())
    rows = pq.read_table(dataset / DATA).to_pydict()
    state = np.array(rows["observation.state"])
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(0), rtol=1e-6)
    np.testing.assert_allclose(stats["observation.state"]["q50"], np.median(state, 0), rtol=1e-6)
    assert stats["observation.state"]["count"] == [len(state)] and stats["index"]["max"] == [len(state) - 1]
    for key, source in (("observation.images.render", "render.mp4"), ("observation.images.translated", "G.mp4")):
        path = dataset / f"videos/{key}/chunk-000/file-000.mp4"
        frames = np.stack(list(read_video(path)))
        assert len(frames) == info["total_frames"] and video_info(path)["fps"] == pytest.approx(15)
        assert info["features"][key]["shape"] == list(frames.shape[1:])
        assert np.array(stats[key]["mean"]).shape == (3, 1, 1)
        # The dataset's first frame is the first demo's first frame (H.264 both times: close, not equal).
        first = next(read_video(converted / trajectories(converted)[0]["source"]["name"] / source))
        assert np.abs(frames[0].astype(int) - first.astype(int)).mean() < 3


def test_bad_input_is_named_and_nothing_is_left_half_written(tmp_path, converted, dataset, capsys):
    # an --out that holds a dataset
    assert conversion_main(["lerobot", str(converted), "--out", str(dataset), "--quiet"]) == 2
    assert "holds a LeRobot dataset already" in capsys.readouterr().err
    # a trajectory with a joint that is not a finite angle: the demo and the frame are named
    bad = tmp_path / "bad"
    shutil.copytree(converted, bad)
    name = trajectories(converted)[0]["source"]["name"]
    meta = json.loads((bad / name / "trajectory.json").read_text())
    meta["joints_rad"][3][2] = None  # how a NaN is written to JSON
    (bad / name / "trajectory.json").write_text(json.dumps(meta))
    out = tmp_path / "ds"
    assert conversion_main(["lerobot", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{name}/trajectory.json" in err and "frame 3" in err and "elbow_joint" in err
    assert not out.exists() and not list(tmp_path.glob(".ds.tmp-*"))
    # a video shorter than its trajectory
    shutil.rmtree(bad)
    shutil.copytree(converted, bad)
    render = bad / name / "render.mp4"
    frames = list(read_video(render))
    from h2r.datasets.video import write_video

    write_video(render, frames[:5], 15)
    assert conversion_main(["lerobot", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{name}/render.mp4: 5 frames, fewer than the trajectory's {len(frames)}" in err
    assert not out.exists() and not list(tmp_path.glob(".ds.tmp-*"))
    # no converted demos at all
    assert conversion_main(["lerobot", str(tmp_path / "nothing"), "--out", str(out), "--quiet"]) == 2
    assert "expected convert.py's output" in capsys.readouterr().err


def test_convert_can_write_the_dataset_at_the_end(tmp_path, tiny_joint, tiny_demos):
    out, ds = tmp_path / "conv", tmp_path / "ds"
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out", str(out),
                         "--lerobot", str(ds), "--quiet"]) == 0
    info = json.loads((ds / "meta/info.json").read_text())
    assert info["total_episodes"] == len(json.loads((out / "index.json").read_text())["sequences"])
    assert {"observation.state", "action", "timestamp", "frame_index", "index"} <= set(info["features"])
    assert "observation.images.render" in info["features"]
    # refused before converting anything when the dataset folder is taken
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--out", str(tmp_path / "c2"),
                         "--lerobot", str(ds), "--quiet"]) == 2
    assert not (tmp_path / "c2").exists()


def test_resampling_keeps_a_slowed_trajectorys_timing():
    t = np.arange(5) * 0.1  # a trajectory slowed to 10 frames/s
    gripper = np.array([0, 1, 1, 0, 0.0])
    ep = lerobot.Episode("d", None, np.c_[np.arange(5.0), np.zeros(5)], gripper, t, ["a", "b"], 15.0, {})
    q, frame = ep.resample(15.0)  # at 15 frames/s: 7 samples over its 0.4 s
    assert len(q) == 7 and np.allclose(q[:, 0], np.arange(7) / 15 * 10)  # joints interpolated along its time
    assert frame.tolist() == [0, 1, 1, 2, 3, 3, 4]  # the frame nearest in time
    assert q[:, 2].tolist() == [0, 1, 1, 1, 0, 0, 0]  # the gripper: the nearest frame's, never blended


def test_files_split_at_the_recorded_limits_as_lerobots_writer_splits(tmp_path, converted):
    """Issue 47 item 10: a data or video file that has reached its limit takes no further episode; every episode
    row says which files hold its rows and frames, each video file starts at its first episode, and the split dataset
    holds the same rows, frames and statistics as the one-file one. A killed export's temporary folder (its process
    gone) is removed; a live one's is left."""
    two = tmp_path / "two"  # the converted demos twice over: episodes enough to split
    shutil.copytree(converted, two)
    index = json.loads((two / "index.json").read_text())
    for s in list(index["sequences"]):
        shutil.copytree(two / s["name"], two / f"{s['name']}_again")
        index["sequences"].append({**s, "name": f"{s['name']}_again"})
    (two / "index.json").write_text(json.dumps(index))
    whole = tmp_path / "whole"
    assert conversion_main(["lerobot", str(two), "--out", str(whole), "--images", "both", "--quiet"]) == 0
    out = tmp_path / "split"
    dead = tmp_path / ".split.tmp-999999999"
    dead.mkdir()
    (dead / "part.bin").write_bytes(b"x" * 1000)
    live = tmp_path / f".split.tmp-{os.getppid()}"
    live.mkdir()
    assert conversion_main(["lerobot", str(two), "--out", str(out), "--images", "both", "--quiet",
                            "--data-file-mb", "0.000001", "--video-file-mb", "0.000001"]) == 0
    assert not dead.exists() and live.is_dir()
    info = json.loads((out / "meta/info.json").read_text())
    assert info["data_files_size_in_mb"] == 0.000001 and info["video_files_size_in_mb"] == 0.000001
    eps = pq.read_table(out / EPISODES).to_pylist()
    assert len(eps) >= 2 and [e["data/file_index"] for e in eps] == list(range(len(eps)))
    rows = []
    for e in eps:
        part = pq.read_table(out / f"data/chunk-{e['data/chunk_index']:03d}/file-{e['data/file_index']:03d}.parquet")
        assert part.num_rows == e["length"] and part.schema.metadata[b"huggingface"]
        rows.append(part.to_pydict())
        for key in ("observation.images.render", "observation.images.translated"):
            path = out / f"videos/{key}/chunk-{e[f'videos/{key}/chunk_index']:03d}/" \
                         f"file-{e[f'videos/{key}/file_index']:03d}.mp4"
            assert e[f"videos/{key}/from_timestamp"] == 0 and len(list(read_video(path))) == e["length"]
    one = pq.read_table(whole / DATA).to_pydict()
    for col in ("observation.state", "action", "index", "episode_index", "frame_index"):
        assert [v for r in rows for v in r[col]] == one[col], col
    ours, theirs = (json.loads((d / "meta/stats.json").read_text()) for d in (out, whole))
    assert ours["observation.state"] == theirs["observation.state"]
    np.testing.assert_allclose(ours["observation.images.render"]["mean"], theirs["observation.images.render"]["mean"],
                               atol=0.02)  # the same frames sampled, each file encoded on its own
    assert conversion_main(["lerobot", str(converted), "--out", str(tmp_path / "x"), "--quiet",
                            "--data-file-mb", "0"]) == 2


def test_the_image_statistics_streamed_equal_numpys_over_every_pixel():
    """Issue 47 item 6: the per-channel statistics come from a histogram streamed frame by frame (constant memory),
    and equal numpy's over all the pixels stacked in float64: min, max, mean, std and the interpolated quantiles."""
    rng = np.random.default_rng(0)
    frames = [(rng.integers(0, 256, (17, 23, 3)) // (i + 1)).astype(np.uint8) for i in range(9)]
    streamed = lerobot._ImageStats()
    for f in frames:
        streamed.add(f)
    got = streamed.result()
    want = lerobot._stats(np.stack(frames).reshape(-1, 3).astype(np.float64) / 255.0)
    assert got["count"].tolist() == [9]
    for k in ("min", "max", "mean", "std", "q01", "q10", "q50", "q90", "q99"):
        np.testing.assert_allclose(got[k].ravel(), want[k], atol=1e-12, err_msg=k)
        assert got[k].shape == (3, 1, 1)


def test_lerobots_own_reader_opens_our_dataset_in_this_environment(tmp_path, dataset):
    """Issue 47 item 9: LeRobot's reader (lerobot-dataset, with Hugging Face's datasets) is installed in the
    project's own environment and, from a folder outside the checkout, reads every row of our export as we wrote it."""
    import ctypes.util
    import subprocess
    import sys
    from pathlib import Path

    if ctypes.util.find_library("avcodec") is None:
        pytest.skip("FFmpeg's libavcodec, which LeRobot's video decoder loads, is not installed (make install does)")
    reader = Path(__file__).resolve().parents[2] / "bench" / "lerobot_reader.py"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    r = subprocess.run([sys.executable, str(reader), str(dataset), str(tmp_path / "read.npz")], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    got = np.load(tmp_path / "read.npz")
    rows = pq.read_table(dataset / DATA).to_pydict()
    np.testing.assert_array_equal(got["observation__state"], np.array(rows["observation.state"], np.float32))
    np.testing.assert_array_equal(got["index"], rows["index"])
    assert got["observation__images__render"].shape[0] == len(rows["index"])
