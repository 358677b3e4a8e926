"""A probe: self-training on the person's unlabelled frames. A silhouette reader R is fitted on the robot's labelled
silhouettes (`data/demo/robot`, 64 px, workspace crop, up to 2 px thicker); it reads the person's train demos (their
frames only), its readings are smoothed along each demo's time (a Gaussian of SIGMA frames: a person's arm moves
smoothly, so the smoothed readings are a better guess than each frame's), and a new reader is fitted on the robot
frames and those person frames with those pseudo-labels, half and half. ROUNDS repeats it. Scored after each round on
the reference renders, the test demos and the seed-1 demos (TCP cm, median and p90). No human label is read.

    .venv/bin/python bench/probes/self_training.py [ROUNDS] [SIGMA]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(rounds: int = 2, sigma: float = 2.0) -> None:
    import torch
    from scipy.ndimage import gaussian_filter1d

    from bench.joint_ceiling import fit_reader, probe_scene, reader_line, scored_sets
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import silhouette_augment
    from evaluation.artifacts import load_demos
    from evaluation.judge import Judge, to_input

    torch.set_num_threads(2)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    scene, box, empty, base, offset = probe_scene()
    data = RobotFrames(ROOT / "data/demo/robot", load_masks=False)
    lo, hi = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    x_robot = to_input(np.stack([data.rgb(i) for i in range(len(data))]), 64, box, empty)
    z_robot = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    demos = load_demos(ROOT / "data/demo/human", "train")[0]  # frames only: their truth is never read
    x_person = torch.cat([to_input(d.frames, 64, box, empty) for d in demos])
    sets = scored_sets()
    z_person = None
    for r in range(rounds + 1):
        def batch(z_person=z_person):
            idx = rng.integers(0, len(x_robot), 32)
            xb, zb = x_robot[idx], z_robot[idx]
            if z_person is not None:  # half the batch: the person's frames with their pseudo-labels
                jdx = rng.integers(0, len(x_person), 16)
                xb, zb = torch.cat([xb[:16], x_person[jdx]]), torch.cat([zb[:16], z_person[jdx]])
            return silhouette_augment(xb, 2, rng), zb

        reader = Judge(fit_reader(batch, z_robot.shape[1]), 64, data.joint_names, lo, hi, box=box, background=empty)
        print(f"round {r}{' (the robot only)' if r == 0 else ''}: {reader_line(reader, sets, base, offset)}",
              flush=True)
        readings = [(reader.read(d.frames)[0] - lo) / (hi - lo) for d in demos]
        z_person = torch.from_numpy(np.concatenate([gaussian_filter1d(z, sigma, axis=0, mode="nearest")
                                                    for z in readings]).clip(0, 1).astype(np.float32))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2, float(sys.argv[2]) if len(sys.argv) > 2 else 2.0)
