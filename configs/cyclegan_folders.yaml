# Plain CycleGAN on any two image folders (the reference's trainA/ and trainB/ layout), with the reference's
# preprocessing: resize to 286, random 256 crop, random flips. For unlabelled images only: robot frames with
# joint labels must not be flipped (train.py refuses flip_robot outside cyclegan mode).
data:
  folder_a: datasets/horse2zebra/trainA
  folder_b: datasets/horse2zebra/trainB
  load_size: 286
  crop_size: 256
  flip_human: true
  flip_robot: true
model:
  mode: cyclegan
optim:
  steps: 200000
  decay_steps: 100000
runtime:
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: auto  # NHWC in bf16 and on CUDA, NCHW in fp32 on a CPU (compute/precision.py)
