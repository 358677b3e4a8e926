"""Reader of the joint-labelled robot dataset written by `python -m render robot` (datasets/FORMAT.md).

    ds = RobotFrames("data/robot")
    item = ds[0]  # {"image": [3,H,W] float in [0,1], "joints": [dof] float in [0,1], "mask": [1,H,W], "meta": {...}}

Everything is validated when it is read: the manifest (kind, format version, completeness), each shard's
labels (array names, lengths, joint count, NaN, range) and each image (readable, expected size). Errors name
the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from h2r.datasets import format as fmt
from h2r.datasets.depth import DEPTH_DIR, read_depth_frame
from h2r.datasets.images import read_image
from h2r.robot.joint_space import JointSpace
from torch.utils.data import Dataset

_REQUIRED = ("frame_index", "episode", "frame_in_episode", "env_setting", "joints_rad", "joints_norm",
             "ee_position", "ee_quaternion_xyzw")


class RobotFrames(Dataset):
    def __init__(self, root: str | Path, expected_joints: list[str] | None = None, load_masks: bool = True):
        self.root = Path(root)
        manifest_path = self.root / fmt.MANIFEST
        self.manifest = fmt.read_json(manifest_path, "manifest")
        fmt.check_version(self.manifest, manifest_path)
        if self.manifest.get("kind") != fmt.KIND_ROBOT_FRAMES:
            raise fmt.DatasetFormatError(
                f"{manifest_path}: expected kind '{fmt.KIND_ROBOT_FRAMES}', found {self.manifest.get('kind')!r}")
        if not self.manifest.get("complete"):
            raise fmt.DatasetFormatError(
                f"{manifest_path}: the dataset is incomplete ({len(self.manifest.get('shards', []))}/"
                f"{self.manifest.get('num_shards')} shards); finish rendering or run `python -m render merge`")
        self.joint_names = list(self.manifest["joints"]["names"])
        if expected_joints is not None and list(expected_joints) != self.joint_names:
            raise fmt.DatasetFormatError(
                f"{manifest_path}: expected {len(expected_joints)} joints {list(expected_joints)}, "
                f"the dataset has {len(self.joint_names)}: {self.joint_names}")
        self.size = tuple(self.manifest["image_size"])[::-1]  # (H, W)
        self.load_masks = load_masks
        self._files: list[Path] = []
        self._masks: list[np.ndarray] = []
        parts = {k: [] for k in _REQUIRED}
        for i, shard in enumerate(self.manifest["shards"]):
            fmt.plain_name(shard, f"shards[{i}]", manifest_path)  # a shard lies inside the dataset
            self._read_shard(self.root / fmt.SHARDS_DIR / shard, parts)
        self.labels = {k: np.concatenate(v) for k, v in parts.items()}
        if len(self._files) != self.manifest["frames"]:
            raise fmt.DatasetFormatError(
                f"{manifest_path}: expected {self.manifest['frames']} frames, the shards hold {len(self._files)}")

    def _read_shard(self, shard_dir: Path, parts: dict) -> None:
        path = shard_dir / fmt.LABELS
        arrays = fmt.read_npz(path, "the shard's labels", _REQUIRED)
        n = len(arrays["frame_index"])
        dof = len(self.joint_names)
        for key in ("joints_rad", "joints_norm"):
            a = arrays[key]
            if a.ndim != 2 or a.shape != (n, dof):
                raise fmt.DatasetFormatError(
                    f"{path}: '{key}' should be [{n}, {dof}] ({dof} joints), found {list(a.shape)}")
            if not np.isfinite(a).all():
                bad = int(np.argwhere(~np.isfinite(a))[0][0])
                raise fmt.DatasetFormatError(f"{path}: '{key}' holds NaN/inf (frame {int(arrays['frame_index'][bad])})")
        u = arrays["joints_norm"]
        if (u < -1e-6).any() or (u > 1 + 1e-6).any():
            raise fmt.DatasetFormatError(f"{path}: 'joints_norm' outside [0, 1] (min {u.min():.4f}, max {u.max():.4f})")
        for k in _REQUIRED:
            if len(arrays[k]) != n:
                raise fmt.DatasetFormatError(f"{path}: '{k}' has {len(arrays[k])} rows, expected {n}")
            a = arrays[k]
            if a.dtype.kind == "f" and not np.isfinite(a).all():  # every float label, not only the joints
                bad = int(np.argwhere(~np.isfinite(a.reshape(n, -1)))[0][0])
                raise fmt.DatasetFormatError(f"{path}: '{k}' holds NaN/inf (frame {int(arrays['frame_index'][bad])})")
            parts[k].append(a)
        if self.load_masks:
            mpath = shard_dir / fmt.MASKS
            if not mpath.is_file():
                raise fmt.DatasetFormatError(f"{mpath}: expected the shard's robot masks, found nothing")
            try:
                with np.load(mpath) as z:
                    masks = fmt.unpack_masks(z)
            except (OSError, ValueError, KeyError) as exc:
                raise fmt.DatasetFormatError(f"{mpath}: not a readable masks file ({exc})") from exc
            if masks.shape != (n, *self.size):
                raise fmt.DatasetFormatError(
                    f"{mpath}: expected masks of shape {[n, *self.size]}, found {list(masks.shape)}")
            self._masks.extend(masks)
        for idx in arrays["frame_index"]:
            self._files.append(shard_dir / fmt.RGB_DIR / fmt.frame_name(int(idx)))

    def __len__(self) -> int:
        return len(self._files)

    @property
    def files(self) -> list[Path]:
        """The image file of every frame, in frame order."""
        return list(self._files)

    @property
    def joint_bank(self) -> np.ndarray:
        """Every recorded normalised joint vector [N, dof]: the set J_Ag of L_real (paper Eq. 7)."""
        return self.labels["joints_norm"].astype(np.float32)

    def joint_space(self):
        """The joint limits the frames were normalised with (the manifest's), as a `robot.joint_space.JointSpace`."""

        joints = self.manifest["joints"]
        return JointSpace.from_limits(self.joint_names, list(zip(joints["lower"], joints["upper"], strict=True)))

    def rgb(self, i: int) -> np.ndarray:
        """Frame i as uint8 RGB [H, W, 3]."""
        return read_image(self._files[i], self.size)

    @property
    def has_depth(self) -> bool:
        """Whether the frames were rendered with their depth (`render robot --depth=true`)."""
        return bool(self.manifest.get("depth"))

    def depth(self, i: int) -> np.ndarray:
        """Frame i's depth, float32 [H, W] metres along the camera's axis (NaN where none), for a dataset rendered
        with `--depth=true`."""
        if not self.has_depth:
            raise fmt.DatasetFormatError(f"{self.root}: the frames were rendered without depth (render robot "
                                         "--depth=true writes it)")
        path = self._files[i].parent.parent / DEPTH_DIR / self._files[i].name
        return read_depth_frame(path, self.size[::-1])  # (width, height)

    def mask(self, i: int) -> np.ndarray:
        """Frame i's robot mask, bool [H, W] (the dataset opened with load_masks)."""
        if not self.load_masks:
            raise ValueError(f"{self.root}: the robot masks were not loaded (RobotFrames(..., load_masks=True))")
        return np.asarray(self._masks[i], bool)

    def __getitem__(self, i: int) -> dict:
        rgb_path = self._files[i]
        img = self.rgb(i)
        item = {
            "image": torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1).float() / 255.0,
            "joints": torch.from_numpy(self.labels["joints_norm"][i].astype(np.float32)),
            "meta": {
                "frame_index": int(self.labels["frame_index"][i]),
                "episode": int(self.labels["episode"][i]),
                "frame_in_episode": int(self.labels["frame_in_episode"][i]),
                "env_setting": int(self.labels["env_setting"][i]),
                "joints_rad": torch.from_numpy(self.labels["joints_rad"][i].astype(np.float32)),
                "ee_position": torch.from_numpy(self.labels["ee_position"][i].astype(np.float32)),
                "ee_quaternion_xyzw": torch.from_numpy(self.labels["ee_quaternion_xyzw"][i].astype(np.float32)),
                "path": str(rgb_path),
            },
        }
        if self.load_masks:
            item["mask"] = torch.from_numpy(self._masks[i]).unsqueeze(0).float()
        return item
