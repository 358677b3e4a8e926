# The paper's own form of the joint route at make demo's size: configs/quick_joint.yaml's data, networks and steps
# with the paper's losses and nothing of ours. J_E reads the RGB frame and learns from G(x) alone (L_diff into both
# G and J_E), L_real and L_seq as the paper writes them (plain L2 norms, the hard minimum over the bank, no
# tolerance), J_E's Adam at the GAN's learning rate; no robot labels, no person prior, no joint cycle. A row of the
# joint route's bench (`make bench-joint`, docs/results.md), there to show what our changes to the paper buy.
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
  encoder_input: rgb
loss:
  diff_into: both
  lambda_joint_cycle: 0.0
  lambda_robot_label: 0.0
  lambda_real: 1.0
  lambda_seq: 1.0
  squared_joint_distance: false
  real_tolerance: 0.0
  seq_tolerance: 0.0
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
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: true
