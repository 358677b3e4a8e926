# The full method (CycleGAN + J = J_D . J_E with L_diff, L_real, L_seq) on the built-in data, sized for a CPU:
# `make demo` trains it after configs/quick_joint_decoder.yaml, whose J_D it loads. 64 px, bf16 autocast.
data:
  robot: data/demo/robot
  human: data/demo/human  # its train split + random frames; the test demos are held out (the monitor uses them)
  load_size: 64
  workspace_crop: true  # the fixed box around the table (render.camera.workspace_crop), both domains
  crop_size: 64
model:
  mode: joint
  ngf: 32
  n_blocks: 6
  ndf: 32
  joint_ngf: 32
  joint_max_channels: 256
  joint_decoder: runs/quick_joint_decoder/checkpoints/final.pt
loss:
  diff_into: encoder  # G(x) teaches J_E through L_diff; G is not pulled towards J(x) (see the README)
  lambda_joint_cycle: 10.0  # x -> J -> F -> x: the joint path must carry the person's pose
optim:
  steps: 2000
  decay_steps: 1000
  batch_size: 1
log:
  every: 25
  image_every: 200
  checkpoint_every: 500
  val_every: 100
runtime:
  bf16: true
  channels_last: true
