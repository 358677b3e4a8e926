"""The arm's model, with no rendering: robot specs and their prepared URDF assets (assets.py), DH forward
kinematics (kinematics.py), the closed-form UR inverse kinematics and continuous IK along a path (ur_ik.py), and
the joint space: limits and the [0, 1] normalisation (joint_space.py)."""
