# The reference CycleGAN at paper scale (GPU, 256 px): every model/loss/optim value is the reference default.
# Human frames: a demos dataset rendered at 256 px (python -m render human-demos --out data/paper/human
# --demos 20 --random-frames 500 --size 256), or a folder of your own videos. 200,000 steps at batch 1 is the
# reference's 100 + 100 epochs over 1,000-2,000 images.
data:
  robot: data/paper/robot
  human: data/paper/human
  load_size: 256
  crop_size: 256
model:
  mode: cyclegan
optim:
  steps: 200000
  decay_steps: 100000
log:
  every: 100
  image_every: 2000
  checkpoint_every: 10000
runtime:
  device: cuda
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: auto  # NHWC in bf16 and on CUDA, NCHW in fp32 on a CPU (compute/precision.py)
