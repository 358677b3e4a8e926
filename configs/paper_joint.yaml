# The full method at paper scale (GPU, 256 px): the reference CycleGAN plus the joint branch; J_D from
# configs/paper_joint_decoder.yaml.
data:
  robot: data/paper/robot
  human: data/paper/human
  load_size: 256
  crop_size: 256
model:
  mode: joint
  joint_ngf: 32
  joint_max_channels: 512
  decoder_hidden: [128, 512]
  encoder_hidden: [512, 64]
  joint_decoder: runs/paper_joint_decoder/checkpoints/final.pt
optim:
  steps: 200000
  decay_steps: 100000
log:
  every: 100
  image_every: 2000
  checkpoint_every: 10000
  val_every: 1000
runtime:
  device: cuda
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: auto  # NHWC in bf16 and on CUDA, NCHW in fp32 on a CPU (compute/precision.py)
