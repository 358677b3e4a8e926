"""The keypoint skeleton every pose module names: the renderer's ground truth, the pose estimators' output, the
mappings and the CycleAutoencoder's features all index keypoints by these names, in this order (no simulator here).

`*_hand` is the palm's middle (the grasp point), `*_wrist` the wrist joint; `torso` the middle of the chest.
"""

KEYPOINTS = (
    "head", "torso",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
)

# The arm chain of each side, shoulder to hand: the CycleAutoencoder's human features (pose_mapping/pairs.py).
ARM_POINTS = ("left_shoulder", "left_elbow", "left_hand", "right_shoulder", "right_elbow", "right_hand")
