"""The PyBullet layer, below both routes: the task scene and its settings (scene.py, config.py), the pinhole camera
(camera.py), the robot in the scene (robot_scene.py) and the stage that executes and re-renders a trajectory
(stage.py), the synthetic person's body (human.py) and the keypoint skeleton every pose module names (skeleton.py,
no simulator). One PyBullet DIRECT client per scene, one scene per process at a time."""
