"""The pose route: a human pose estimator on the video, then a mapping from the person's pose to robot joints.

    estimators.py    one interface (`PoseEstimator.estimate`) over two estimators: `synthetic`, the project's own
                     keypoint network trained on the renderer's ground truth (keypoint_net.py), and `mediapipe`,
                     Google's pretrained BlazePose (its weights ship inside the mediapipe wheel)
    calibration.py   the camera (intrinsics, extrinsics, where the person stands), from a demos manifest or a file
    mapping.py       landmarks -> UR10 joints: metric retargeting (the hand's world position through the closed-form
                     IK, tool down) or the CycleAutoencoder on the paper's unit arm vectors
"""
