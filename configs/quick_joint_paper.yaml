# The paper's own form of the joint route at make demo's size: configs/quick_joint.yaml's data, networks and steps
# with the paper's losses and nothing of ours. J_E reads the RGB frame and learns from G(x) alone (L_diff into both
# G and J_E), L_real and L_seq as the paper writes them (plain L2 norms, the hard minimum over the bank, no
# tolerance), J_E's Adam at the GAN's learning rate; no robot labels, no person prior, no joint cycle; G the paper's
# (no arm sketch, no composite, L_diff unweighted). A row of the joint route's bench (`make bench-joint`,
# docs/results.md), there to show what our changes to the paper buy.
base: quick_joint.yaml
model:
  encoder_input: rgb
  generator_condition: none
  generator_composite: false
loss:
  diff_into: both
  diff_arm_weight: 0.0
  lambda_robot_label: 0.0
  robot_label_person: 0.0
  robot_label_person_trunk: upright
  robot_label_person_twist: 0.0
  lambda_real: 1.0
  lambda_seq: 1.0
  squared_joint_distance: false
  real_tolerance: 0.0
  seq_tolerance: 0.0
optim:
  encoder_lr: 0.0002  # the GAN's
