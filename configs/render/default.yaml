# Robot-domain renders: the UR10 in the pick-and-place scene (see sim/config.py for every key and its why).
robot:
  name: ur10
  mesh_detail: 0.1
scene:
  # Six environment settings: the block's start location on the table (x, y in metres).
  block_locations:
    - [0.55, -0.35]
    - [0.55, 0.0]
    - [0.55, 0.35]
    - [0.85, -0.35]
    - [0.85, 0.0]
    - [0.85, 0.35]
camera:
  eye: [2.1, -1.8, 1.9]
  target: [0.4, 0.0, 1.0]
  fov_deg: 55.0
motion:
  episode_frames: 40
  fps: 15.0
size: 128
shard_frames: 200
