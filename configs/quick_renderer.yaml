# The joint route's last stage in `make demo`: make demo's joint run (configs/quick_joint.yaml, the same model and
# data) with its G trained again on the robot frames as pairs alone, so that G(x) shows the robot where J_E's
# trajectory puts it. G reads the arm sketch of a robot frame's own joints beside a human frame (which cannot say the
# robot's pose) and learns to draw that frame: |G(x, sketch(y)) - y|, the arm's pixels weighted 11 times
# (loss.diff_arm_weight); no GAN, cycle or L_diff. J_E, J_D, F and the discriminators stay the joint run's, so the
# trajectory is the joint run's. Its checkpoint is the route's model (convert.py, the report, the LeRobot export).
# Its G reads nothing of the joint run (drawn fresh, from the arm sketch of each robot frame's own joints), so
# `make demo` trains it alone, in the other lane beside the joint run, and `python -m translation join` then puts G
# into the finished joint run: the same checkpoint as starting from the joint run (--model.renderer_of=JOINT_RUN),
# network for network. docs/method.md says why, docs/results.md what it buys.
base: quick_joint.yaml
model:
  renderer: true
  renderer_of: ""  # trained alone; give a joint run's final.pt to start from it instead (renderer_init: joint_run)
  renderer_init: fresh  # G drawn anew: level with starting from the joint run's G (docs/results.md)
  # G at 24 filters and 4 residual blocks (the joint run's: 32 and 6), half its step (bench/network_size.py --net
  # renderer): G(x)'s IoU 0.563 / 0.562 and the judge on G(x) 3.7 / 4.3 cm on the test / seed-1 demos against 0.564 /
  # 0.566 and 4.1 / 4.2 at 32 x 6; 16 x 6 (0.35 of the step) 0.565 / 0.568 and 4.3 / 4.4 (docs/results.md).
  g_ngf: 24
  g_blocks: 4
loss:
  robot_pair_batch: 8  # robot frames a step, each beside the step's human frame
optim:
  # 1,500 steps: G(x)'s IoU 0.572 / 0.565 and the judge on G(x) 4.0 / 4.1 cm on the test / seed-1 demos, against
  # 0.572 / 0.569 and 4.1 / 4.1 at 2,000 (1,000: 4.9 cm on the test demos); docs/results.md.
  steps: 1500
  decay_steps: 0  # Adam at the GAN's learning rate throughout
log:
  every: 25
  image_every: 500
  checkpoint_every: 500
  val_every: 500
