"""A probe, not a benchmark: the pose route's heatmap network (pose/keypoint_net.py) with one keypoint, the TCP,
trained on the workspace robot renders of bench/joint_ceiling.py (as silhouettes, or RGB) in the workspace crop;
scored in TCP cm on the test demos' reference renders and on the person's frames (the built-in test demos and the
seed-1 demos). Run after bench/joint_ceiling.py, whose data it reads:

    .venv/bin/python bench/probes/tcp_heatmap.py sil|rgb [STEPS] [WIDTH]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
SIZE, INPUT, BATCH = 128, 96, 48


def main(kind: str = "sil", steps: int = 2000, width: int = 32) -> None:
    from bench.joint_ceiling import SEED1, WORKSPACE, frames_and_truth
    from conversion.robot import RobotStage, dataset_scene
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import Silhouette
    from pose.calibration import from_render_config
    from pose.keypoint_net import Crop, KeypointNet, WorldPoints, _photometric, to_tensor
    from render.camera import workspace_crop
    from robot.ur_ik import tcp_position

    sil = kind == "sil"
    torch.manual_seed(0)
    rng, gen = np.random.default_rng(0), torch.Generator().manual_seed(0)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    with RobotStage(scene) as stage:
        base, offset, empty = stage.base_pose(), stage.tcp_offset, stage.render_empty()
    top, left, side = workspace_crop(scene)
    crop = Crop(left * SIZE, top * SIZE, side * SIZE, SIZE)
    cal = from_render_config(scene, "scene").for_image(SIZE, SIZE)

    def prep(frames: np.ndarray) -> np.ndarray:
        return np.stack([Silhouette(empty)(f) for f in frames]) if sil else frames

    data = RobotFrames(ROOT / WORKSPACE, load_masks=False)
    frames = np.stack([data.rgb(i) for i in range(len(data))])
    tcp = tcp_position(np.asarray(data.labels["joints_rad"]), base, offset)
    x_all = torch.from_numpy(crop.cut(prep(frames), INPUT))
    depth = cal.depth(tcp)
    d_mean, d_std = float(depth.mean()), float(depth.std())
    uv_all = torch.tensor((cal.project(tcp) - [crop.x0, crop.y0]) / crop.side, dtype=torch.float32)
    d_all = torch.tensor((depth - d_mean) / d_std, dtype=torch.float32)
    w_all = torch.tensor(tcp, dtype=torch.float32)
    net, geo = KeypointNet(1, width), WorldPoints(cal, crop)
    opt = torch.optim.AdamW(net.parameters(), lr=2e-3, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, 2e-3, total_steps=steps, pct_start=0.1)
    t0 = time.time()
    for _ in range(steps):
        idx = torch.from_numpy(rng.integers(0, len(x_all), BATCH))
        x = to_tensor(x_all[idx].numpy())
        k = int(rng.choice([1, 3, 5]))
        if sil and k > 1:  # the reader's shape augmentation: random thickening
            x = nn.functional.max_pool2d(x, k, stride=1, padding=k // 2)
        elif not sil:
            x = _photometric(x, gen)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            uv, d, _ = net(x)
        world = geo(uv, d * d_std + d_mean)
        loss = (10 * (uv[:, 0] - uv_all[idx]).abs().sum(-1).mean()
                + 10 * (world[:, 0] - w_all[idx]).norm(dim=-1).mean() + (d[:, 0] - d_all[idx]).abs().mean())
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    print(f"trained {steps} steps in {time.time() - t0:.0f} s", flush=True)
    net.eval()

    @torch.no_grad()
    def read(images: np.ndarray) -> np.ndarray:
        out = []
        for i in range(0, len(images), 64):
            uv, d, _ = net(to_tensor(crop.cut(prep(images[i:i + 64]), INPUT)))
            out.append(geo(uv, d * d_std + d_mean)[:, 0].numpy())
        return np.concatenate(out)

    test_x, test_ref, test_hand, _ = frames_and_truth(ROOT / "data/demo/human", "test")
    s1_x, _, s1_hand, _ = frames_and_truth(ROOT / SEED1, "all")
    for name, images, hand in (("reference renders", test_ref, test_hand), ("human test", test_x, test_hand),
                               ("human seed 1", s1_x, s1_hand)):
        err = 100 * np.linalg.norm(read(images) - hand, axis=1)
        print(f"{kind} width {width}, {steps} steps, {name}: median {np.median(err):.1f} cm, "
              f"p90 {np.percentile(err, 90):.1f} cm", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "sil", *(int(a) for a in sys.argv[2:4]))
