"""The physics replay: the gripper holds a block by contact and drops it when opened; a trajectory off the block
fails; the demos' own reference with their true grasp events succeeds (the instrument check)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from h2r.conversion.gripper import from_phases
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth, read_manifest
from h2r.robot.ur_ik import follow_path, tcp_position
from h2r.sim.physics import PhysicsReplay
from h2r.sim.stage import RobotStage


@pytest.fixture(scope="module")
def stage(tiny_demos):
    with RobotStage(dataset_scene(tiny_demos)[0]) as s:
        yield s


def _demo(tiny_demos, i=0):
    entry = read_manifest(tiny_demos)["demos"][i]
    truth = load_truth(tiny_demos, entry["name"])
    return entry, truth, from_phases(truth["phase"], truth["hand_position"])


def test_the_reference_with_its_true_events_does_the_task(stage, tiny_demos):
    replay = PhysicsReplay(stage)
    for i in range(len(read_manifest(tiny_demos)["demos"])):
        entry, truth, track = _demo(tiny_demos, i)
        r = replay.run(truth["robot_joints_rad"], truth["time_s"], track.state, truth["block_position"][0],
                       entry["goal"])
        assert r.success, r
        assert r.placed_error_cm < 3 and r.resting and r.lifted_cm > 5
        assert abs(r.block_final[2] - truth["block_position"][-1][2]) < 0.01


def test_the_block_is_carried_by_contact_and_falls_when_the_fingers_open(stage, tiny_demos):
    entry, truth, track = _demo(tiny_demos)
    replay = PhysicsReplay(stage)
    carry = np.flatnonzero(truth["phase"] == 2)  # the carry phase
    mid = int(carry[len(carry) // 2])
    heights = {}

    def watch(i):
        if i == mid:
            heights["mid"] = replay.block_pose()[0][2]
            # both fingers touch the block while it is carried: contact is what holds it
            fingers = {c[3] for c in p.getContactPoints(stage.scene.robot, replay.block,
                                                        physicsClientId=stage.scene.client)}
            heights["fingers"] = fingers
    r = replay.run(truth["robot_joints_rad"], truth["time_s"], track.state, truth["block_position"][0],
                   entry["goal"], on_frame=watch)
    assert r.success
    assert heights["mid"] > truth["block_position"][0][2] + 0.05
    assert set(stage.scene.finger_ids) <= heights["fingers"]

    dropped = track.state.copy()
    dropped[mid:] = 0.0  # open the hand halfway through the carry
    r = replay.run(truth["robot_joints_rad"], truth["time_s"], dropped, truth["block_position"][0], entry["goal"])
    assert not r.success and r.lifted_cm > 5
    assert r.placed_error_cm > 3

    never = np.zeros_like(track.state)  # never closing: the block stays where it was
    r = replay.run(truth["robot_joints_rad"], truth["time_s"], never, truth["block_position"][0], entry["goal"])
    assert not r.success and r.why == "the block was never lifted"
    assert np.allclose(r.block_final[:2], truth["block_position"][0][:2], atol=0.01)


def test_a_trajectory_shifted_10_cm_fails(stage, tiny_demos):
    entry, truth, track = _demo(tiny_demos)
    scene = stage.scene
    tcp = tcp_position(truth["robot_joints_rad"], stage.base_pose(), stage.tcp_offset)
    shifted = follow_path(tcp + [0.10, 0.0, 0.0], stage.base_pose(), scene.joint_space, stage.tcp_offset).joints
    r = PhysicsReplay(stage).run(shifted, truth["time_s"], track.state, truth["block_position"][0], entry["goal"])
    assert not r.success
    assert r.lifted_cm < 2  # the fingers close 10 cm from the block


def test_bad_replay_input_is_refused(stage):
    with pytest.raises(ValueError, match="as many joint vectors, times and gripper states"):
        PhysicsReplay(stage).run(np.zeros((3, 6)), np.arange(2.0), np.zeros(3), (0.5, 0, None), (0.6, 0.1))
