"""Run where LeRobot's reader is installed (this project's environment; bench/lerobot_check.py runs it): open a
dataset with LeRobot's own reader, offline, read every frame, and save what it gives to an .npz (images as uint8).
Imports nothing of this project.

    .venv/bin/python bench/lerobot_reader.py DATASET_DIR OUT.npz     # from a folder outside the checkout
"""

import sys

import numpy as np
from ledataset.datasets.lerobot_dataset import CODEBASE_VERSION, LeRobotDataset


def main(root: str, out: str) -> None:
    ds = LeRobotDataset("local/h2r", root=root)  # a local root: nothing is fetched (HF_HUB_OFFLINE=1 as well)
    keys = list(ds.meta.video_keys)
    got = {k: [] for k in ("observation.state", "action", "timestamp", "episode_index", "frame_index", "index",
                           *keys)}
    tasks = set()
    for i in range(len(ds)):
        item = ds[i]
        for k in got:
            v = item[k].numpy()
            got[k].append(np.round(v * 255).clip(0, 255).astype(np.uint8).transpose(1, 2, 0) if k in keys else v)
        tasks.add(item["task"])
    arrays = {k.replace(".", "__"): np.stack(v) for k, v in got.items()}
    np.savez(out, **arrays, tasks=np.array(sorted(tasks)), codebase_version=np.array(CODEBASE_VERSION),
             video_backend=np.array(ds.video_backend), fps=np.array(ds.fps),
             total_episodes=np.array(ds.meta.total_episodes))
    print(f"{root}: {len(ds)} frames read by LeRobotDataset {CODEBASE_VERSION} ({ds.video_backend})")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
