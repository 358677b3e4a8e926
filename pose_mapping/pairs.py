"""Paired human-pose <-> robot-joint data for the CycleAutoencoder (Stanley, Tao, Zhang): representations, files.

Representations (the paper's):
- human (agent A): the shoulders, elbows and hands of both arms as unit vectors from the torso: 6 x 3 = 18 values;
- robot (agent B): each joint angle as a unit quaternion of the rotation about that joint's own axis,
  (w, x, y, z) = (cos q/2, 0, 0, sin q/2): 4 values per joint, 24 for the UR10.

The built-in set is made by the simulator (render/pose_pairs.py, `make_paired_dataset`): the UR10 follows a
predefined path and the synthetic person imitates it; its left arm idles (it carries no information, as a
person's idle arm would not).

Why the UR10 and not a two-armed robot: it is the robot of this project, so a trained model plugs straight into
the pipeline (a demo's keypoints -> a UR10 trajectory, scored like the image route). Inputs of other sizes
(`load_pairs`) get networks of the same tapered pattern.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from h2r.datasets.format import DatasetFormatError, read_npz, write_npz_atomic
from h2r.sim.skeleton import ARM_POINTS, KEYPOINTS


@dataclass
class PairedPoses:
    human: np.ndarray  # [N, Dh]
    robot: np.ndarray  # [N, Dr]
    reach: np.ndarray  # [N] distance of the (right) hand from the torso, metres (or any "how far" measure)
    source: str

    def __post_init__(self) -> None:
        validate(self.human, self.robot, self.reach, self.source)

    def __len__(self) -> int:
        return len(self.human)


def validate(human: np.ndarray, robot: np.ndarray, reach: np.ndarray, source: str) -> None:
    if human.ndim != 2 or robot.ndim != 2:
        raise DatasetFormatError(f"{source}: expected 2-D arrays [rows, values], found human {human.shape}, "
                                 f"robot {robot.shape}")
    if len(human) != len(robot) or len(reach) != len(human):
        raise DatasetFormatError(f"{source}: expected one robot row per human row, found {len(human)} human rows "
                                 f"and {len(robot)} robot rows" + (f" and {len(reach)} reach values"
                                                                   if len(reach) != len(human) else ""))
    for name, arr in (("human", human), ("robot", robot), ("reach", reach.reshape(-1, 1))):
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        if len(bad):
            raise DatasetFormatError(f"{source}: {len(bad)} {name} rows hold NaN or infinite values "
                                     f"(first: row {int(bad[0])})")
    if len(human) < 2:
        raise DatasetFormatError(f"{source}: expected at least 2 pairs, found {len(human)}")


def human_features(keypoints_3d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints [..., len(KEYPOINTS), 3] -> (unit vectors from the torso [..., 18], right-hand reach [...])."""
    kp = np.asarray(keypoints_3d, float)
    torso = kp[..., KEYPOINTS.index("torso"), :]
    vec = np.stack([kp[..., KEYPOINTS.index(k), :] - torso for k in ARM_POINTS], axis=-2)
    unit = vec / np.linalg.norm(vec, axis=-1, keepdims=True)
    reach = np.linalg.norm(vec[..., ARM_POINTS.index("right_hand"), :], axis=-1)
    return unit.reshape(*kp.shape[:-2], 3 * len(ARM_POINTS)), reach


def robot_features(q: np.ndarray) -> np.ndarray:
    """Joint angles [..., D] -> a unit quaternion (w, x, y, z) per joint about its own z axis [..., 4D]."""
    q = np.asarray(q, float)
    quat = np.zeros(q.shape + (4,))
    quat[..., 0], quat[..., 3] = np.cos(q / 2), np.sin(q / 2)
    return quat.reshape(*q.shape[:-1], 4 * q.shape[-1])


def robot_angles(features: np.ndarray) -> np.ndarray:
    """Inverse of robot_features for (possibly unnormalised) network outputs: [..., 4D] -> [..., D] radians."""
    f = np.asarray(features, float).reshape(*np.shape(features)[:-1], -1, 4)
    return 2 * np.arctan2(f[..., 3], f[..., 0])


def save_pairs(path: Path, data: PairedPoses) -> None:
    """The pairs as an .npz that `load_pairs` reads (written atomically)."""
    write_npz_atomic(path, human=data.human, robot=data.robot, reach=data.reach)


def load_pairs(path: str | Path) -> PairedPoses:
    """A user's paired data: NPZ with arrays `human` [N, Dh] and `robot` [N, Dr] (optional `reach` [N]), or CSV
    with one row per pair and columns named human_* and robot_* (optional `reach`). Without `reach`, the
    robustness split uses the norm of the human vector as its "how far" measure."""
    path = Path(path)
    if not path.is_file():
        raise DatasetFormatError(f"{path}: expected a paired-data file (.npz or .csv), found nothing")
    if path.suffix.lower() == ".npz":
        arrays = read_npz(path, "paired data", ("human", "robot"))
        human, robot = arrays["human"].astype(float), arrays["robot"].astype(float)
        reach = arrays["reach"].astype(float) if "reach" in arrays else None
    elif path.suffix.lower() == ".csv":
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
        if not rows:
            raise DatasetFormatError(f"{path}: the file is empty; expected a header row of human_*/robot_* columns")
        header = rows[0]
        hcols = [i for i, c in enumerate(header) if c.startswith("human")]
        rcols = [i for i, c in enumerate(header) if c.startswith("robot")]
        if not hcols or not rcols:
            raise DatasetFormatError(f"{path}: expected columns named human_* and robot_*, found {header}")
        try:
            values = np.array([[float(v) if v.strip() else np.nan for v in r] for r in rows[1:]], float)
        except ValueError as exc:
            raise DatasetFormatError(f"{path}: a value is not a number ({exc})") from exc
        if values.ndim != 2 or values.shape[1] != len(header):
            raise DatasetFormatError(f"{path}: every row must have {len(header)} values like the header")
        human, robot = values[:, hcols], values[:, rcols]
        reach = values[:, header.index("reach")] if "reach" in header else None
    else:
        raise DatasetFormatError(f"{path}: expected a .npz or .csv file, found '{path.suffix}'")
    if reach is None and human.ndim == 2:
        reach = np.linalg.norm(human, axis=1)
    return PairedPoses(human, robot, reach, str(path))
