# J_D pre-training (paper Eq. 5) on the built-in robot renders, small enough for a CPU: `make demo` runs this
# first, then configs/quick_joint.yaml. 64 px; the 80/20 split of the robot frames gives the held-out L2.
data:
  robot: data/demo/robot
  load_size: 64
  workspace_crop: true  # the fixed box around the table (sim.camera.workspace_crop), both domains
  crop_size: 64
model:
  mode: joint_decoder
  joint_ngf: 32
  joint_max_channels: 256
optim:
  steps: 2000
  decay_steps: 1000
  batch_size: 8
  lr: 0.0005  # supervised regression tolerates (and needs, in 2,000 steps) a faster rate than the GAN's 2e-4
  beta1: 0.9
log:
  every: 50
  image_every: 500
  checkpoint_every: 1000
  val_every: 250
runtime:
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: true  # J_D gains from NHWC in fp32 too (0.80-0.83x a step; docs/results.md)
