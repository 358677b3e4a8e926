# The joint route's bench config: configs/quick_joint.yaml (the same model, losses and data) for three times the
# steps, about half an hour on a 2-core CPU. `make bench-joint` trains it after `make demo` (whose J_D it loads)
# and scores it next to make demo's model and the constants (bench/joint_route.py, docs/results.md). More steps are
# the one thing left to give it: the reader alone, at 4,500 steps against 1,500, reads people about as well (a
# median 0.5 cm better, a p90 2 cm worse), and more robot frames read the robot better and people worse
# (docs/results.md), so a longer run is a measurement of where the route stalls, not a way past it.
base: quick_joint.yaml
optim:
  steps: 6000
  decay_steps: 3000
log:
  image_every: 500
  checkpoint_every: 1000
  val_every: 250
