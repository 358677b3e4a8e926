"""Calibrating a user's camera for the metric pose route: intrinsics from checkerboard photos, and the camera's pose
in the robot's frame from one photo of the board lying at a known place (camera/calibrate.py); the file it writes is
datasets/camera_file.py's own kind, read by every command that takes `--camera`."""
