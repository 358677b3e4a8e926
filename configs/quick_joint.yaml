# The full method (CycleGAN + J = J_D . J_E) on the built-in data, sized for a CPU: J_E reads silhouettes and
# learns from the robot frames' own joints, with L_diff grounding G; L_real and L_seq are off (0, below: measured
# worse here). `make demo` trains it after configs/quick_joint_decoder.yaml, whose J_D it loads. 64 px, in the
# device's precision (runtime.bf16: auto).
data:
  robot: data/demo/robot
  human: data/demo/human  # its train split + random frames; the test demos are held out (the monitor uses them)
  load_size: 64
  workspace_crop: true  # the fixed box around the table (sim.camera.workspace_crop), both domains
  crop_size: 64
model:
  mode: joint
  ngf: 32
  n_blocks: 6
  ndf: 32
  joint_ngf: 32
  joint_max_channels: 256
  joint_decoder: runs/quick_joint_decoder/checkpoints/final.pt
  # J_E reads silhouettes against the empty scene and learns from the robot frames' own joints (below): the one
  # way of crossing from the robot to the person we measured to beat a constant pose (docs/results.md).
  encoder_input: silhouette
  # G's levers, for robot frames that show the robot where the trajectory puts it (docs/method.md): G reads the
  # robot's kinematic skeleton at J_E(x) beside x, and draws over the robot's empty scene. With L_diff weighted where
  # the arm is (below), G(x)'s silhouette IoU on the test demos went from 0.26 to 0.36 and the judge's reading of it
  # from 20 to 9.7 cm off the trajectory (three training seeds; docs/results.md).
  generator_condition: sketch
  generator_composite: true
loss:
  lambda_robot_label: 1.0  # J_E reads 16 labelled robot silhouettes per step, changed in shape (0-2 px, cut-outs)
  # 30% of them made to look like the person (translation/person_prior.py): the robot erased, the person's static body
  # from an unlabelled train video laid in, its trunk leant in from the hips as far as an arm of a person's
  # proportions needs to reach the robot's TCP, the arm drawn to it; no human label. Upright and on half of them,
  # it took make demo's median from 17 to 16 cm and its p90 from 31 to 35; leant in, on 30%, to 12.4 cm (p90 26.3)
  # on the test demos and 13.4 (27.6) on the seed-1 demos; with the robot data's workspace box lowered to where a
  # tabletop hand works (sim/config.py), to 10.1 (19.9) and 10.1 (19.3) (docs/results.md).
  robot_label_person: 0.3
  robot_label_person_trunk: lean
  # The trunk also turns (up to 30 degrees) to bring the reaching shoulder towards the hand, as a reaching person
  # twists: over three training seeds, 10.3 and 9.7 cm median on the test and seed-1 demos against 10.7 and 10.9
  # without it, better on every seed; the p90 1.6 cm worse on the test demos, 1.5 better on the seed-1 demos. With
  # convert.py --background median it loses 0.9 and 0.1 cm (docs/results.md).
  robot_label_person_twist: 30
  # J_E's one teacher is the robot labels. J(x) grounds G(x) through L_diff, not the other way: G(x) pulling J_E
  # (diff_into: encoder) and the x -> J -> F cycle held J_E near one pose whatever the person did (78 cm), and
  # L_real and L_seq, which pull it towards the nearest robot pose and the previous frame's, at the constant's
  # level (27-31 cm); without them it is at 17 cm (docs/results.md).
  diff_into: generator
  diff_arm_weight: 10.0  # the arm's pixels count 11 times in L_diff
  lambda_joint_cycle: 0.0
  lambda_real: 0.0
  lambda_seq: 0.0
optim:
  # 1,500 steps (decay over the last 750): J_E alone's trajectory 9.9 / 9.2 cm from the hand on the test / seed-1
  # demos (p90 20.1 / 19.1) against 9.8 / 9.8 (21.4 / 20.7) at 2,000, physics replay 7 of 14 either way, in 0.75 of
  # its time (docs/results.md; one seed). The bench rows of docs/results.md before 2026-12-25 trained 2,000.
  steps: 1500
  decay_steps: 750
  batch_size: 1
  encoder_lr: 0.001  # J_E's own Adam: a reader's learning rate, not the GAN's (17 cm against 21 cm at 2e-4)
log:
  every: 25
  image_every: 200
  checkpoint_every: 500
  val_every: 100
runtime:
  bf16: auto  # bf16 autocast where the device runs it natively (AMX, AVX512-BF16, CUDA), else fp32
  channels_last: auto  # NHWC in bf16 and on CUDA, NCHW in fp32 on a CPU (compute/precision.py)
