"""A probe: does the robot's hollow silhouette hold the reader back? The robot's grey links match the grey wall
behind them, so its silhouette against the empty scene (`datasets.transforms.Silhouette`) is often an outline with
holes, while a person's is solid. MODE `plain`: the silhouettes as J_E reads them; `mask`: the robot's training
silhouettes made solid with its render mask (the union of the two; the person's as they are); `fill`: every
silhouette, robot and person, with its enclosed holes filled (`fill_holes`, a transform a user's video can get too);
`mask_fill`: both. The reader R of the other probes (64 px, workspace crop, `data/demo/robot`, 1,500 steps of batch
32, 0-2 px thickening and cut-outs), scored on the reference renders, the test demos and the seed-1 demos (TCP cm,
median and p90); with K > 1, K readers of seeds SEED.. are trained and their mean reading is scored too (an
ensemble); PICTURE saves robot and person inputs. MODE+NORM changes the reader's normalisation from instance norm
(per image: a person's larger silhouette shifts every feature's statistics) to `batch` or `none`; `adabn` is batch
norm whose statistics are then recomputed on 1,000 of the person's unlabelled train silhouettes (AdaBN).

    .venv/bin/python bench/probes/solid_silhouettes.py MODE [SEED] [K] [PICTURE.png]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def fill_holes(sil: np.ndarray) -> np.ndarray:
    """uint8 [H, W] silhouette (255 on 0) with every background region that does not touch the border set."""
    h, w = sil.shape
    flood = np.pad(sil, 1).copy()
    mask = np.zeros((h + 4, w + 4), np.uint8)
    cv2.floodFill(flood, mask, (0, 0), 128)
    return np.where(flood[1:-1, 1:-1] == 128, 0, 255).astype(np.uint8)


def main(mode: str, seed: int = 0, k: int = 1, picture: str | None = None) -> None:
    import torch

    from bench.joint_ceiling import fit_reader, human_train_frames, probe_scene, reader_line, scored_sets
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import Preprocess, Silhouette, silhouette_augment
    from evaluation.judge import Judge

    torch.set_num_threads(2)
    mode, _, norm = mode.partition("+")
    norm = norm or "instance"
    scene, box, empty, base, offset = probe_scene()
    to_sil = Silhouette(empty)
    fill = fill_holes if "fill" in mode else (lambda s: s)

    def silhouettes(frames: np.ndarray) -> np.ndarray:
        return np.stack([np.repeat(fill(to_sil(f)[..., 0])[..., None], 3, -1) for f in frames])

    data = RobotFrames(ROOT / "data/demo/robot", load_masks=True)
    n = len(data)
    sil = np.stack([to_sil(data.rgb(i))[..., 0] for i in range(n)])
    if "mask" in mode:
        sil = np.maximum(sil, np.stack([(np.asarray(data[i]["mask"][0]) > 0) * 255 for i in range(n)]).astype(np.uint8))
    sil = np.stack([fill(s) for s in sil])
    z_all = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    pre = Preprocess(64, 64, box)
    x_all = torch.stack([pre(np.repeat(s[..., None], 3, -1)) for s in sil])
    rng = np.random.default_rng(seed)
    sets = {k: (silhouettes(x), hand) for k, (x, hand) in scored_sets().items()}
    if picture:
        tiles = [x_all[i, 0].numpy() for i in range(0, 800, 100)]
        tiles += [pre(s)[0].numpy() for s in sets["test"][0][:: len(sets["test"][0]) // 8][:8]]
        grid = np.concatenate([np.concatenate(tiles[:8], 1), np.concatenate(tiles[8:], 1)], 0)
        cv2.imwrite(picture, cv2.resize(((grid + 1) * 127.5).astype(np.uint8), None, fx=3, fy=3,
                                        interpolation=cv2.INTER_NEAREST))

    def batch():
        idx = torch.from_numpy(rng.integers(0, n, 32))
        return silhouette_augment(x_all[idx], 2, rng), z_all[idx]

    if norm == "adabn":
        people = torch.stack([pre(s) for s in silhouettes(human_train_frames(ROOT / "data/demo/human", 1000))])
    lo, hi = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    readers = []
    for s in range(seed, seed + k):
        torch.manual_seed(s)
        rng = np.random.default_rng(s)
        t0 = time.perf_counter()
        net = fit_reader(batch, z_all.shape[1], norm="batch" if norm == "adabn" else norm)
        if norm == "adabn":
            adapt_batch_norm(net, people)
        readers.append(Judge(net, 64, data.joint_names, lo, hi, box=box, background=None))  # reads `sets`' silhouettes
        print(f"{mode}+{norm}, seed {s}: {reader_line(readers[-1], sets, base, offset)}; "
              f"{(time.perf_counter() - t0) / 60:.1f} min", flush=True)
    if k > 1:
        print(f"{mode}+{norm}, mean of seeds {seed}-{seed + k - 1}: {reader_line(Mean(readers), sets, base, offset)}",
              flush=True)


def adapt_batch_norm(net, x) -> None:
    """AdaBN: every batch norm's statistics recomputed on the inputs `x` [N, 3, S, S] (the target domain's)."""
    import torch

    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.reset_running_stats()
            m.momentum = None  # a cumulative average over all of x
    net.train()
    with torch.no_grad():
        for i in range(0, len(x), 100):
            net.features(x[i:i + 100])
    net.eval()


class Mean:
    """An ensemble: the mean joints of several readers."""

    def __init__(self, readers):
        self.readers = readers

    def read(self, images):
        return np.mean([r.read(images)[0] for r in self.readers], axis=0), None


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 0, int(sys.argv[3]) if len(sys.argv) > 3 else 1,
         sys.argv[4] if len(sys.argv) > 4 else None)
