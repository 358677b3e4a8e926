"""Reader of the human demonstrations written by `python -m render human-demos` (datasets/FORMAT.md).

    demos = HumanDemos("data/demo/human", split="train")           # frames of the training demos
    demos[0]  # {"image": [3,H,W] float in [0,1], "sequence": "demo_00003", "frame": 0}
    pairs = HumanDemos("data/demo/human", split="train", pairs=True)  # + "next_image" (frame t+1, for L_seq)
    frames = HumanDemos("data/demo/human", split="random")          # the random-motion frames
    truth = load_truth("data/demo/human", "demo_00004")               # ground truth: evaluation only

Training readers never touch the ground truth: `with_truth=True` (evaluation) adds the hand position, phase
and reference robot joints of each frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from h2r.datasets import format as fmt
from h2r.datasets.images import read_image
from torch.utils.data import Dataset

SPLITS = ("train", "test", "all", "random")
_TRUTH_REQUIRED = ("phase", "hand_position", "keypoints_2d", "keypoints_3d", "block_position")
_DEMO_TRUTH_REQUIRED = ("robot_joints_rad", "robot_joints_norm", "reachable")


def read_manifest(root: Path) -> dict:
    path = Path(root) / fmt.MANIFEST
    manifest = fmt.read_json(path, "manifest")
    fmt.check_version(manifest, path)
    if manifest.get("kind") != fmt.KIND_HUMAN_DEMOS:
        raise fmt.DatasetFormatError(f"{path}: expected kind '{fmt.KIND_HUMAN_DEMOS}', found {manifest.get('kind')!r}")
    # Every name is a folder of this dataset and, in conversion, of the output: none may point elsewhere.
    for key in ("demos", "random"):
        for i, entry in enumerate(manifest.get(key) or []):
            fmt.plain_name(entry.get("name") if isinstance(entry, dict) else entry, f"{key}[{i}].name", path)
    for split, names in (manifest.get("splits") or {}).items():
        for i, name in enumerate(names or []):
            fmt.plain_name(name, f"splits.{split}[{i}]", path)
    return manifest


def sequence_dir(root: Path, name: str) -> Path:
    return Path(root) / (fmt.DEMOS_DIR if name.startswith("demo_") else fmt.RANDOM_DIR) / name


def load_truth(root: str | Path, name: str) -> dict[str, np.ndarray]:
    """The ground-truth arrays of one sequence (validated: names, lengths, finite values)."""
    path = sequence_dir(Path(root), name) / fmt.TRUTH
    required = _TRUTH_REQUIRED + (_DEMO_TRUTH_REQUIRED if name.startswith("demo_") else ())
    truth = fmt.read_npz(path, f"the ground truth of '{name}'", required)
    n = len(truth["phase"])
    for k, v in truth.items():
        if len(v) != n:
            raise fmt.DatasetFormatError(f"{path}: array '{k}' has {len(v)} rows, expected {n} (one per frame)")
        if v.dtype.kind == "f" and not np.isfinite(v).all():
            raise fmt.DatasetFormatError(f"{path}: array '{k}' holds NaN or infinite values")
    return truth


class HumanDemos(Dataset):
    """Frames of the demos of one split (or of the random-motion sequences), optionally as (t, t+1) pairs."""

    def __init__(self, root: str | Path, split: str = "train", pairs: bool = False, with_truth: bool = False):
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, found '{split}'")
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        self.size = tuple(self.manifest["image_size"])[::-1]
        if split == "random":
            names = [r["name"] for r in self.manifest["random"]]
        elif split == "all":
            names = [d["name"] for d in self.manifest["demos"]]
        else:
            names = list(self.manifest["splits"][split])
        self.sequences = names
        self.pairs, self.with_truth = pairs, with_truth
        frames = {s["name"]: s["frames"] for s in self.manifest["demos"] + self.manifest["random"]}
        self.items: list[tuple[str, int]] = []
        for name in names:
            d = sequence_dir(self.root, name)
            if not (d / fmt.SEQUENCE_META).is_file():
                raise fmt.DatasetFormatError(f"{d}: listed in {self.root / fmt.MANIFEST} but missing")
            n = frames[name] - (1 if pairs else 0)
            self.items += [(name, i) for i in range(n)]
        self._truth: dict[str, dict] = {}

    def __len__(self) -> int:
        return len(self.items)

    def _image(self, name: str, i: int) -> torch.Tensor:
        img = read_image(sequence_dir(self.root, name) / fmt.RGB_DIR / fmt.frame_name(i), self.size)
        return torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1).float() / 255.0

    def __getitem__(self, index: int) -> dict:
        name, i = self.items[index]
        item = {"image": self._image(name, i), "sequence": name, "frame": i}
        if self.pairs:
            item["next_image"] = self._image(name, i + 1)
        if self.with_truth:
            if name not in self._truth:
                self._truth[name] = load_truth(self.root, name)
            t = self._truth[name]
            item["hand_position"] = torch.as_tensor(t["hand_position"][i], dtype=torch.float32)
            item["phase"] = int(t["phase"][i])
            if "robot_joints_norm" in t:
                item["robot_joints"] = torch.as_tensor(t["robot_joints_norm"][i], dtype=torch.float32)
                item["reachable"] = bool(t["reachable"][i])
        return item
