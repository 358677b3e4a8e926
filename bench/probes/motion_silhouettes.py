"""A probe: silhouettes of what moves. The robot frames are turned into silhouettes against the median of the robot
dataset's frames, and each person video's against the median of its own frames (`convert.py --background median`):
the still parts (the robot's pedestal, the person's torso and legs where they hardly move) drop out of both, so the
reader sees the moving arm in both domains. MODE `motion` trains and reads so; `empty` is the plain reader (the
rendered empty scene) for comparison; `mixed` trains on both kinds and reads what moves. The silhouette reader R
(64 px, workspace crop, shape augmentation of up to 2 px) is trained on `data/demo/robot` for STEPS steps of batch
32 and scored on the reference renders (each demo's against its own median), the test demos and the seed-1 demos
(TCP cm, median and p90):

    .venv/bin/python bench/probes/motion_silhouettes.py MODE [STEPS] [SEED]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(mode: str, steps: int = 1500, seed: int = 0) -> None:
    import torch

    from bench.joint_ceiling import SEED1, fit_reader, probe_scene
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import Silhouette, median_background, silhouette_augment
    from evaluation.artifacts import load_demos
    from evaluation.judge import Judge, to_input
    from evaluation.metrics import tcp_error_cm

    torch.set_num_threads(2)
    scene, box, empty, base, offset = probe_scene()
    data = RobotFrames(ROOT / "data/demo/robot", load_masks=False)
    frames = np.stack([data.rgb(i) for i in range(len(data))])

    def motion(clip: np.ndarray, name: str) -> np.ndarray:
        sil = Silhouette(median_background(iter(clip), len(clip), name))
        return np.stack([sil(f) for f in clip])

    kinds = []
    if mode in ("motion", "mixed"):
        # The robot's still parts are still over the whole dataset (its episodes are too short for the arm to
        # leave most of its pixels): its frames against the dataset's median.
        kinds.append(to_input(motion(frames, "the robot data"), 64, box))
    if mode in ("empty", "mixed"):
        kinds.append(to_input(frames, 64, box, empty))
    z_all = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    def batch():
        idx = rng.integers(0, len(frames), 32)
        return silhouette_augment(kinds[int(rng.integers(len(kinds)))][idx], 2, rng), z_all[idx]

    t0 = time.perf_counter()
    net = fit_reader(batch, z_all.shape[1], steps)
    lo, hi = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    reader = Judge(net, 64, data.joint_names, lo, hi, box=box)
    out = []
    test, seed1 = load_demos(ROOT / "data/demo/human", "test")[0], load_demos(ROOT / SEED1, "all")[0]
    for name, demos, ref in (("reference renders", test, True), ("test", test, False), ("seed 1", seed1, False)):
        errs = []
        for d in demos:
            clip = d.reference if ref else d.frames
            sil = motion(clip, d.name) if mode != "empty" else np.stack([Silhouette(empty)(f) for f in clip])
            with torch.no_grad():
                errs.append(tcp_error_cm(reader.read(sil)[0], d.truth["hand_position"], base, offset))
        e = np.concatenate(errs)
        out.append(f"{name} {np.median(e):.1f} (p90 {np.percentile(e, 90):.1f})")
    print(f"{mode}, {steps} steps, seed {seed}: {', '.join(out)}; {(time.perf_counter() - t0) / 60:.1f} min",
          flush=True)


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:4]))
