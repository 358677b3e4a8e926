# The joint route's bench config: configs/quick_joint.yaml (the same model, losses and data) for three times the
# steps, about half an hour on a 2-core CPU. `make bench-joint` trains it after `make demo` (whose J_D it loads)
# and scores it next to make demo's model and the constants (bench/joint_route.py, docs/results.md). More steps are
# the one thing left to give it: the reader alone, at 4,500 steps against 1,500, reads people about as well (a
# median 0.5 cm better, a p90 2 cm worse), and more robot frames read the robot better and people worse
# (docs/results.md), so a longer run is a measurement of where the route stalls, not a way past it.
data:
  robot: data/demo/robot
  human: data/demo/human
  load_size: 64
  workspace_crop: true
  crop_size: 64
model:
  mode: joint
  ngf: 32
  n_blocks: 6
  ndf: 32
  joint_ngf: 32
  joint_max_channels: 256
  joint_decoder: runs/quick_joint_decoder/checkpoints/final.pt
  encoder_input: silhouette
loss:
  lambda_robot_label: 1.0
  robot_label_person: 0.3
  robot_label_person_trunk: lean
  robot_label_person_twist: 30
  diff_into: generator
  lambda_joint_cycle: 0.0
  lambda_real: 0.0
  lambda_seq: 0.0
optim:
  steps: 6000
  decay_steps: 3000
  batch_size: 1
  encoder_lr: 0.001
log:
  every: 25
  image_every: 500
  checkpoint_every: 1000
  val_every: 250
runtime:
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: true
