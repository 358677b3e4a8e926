# J_D pre-training at paper scale (GPU): 256 px, from a 12,000-frame robot dataset rendered with
#   python -m render robot --out data/paper/robot --frames 12000 --size 256 --workers 8 --seed 0
data:
  robot: data/paper/robot
  load_size: 256
  crop_size: 256
model:
  mode: joint_decoder
  joint_ngf: 32
  joint_max_channels: 512
  decoder_hidden: [128, 512]
loss:
  decoder_gan: 0.1  # the paper trains J_D with the discriminator loss (Eq. 1) as well as Eq. 5
optim:
  steps: 60000
  decay_steps: 30000
  batch_size: 16
  lr: 0.0005
  beta1: 0.9
log:
  every: 100
  image_every: 2000
  checkpoint_every: 5000
  val_every: 1000
runtime:
  device: cuda
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: true  # J_D gains from NHWC in fp32 too (0.80-0.83x a step; docs/results.md)
