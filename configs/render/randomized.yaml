# Default scene plus domain randomisation, drawn once per episode.
scene:
  block_locations:
    - [0.55, -0.35]
    - [0.55, 0.0]
    - [0.55, 0.35]
    - [0.85, -0.35]
    - [0.85, 0.0]
    - [0.85, 0.35]
randomize:
  light_direction_deg: 20.0
  light_color: 0.1
  table_color: 0.08
  background_color: 0.08
  camera_position: 0.04
  camera_target: 0.03
