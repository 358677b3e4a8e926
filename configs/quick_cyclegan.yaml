# The CycleGAN baseline on the built-in data, at the same size and schedule as configs/quick_joint.yaml, so that
# the two compare on the same footing (evaluate.py report).
data:
  robot: data/demo/robot
  human: data/demo/human
  load_size: 64
  workspace_crop: true  # the fixed box around the table (sim.camera.workspace_crop), both domains
  crop_size: 64
model:
  mode: cyclegan
  ngf: 32
  n_blocks: 6
  ndf: 32
optim:
  steps: 2000
  decay_steps: 1000
  batch_size: 1
log:
  every: 25
  image_every: 200
  checkpoint_every: 500
runtime:
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: auto  # NHWC in bf16 and on CUDA, NCHW in fp32 on a CPU (compute/precision.py)
