"""A probe, and an oracle: how much a silhouette of the person says. The silhouette reader R (64 px, workspace
crop, shape augmentation of up to 2 px, 1,500 steps of batch 32) is trained on the *person's* train demos (their
silhouettes against the empty scene, with the reference robot joints that put the TCP at the hand: human labels,
which the joint route never uses) and scored on the test demos and the seed-1 demos (TCP cm, median and p90). It
bounds what a reader of silhouettes could reach on people once the robot-to-person gap were crossed; with MODE `rgb`
the same reader reads the frames themselves, for comparison.

    .venv/bin/python bench/probes/person_oracle.py [sil|rgb] [SEED]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(mode: str = "sil", seed: int = 0) -> None:
    import torch

    from bench.joint_ceiling import fit_reader, frames_and_truth, probe_scene, reader_line, scored_sets
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import silhouette_augment
    from evaluation.judge import Judge, to_input

    torch.set_num_threads(2)
    scene, box, empty, base, offset = probe_scene()
    robot = RobotFrames(ROOT / "data/demo/robot", load_masks=False)  # its joint names and normalisation only
    lo, hi = np.asarray(robot.manifest["joints"]["lower"]), np.asarray(robot.manifest["joints"]["upper"])
    frames, _, _, q = frames_and_truth(ROOT / "data/demo/human", "train")
    background = empty if mode == "sil" else None
    x_all = to_input(frames, 64, box, background)
    z_all = torch.from_numpy(((q - lo) / (hi - lo)).clip(0, 1).astype(np.float32))
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    def batch():
        idx = rng.integers(0, len(x_all), 32)
        return (silhouette_augment(x_all[idx], 2, rng) if mode == "sil" else x_all[idx]), z_all[idx]

    t0 = time.perf_counter()
    net = fit_reader(batch, z_all.shape[1])
    reader = Judge(net, 64, robot.joint_names, lo, hi, box=box, background=background)
    sets = {k: v for k, v in scored_sets().items() if k != "reference renders"}
    print(f"person-trained reader ({mode}, {len(x_all)} frames, seed {seed}): "
          f"{reader_line(reader, sets, base, offset)}; "
          f"{(time.perf_counter() - t0) / 60:.1f} min", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "sil", int(sys.argv[2]) if len(sys.argv) > 2 else 0)
