# The other camera of bench/other_camera.sh as a camera file (look-at form): the other side of the table, higher,
# narrower.
width: 128
height: 128
eye: [2.2, 1.6, 2.1]
target: [0.5, 0.0, 0.9]
fov_deg: 50
