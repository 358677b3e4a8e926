"""A probe: the silhouette reader R trained with a stick person drawn into the robot silhouettes, its hand at the
robot's TCP (a prior with no human data in it: a person stands where the robot is mounted and reaches with one
arm). MODE `union` draws it over the robot, `replace` erases the robot first (its mask); P is the share of frames
that get one (0: the plain reader of this loop). Trained on `data/demo/robot` at 64 px in the workspace crop for
STEPS steps of batch 32, scored on the reference renders, the test demos and the seed-1 demos (TCP cm, median and
p90); PICTURE saves eight of the training inputs.

    .venv/bin/python bench/probes/stick_person.py MODE P [STEPS] [PICTURE.png]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


class StickPerson:
    """Draws a person of random height, lean and elbow bend as thick lines into a silhouette, reaching `hand`."""

    def __init__(self, camera, stand: np.ndarray, rng: np.random.Generator):
        self.cam, self.stand, self.rng = camera, stand, rng

    def _px_per_m(self, at: np.ndarray) -> float:
        a, b = self.cam.project(np.stack([at, at + [0, 0.1, 0]]))
        return float(np.linalg.norm(a - b) / 0.1)

    def draw(self, img: np.ndarray, hand: np.ndarray) -> np.ndarray:
        r = self.rng
        h = r.uniform(1.6, 1.88)
        c = self.stand + [r.uniform(-0.05, 0.05), r.uniform(-0.05, 0.05), 0]
        scale = self._px_per_m(c + [0, 0, 1.0])
        side = r.choice([-1, 1]) * 0.18 * h / 1.75
        hip, neck = c + [0, 0, 0.53 * h], c + [0, 0, 0.82 * h]
        neck = neck + r.uniform(0, 0.25) * (hand - neck) * [1, 1, 0]  # the torso leans towards the hand a little
        reach, other = neck + [0, side, -0.02], neck - [0, side, 0.02]
        elbow = 0.5 * (reach + hand) + [0, 0, -r.uniform(0, 0.15)]
        named = {"hip": hip, "neck": neck, "head": neck + [0, 0, 0.11 * h], "reach": reach, "other": other,
                 "elbow": elbow, "hand": hand, "foot_l": c + [0, 0.1, 0], "foot_r": c + [0, -0.1, 0],
                 "other_hand": other + [0.05, 0, -0.55 * h / 1.75]}
        uv = dict(zip(named, self.cam.project(np.stack(list(named.values()))), strict=True))

        def pt(k):
            return tuple(int(round(v)) for v in uv[k])

        def width(m):
            return max(1, int(round(m * scale)))

        for a, b, m in (("hip", "neck", 0.32), ("hip", "foot_l", 0.13), ("hip", "foot_r", 0.13),
                        ("other", "other_hand", 0.09), ("reach", "elbow", 0.09), ("elbow", "hand", 0.08)):
            cv2.line(img, pt(a), pt(b), 255, width(m))
        cv2.circle(img, pt("head"), width(0.1), 255, -1)
        return img


def main(mode: str, p_stick: float, steps: int = 1500, picture: str | None = None) -> None:
    import torch

    from bench.joint_ceiling import fit_reader, reader_line, scored_sets
    from conversion.robot import RobotStage, dataset_scene
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import Preprocess, Silhouette, silhouette_augment
    from evaluation.judge import Judge
    from render.camera import Camera, workspace_crop
    from robot.ur_ik import tcp_position

    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    box = workspace_crop(scene)
    with RobotStage(scene) as stage:
        empty, base, offset = stage.render_empty(), stage.base_pose(), stage.tcp_offset
    data = RobotFrames(ROOT / "data/demo/robot", load_masks=True)
    n = len(data)
    to_sil = Silhouette(empty)
    sil = np.stack([to_sil(data.rgb(i))[..., 0] for i in range(n)])
    masks = np.stack([np.asarray(data[i]["mask"][0]) for i in range(n)]) > 0
    tcp = tcp_position(np.asarray(data.labels["joints_rad"]), base, offset)
    z_all = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    pre = Preprocess(64, 64, box)
    rng = np.random.default_rng(0)
    person = StickPerson(Camera.from_config(scene.camera, sil.shape[1]),
                         np.array([*scene.human.stand_position, 0.0]), rng)

    def sample(i: int) -> torch.Tensor:
        img = sil[i].copy()
        if rng.random() < p_stick:
            if mode == "replace":
                img[masks[i]] = 0
            img = person.draw(img, tcp[i])
        return pre(np.repeat(img[..., None], 3, -1))

    if picture:
        grid = np.concatenate([((sample(i)[0].numpy() + 1) * 127.5).astype(np.uint8) for i in range(0, 400, 50)], 1)
        cv2.imwrite(picture, cv2.resize(grid, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST))
    def batch():
        idx = rng.integers(0, n, 32)
        return silhouette_augment(torch.stack([sample(int(i)) for i in idx]), 2, rng), z_all[idx]

    torch.manual_seed(0)
    t0 = time.perf_counter()
    net = fit_reader(batch, z_all.shape[1], steps)
    lo, hi = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    reader = Judge(net, 64, data.joint_names, lo, hi, box=box, background=empty)
    line = reader_line(reader, scored_sets(), base, offset)
    print(f"{mode} {p_stick} {steps} steps: {line}; {(time.perf_counter() - t0) / 60:.1f} min")


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else 1500,
         sys.argv[4] if len(sys.argv) > 4 else None)
