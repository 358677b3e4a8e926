"""The gripper track: the demonstrator's truth from its phases, the motion rule on a TCP path, event F1."""

from __future__ import annotations

import numpy as np
from h2r.conversion.gripper import event_f1, from_motion, from_phases, state_from_events
from h2r.datasets.human_demos import load_truth, read_manifest


def test_truth_closes_at_the_grasp_and_opens_on_arrival_at_the_goal(tiny_demos):
    for entry in read_manifest(tiny_demos)["demos"]:
        truth = load_truth(tiny_demos, entry["name"])
        track = from_phases(truth["phase"], truth["hand_position"])
        grasp, release = track.events
        assert (grasp["kind"], release["kind"]) == ("grasp", "release")
        assert truth["phase"][grasp["frame"]] == 1 and truth["phase"][grasp["frame"] - 1] == 0
        assert truth["phase"][release["frame"]] == 3
        # the block moves while, and only while, the hand is closed (render/human_demos.py carries it)
        arrive = 0.002  # from_phases: the hand has arrived within 2 mm of where it puts the block down
        # (a move from frame i to i + 1 is made in the hand that frame i's state describes)
        moving = np.linalg.norm(np.diff(truth["block_position"], axis=0), axis=1) > arrive
        assert track.state[:-1][moving].min() == 1.0
        assert np.allclose(truth["hand_position"][release["frame"], :2], entry["goal"], atol=0.006)


def test_the_motion_rule_finds_both_pauses_of_a_pick_and_place(tiny_demos):
    for entry in read_manifest(tiny_demos)["demos"]:
        truth = load_truth(tiny_demos, entry["name"])
        want = from_phases(truth["phase"], truth["hand_position"]).events
        got = from_motion(truth["robot_tcp_position"])
        score = event_f1(got.events, want, tolerance=3)
        assert score["f1"] == 1.0, (got.events, want)
        # off by the centimetres a route misses by, the pauses are still found
        tcp = truth["robot_tcp_position"]
        noisy = tcp + np.random.default_rng(0).normal(0, 0.005, tcp.shape)
        assert event_f1(from_motion(noisy).events, want, tolerance=3)["f1"] == 1.0


def test_no_pause_gives_no_event_and_says_why():
    t = np.linspace(0, 3, 46)
    line = np.stack([0.5 + 0.1 * t, 0.2 * np.sin(t), 0.9 + 0.1 * t], axis=1)  # always moving, never down twice
    track = from_motion(line)
    assert track.events == [] and track.state.max() == 0.0
    assert "comes down" in track.note


def test_event_f1_counts_kind_and_tolerance():
    truth = [{"kind": "grasp", "frame": 10}, {"kind": "release", "frame": 30}]
    assert event_f1(truth, truth)["f1"] == 1.0
    late = [{"kind": "grasp", "frame": 14}, {"kind": "release", "frame": 31}]
    s = event_f1(late, truth, tolerance=3)
    assert s["matched"] == 1 and s["f1"] == 0.5 and s["timing_frames"] == [1]
    swapped = [{"kind": "release", "frame": 10}, {"kind": "grasp", "frame": 30}]
    assert event_f1(swapped, truth)["f1"] == 0.0
    assert event_f1([], truth)["f1"] == 0.0


def test_state_from_events():
    s = state_from_events(6, [{"kind": "grasp", "frame": 1}, {"kind": "release", "frame": 4}])
    assert s.tolist() == [0, 1, 1, 1, 0, 0]
