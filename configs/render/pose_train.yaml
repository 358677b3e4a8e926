# Training frames for the synthetic pose estimator (python -m pose train): the default scene and camera, with
# random human motion whose hand targets reach down to the table top (the default box stops 8 cm above it, where
# the demos' grasps are). Rendered by `make demo` as 150 pick-and-place demos plus 8,000 random-motion frames
# (seed 2: neither the built-in demos, seed 0, nor the second test set, seed 1).
human:
  random_box:
    - [0.15, 1.0]    # x: from in front of the person to the far half of the table
    - [-0.6, 0.5]    # y
    - [0.72, 1.45]   # z: from the table top up
