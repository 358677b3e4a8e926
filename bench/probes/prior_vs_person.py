"""A picture: the person prior against the person, where the hand works low at the table. Eight frames of the train
demos whose hand is at most Z m high (default 0.77: at the block); for each, the robot frame of `data/demo/robot`
whose TCP is nearest that hand, drawn as J_E's labelled silhouettes would be with the leaning prior, without and with
the trunk's twist (`loss.robot_label_person_twist`, TWIST degrees, default 30). Rows at J_E's input (64 px, 3x): the
person's own silhouettes (the hand in red), the leaning prior, the leaning prior with the twist, the robot's own
silhouettes (the TCP in red). With --median: the person's silhouettes, the same against the video's own median
(`convert.py --background median`), the prior with the twist, the same drawn as against a median
(`loss.robot_label_person_moving`), the robot's. The demos' hand positions only choose the frames of the picture;
nothing is trained.

    .venv/bin/python bench/probes/prior_vs_person.py OUT.png [--z-max Z] [--twist DEG] [--median]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(out: str, z_max: float = 0.77, twist: float = 30.0, median: bool = False) -> None:
    from bench.joint_ceiling import probe_scene
    from datasets.person_prior import PersonPrior, static_body
    from datasets.robot_frames import RobotFrames
    from datasets.sequences import open_sequences
    from datasets.transforms import Preprocess, Silhouette, median_background
    from evaluation.artifacts import load_demos
    from render.camera import Camera
    from robot.ur_ik import tcp_position

    scene, box, empty, base, offset = probe_scene()
    data = RobotFrames(ROOT / "data/demo/robot", load_masks=True)
    to_sil, pre = Silhouette(empty), Preprocess(64, 64, box)
    tcp = tcp_position(np.asarray(data.labels["joints_rad"]), base, offset)
    camera = Camera.from_config(scene.camera, data.size[0])
    stand = np.array([*scene.human.stand_position, 0.0])
    videos = open_sequences(ROOT / "data/demo/human", split="train", random_frames=False)
    bodies = [static_body(np.stack([to_sil(s.frame(t))[..., 0] for t in range(len(s))])) for s in videos]
    if median:  # the twisted prior, drawn as against the empty scene and as against the video's own median
        priors = [PersonPrior(bodies, camera, stand, lean=True, twist_max=np.radians(twist), moving=m) for m in (0, 1)]
    else:
        priors = [PersonPrior(bodies, camera, stand, lean=True, twist_max=np.radians(a)) for a in (0.0, twist)]
    demos = load_demos(ROOT / "data/demo/human", "train")[0]
    low = [(d, t) for d in demos for t in range(len(d.frames)) if d.truth["hand_position"][t][2] <= z_max]
    if len(low) < 8:
        raise SystemExit(f"expected at least 8 train-demo frames with the hand at most {z_max} m high, "
                         f"found {len(low)}")
    pick = [low[i] for i in np.random.default_rng(0).choice(len(low), 8, replace=False)]
    top, left, side = pre.square_pixels(*data.size)

    def tile(x, world=None):
        img = cv2.cvtColor(((x[0].numpy() + 1) * 127.5).astype(np.uint8), cv2.COLOR_GRAY2BGR)
        img = cv2.resize(img, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
        if world is not None:
            u, v = camera.project(np.asarray(world, float)[None])[0]
            cv2.circle(img, (int(3 * (u - left) * 64 / side), int(3 * (v - top) * 64 / side)), 3, (0, 0, 255), -1)
        return img

    rows = [[] for _ in range(5 if median else 4)]
    for d, t in pick:
        hand = d.truth["hand_position"][t]
        i = int(np.argmin(np.linalg.norm(tcp - hand, axis=1)))
        rows[0].append(tile(pre(to_sil(d.frames[t])), hand))
        if median:
            rows[1].append(tile(pre(Silhouette(median_background(iter(d.frames), len(d.frames)))(d.frames[t])), hand))
        for row, prior in zip(rows[-3:-1], priors, strict=True):  # the same draw for both, but for what differs
            row.append(tile(pre(prior.frame(to_sil(data.rgb(i)), data.mask(i), tcp[i], np.random.default_rng(i)))))
        rows[-1].append(tile(pre(to_sil(data.rgb(i))), tcp[i]))
    cv2.imwrite(out, np.concatenate([np.concatenate(r, 1) for r in rows], 0))
    what = ("person / the same against its video's median / prior / the same as against a median" if median
            else f"person / leaning prior / with a {twist:g} degree twist")
    print(f"wrote {out}: {what} / robot, hands at most {z_max} m high")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--z-max", type=float, default=0.77)
    p.add_argument("--twist", type=float, default=30.0)
    p.add_argument("--median", action="store_true", help="the rows as against each video's own median instead")
    a = p.parse_args()
    main(a.out, a.z_max, a.twist, a.median)
