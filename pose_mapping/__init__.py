"""Paired pose mapping (the CycleAutoencoder paper): the CycleAutoencoder and its Direct and ReDa baselines
(models.py, on translation/mlp.py's stacked MLP blocks), the paired representations and their files (pairs.py),
the accuracy/robustness/efficiency protocol (protocol.py) and its tables and plots (tables.py). The built-in
pairs are made by the simulator (render/pose_pairs.py); the pose route uses a trained model (pose/mapping.py)."""
