"""The demonstrator's reach (sim/human.py): its Jacobian is the hand's motion, and a reach moves only REACH_JOINTS."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from h2r.sim.human import REACH_JOINTS, HumanBody, random_appearance


@pytest.fixture(scope="module")
def body():
    client = p.connect(p.DIRECT)
    try:
        yield HumanBody(client, random_appearance(np.random.default_rng(0), randomize=False))
    finally:
        p.disconnect(client)


def test_the_jacobian_is_the_hands_motion(body):
    body.set_pose(body.relaxed())
    J = body._jacobian()
    eps = 1e-6
    for k, j in enumerate(body._reach):
        q = body.relaxed()
        q[j] += eps
        body.set_pose(q)
        ahead = body.hand()
        q[j] -= 2 * eps
        body.set_pose(q)
        fd = (ahead - body.hand()) / (2 * eps)
        # the joint axes' Jacobian is close to the hand's motion, not equal (up to 3 cm/rad of 45 here: a damped
        # least-squares step needs only its direction); a wrong sign or axis in it would be far off
        assert fd @ J[:, k] / (np.linalg.norm(fd) * np.linalg.norm(J[:, k])) > 0.99, body.joint_names[j]
        assert abs(np.linalg.norm(J[:, k]) / np.linalg.norm(fd) - 1) < 0.1, body.joint_names[j]
    assert J.shape == (3, len(REACH_JOINTS))


def test_a_reach_moves_only_the_reach_joints_and_gets_there(body):
    start = body.relaxed()
    start[body.joint_names.index("left_elbow_Z")] = 0.4  # a joint outside REACH_JOINTS, off its relaxed value
    body.set_pose(start)
    held = body.q
    target = body.hand() + [0.15, -0.05, -0.10]
    assert body.reach(target, iterations=100) < 1e-3
    assert np.linalg.norm(body.hand() - target) < 1e-3
    others = [i for i in range(len(body.joint_names)) if i not in body._reach]
    np.testing.assert_array_equal(body.q[others], start[others])
    assert not np.allclose(body.q[body._reach], start[body._reach])
    np.testing.assert_array_equal(held, start)  # the array a caller held is not changed under it
    # what PyBullet holds is body.q, every joint
    state = [p.getJointState(body.body, body.joint_index[n], physicsClientId=body.client)[0] for n in body.joint_names]
    np.testing.assert_allclose(state, body.q, atol=1e-12)
