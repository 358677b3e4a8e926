"""Seeing the block in the video and putting the grasp on it (conversion/object_sight.py, demonstration.py)."""

from __future__ import annotations

import numpy as np
from h2r.conversion.gripper import from_phases
from h2r.conversion.object_sight import block_in_frame, find_block, guided_events, refine_tcp
from h2r.datasets import camera_file
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth
from h2r.datasets.sequences import open_sequences


def test_the_block_is_found_where_it_stands_and_where_it_is_put(tiny_demos):
    calib, scene = camera_file.from_manifest(tiny_demos), dataset_scene(tiny_demos)[0].scene
    for seq in open_sequences(tiny_demos, split="all", random_frames=False):
        truth = load_truth(tiny_demos, seq.name)
        grasp, release = from_phases(truth["phase"], truth["hand_position"]).events
        seen = find_block(seq.frames(), calib, scene, grasp["frame"], release["frame"])
        assert seen.frames_seen[0] > 0 and seen.frames_seen[1] > 0
        # 64 px frames: a pixel is about 4 cm on the table; the median of the frames is within about one
        assert np.linalg.norm(seen.start[:2] - truth["block_position"][0][:2]) < 0.04
        assert np.linalg.norm(seen.goal[:2] - truth["block_position"][-1][:2]) < 0.04
        assert abs(seen.start[2] - (scene.table_height + scene.block_size / 2)) < 1e-9


def test_nothing_red_nothing_found(tiny_demos):
    calib, scene = camera_file.from_manifest(tiny_demos), dataset_scene(tiny_demos)[0].scene
    frame = next(open_sequences(tiny_demos, split="all", random_frames=False)[0].frames()).copy()
    red = (frame[..., 0] > 100) & (frame[..., 0] > 2 * frame[..., 1])
    frame[red] = frame[~red].mean(0).astype(np.uint8)  # the block painted over
    assert block_in_frame(frame, calib, scene) is None
    big = frame.copy()
    big[5:40, 5:40] = (220, 30, 20)  # a red thing far larger than a block: not one
    assert block_in_frame(big, calib, scene) is None


def test_refinement_puts_the_grasp_on_the_block_and_keeps_the_ends():
    n = 40
    t = np.linspace(0, 1, n)
    z = 0.745 + 0.2 * np.abs(np.cos(np.pi * t * 2))  # down at frames ~10 and ~30
    tcp = np.stack([0.5 + 0.3 * t, 0.1 * t, z], 1)
    events = [{"kind": "grasp", "frame": 10}, {"kind": "release", "frame": 30}]

    class Seen:
        start, goal = np.array([0.58, 0.05, 0.745]), np.array([0.75, 0.02, 0.745])
    out = refine_tcp(tcp, events, Seen, approach_frames=3)
    assert np.allclose(out[10], Seen.start) and np.allclose(out[30], Seen.goal)
    assert np.allclose(out[0], tcp[0]) and np.allclose(out[-1], tcp[-1])  # it starts and ends where the route did
    # straight down onto the block: the frames before the grasp are above it, higher the earlier
    assert np.allclose(out[7:10, :2], Seen.start[:2]) and np.all(np.diff(out[7:11, 2]) < 0)
    g, r = guided_events(tcp, Seen)
    assert g["kind"] == "grasp" and r["kind"] == "release" and g["frame"] < 15 < r["frame"]
