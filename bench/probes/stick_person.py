"""A probe: the silhouette reader R trained with a person drawn into the robot silhouettes, its hand at the robot's TCP
(`datasets.person_prior`: a prior with no human label in it; a person stands where the robot is mounted and reaches with
one arm). MODE `union` draws a whole stick person over the robot, `replace` erases the robot first (its mask),
`static_arm` erases the robot, lays the static body of an unlabelled train video of the person (the pixels set in at
least half its frames) and draws an arm alone (`datasets.person_prior.PersonPrior`, what `loss.robot_label_person`
trains J_E with); `lean` does the same with the trunk leant in from the hips as far as the hand needs
(`PersonPrior(lean=True)`, `loss.robot_label_person_trunk: lean`; the person's height told by the static body's top row;
`lean@REACH,DEG[,EXTRA[,BEYOND[,TWIST]]]`: an arm's reach of REACH times the height, at most DEG degrees of lean, 0.38
and 45 by default, up to EXTRA degrees more than the reach needs, the hand drawn on BEYOND m past the TCP, and the trunk
turned by up to TWIST degrees to bring the reaching shoulder forward, each 0 by default; lean+bones puts the elbow where
a person's upper arm and forearm meet instead of half-way, lean+round turns the trunk as a round body would, its width
kept, not as a flat cut-out (`PersonPrior(trunk="round")`), lean+filled draws a torso of a person's width along the
flat one (`trunk="filled"`), and lean+bones+round does both); MODE+reach draws the prior
only into frames whose TCP a standing person reaches within the lean's cap (P of all frames, as before); MODE+own takes
the static bodies from the scored videos themselves, unlabelled, instead of the train videos: what a prior fitted to the
video being converted would see); MODE:right (or :left) draws every arm from that shoulder instead of either. P is the
share of frames that get one (0: the plain reader of this loop). Trained on `data/demo/robot` at 64 px in the workspace
crop for 1,500 steps of batch 32 (training seed SEED), scored on the reference renders, the test demos and the seed-1
demos (TCP cm, median and p90); PICTURE saves eight of the training inputs. With --shape, nothing is trained: it prints
how the drawn silhouettes' shape (at J_E's input) compares with the person's unlabelled train frames and the robot's
(`silhouette_shape`), a check of the prior that needs no label. --steps sets the training steps; --tcp-z-max Z trains
only on the robot frames whose TCP is at most Z m high (what robot data rendered in a lower workspace box would give,
fewer frames); --robot DIR trains on other labelled robot data than `data/demo/robot`; --tcp-weight W adds the TCP
distance (metres, the differentiable forward kinematics) times W to the L1 on joints; --moving S draws a share S of the
prior's frames as a silhouette against the video's own median shows a person (`PersonPrior(moving=S)`, what `convert.py
--background median` gives J_E); --median also scores both demo sets so, each demo against its own median.

    .venv/bin/python bench/probes/stick_person.py MODE P [SEED] [PICTURE.png] [--steps N] [--tcp-z-max Z] [--robot DIR]
        [--tcp-weight W] [--moving S] [--median]
    .venv/bin/python bench/probes/stick_person.py MODE 1 --shape
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(mode: str, p_stick: float, seed: int = 0, picture: str | None = None, steps: int = 1500,
         tcp_z_max: float | None = None, robot: str = "data/demo/robot", tcp_weight: float = 0.0,
         moving: float = 0.0, median: bool = False) -> None:
    import torch

    from bench.joint_ceiling import fit_reader, median_sets, probe_scene, reader_line, scored_sets
    from datasets.person_prior import ARM_REACH, LEAN_MAX, PersonPrior, StickPerson, static_body
    from datasets.robot_frames import RobotFrames
    from datasets.sequences import open_sequences
    from datasets.transforms import Preprocess, Silhouette, silhouette_augment
    from evaluation.judge import Judge
    from render.camera import Camera
    from robot.ur_ik import tcp_position

    label = mode
    mode, reachable_only = (mode[:-len("+reach")], True) if mode.endswith("+reach") else (mode, False)
    mode, transductive = (mode[:-len("+own")], True) if mode.endswith("+own") else (mode, False)
    mode, _, shape = mode.partition("@")
    mode, _, arm = mode.partition(":")
    trunk = next((t for t in ("round", "filled") if mode.endswith("+" + t)), "flat")
    mode = mode[:-len("+" + trunk)] if trunk != "flat" else mode
    mode, bones = (mode[:-len("+bones")], True) if mode.endswith("+bones") else (mode, False)
    if mode not in ("union", "replace", "static_arm", "lean"):
        raise SystemExit(f"MODE is union, replace, static_arm or lean (:right or :left for one arm), found {mode!r}")
    torch.set_num_threads(2)
    scene, box, empty, base, offset = probe_scene()
    data = RobotFrames(ROOT / robot, load_masks=True)
    n = len(data)
    to_sil = Silhouette(empty)
    sil = np.stack([to_sil(data.rgb(i)) for i in range(n)])
    masks = np.stack([data.mask(i) for i in range(n)])
    tcp = tcp_position(np.asarray(data.labels["joints_rad"]), base, offset)
    z_all = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    pre = Preprocess(64, 64, box)
    rng = np.random.default_rng(seed)
    pool = np.arange(n)  # the frames training draws from
    if tcp_z_max is not None:  # as robot data rendered in a lower workspace box would be
        pool = np.flatnonzero(tcp[:, 2] <= tcp_z_max)
        print(f"{len(pool)} of {n} robot frames have the TCP at most {tcp_z_max} m high; training draws only those "
              f"(TCP height mean {tcp[pool, 2].mean():.3f} m against {tcp[:, 2].mean():.3f})", flush=True)
    camera, stand = Camera.from_config(scene.camera, sil.shape[1]), np.array([*scene.human.stand_position, 0.0])
    person = StickPerson(camera, stand, arm or "either")
    if mode in ("static_arm", "lean"):
        videos = open_sequences(ROOT / "data/demo/human", split="train", random_frames=False)
        if transductive:  # the videos to be read, unlabelled, as a user converting them has them
            from bench.joint_ceiling import SEED1

            videos = (open_sequences(ROOT / "data/demo/human", split="test", random_frames=False)
                      + open_sequences(ROOT / SEED1, split="all", random_frames=False))
        bodies = [static_body(np.stack([to_sil(s.frame(t))[..., 0] for t in range(len(s))])) for s in videos]
        reach, most, extra, beyond, twist = ARM_REACH, np.degrees(LEAN_MAX), 0.0, 0.0, 0.0
        if shape:
            reach, most, extra, beyond, twist = ([float(v) for v in shape.split(",")] + [0.0, 0.0, 0.0])[:5]
        prior = PersonPrior(bodies, camera, stand, arm or "either", lean=mode == "lean", reach=reach,
                            lean_max=np.radians(most), lean_extra=np.radians(extra), hand_beyond=beyond,
                            twist_max=np.radians(twist), elbow="bones" if bones else "midpoint",
                            trunk=trunk, moving=moving)

    reachable = np.ones(n, bool)
    if reachable_only:  # frames whose TCP a standing person of 1.75 m reaches with either arm within the lean's cap
        from datasets.person_prior import lean_in

        hip = stand + [0, 0, 0.53 * 1.75]
        arm = ARM_REACH * 1.75
        for i in range(n):
            reachable[i] = any(np.linalg.norm(hip + lean_in(hip, sh, tcp[i], arm) @ (sh - hip) - tcp[i]) <= arm
                               for sh in (stand + [0, 0.18, 1.41], stand + [0, -0.18, 1.41]))
        print(f"{reachable.mean():.0%} of the robot frames reachable; the prior draws only those", flush=True)

    def sample(i: int, r: np.random.Generator | None = None, force: bool = False) -> torch.Tensor:
        r = rng if r is None else r
        img = sil[i]
        if force or (r.random() < p_stick / reachable.mean() and reachable[i]):
            if mode in ("static_arm", "lean"):
                img = prior.frame(img, masks[i], tcp[i], r)
            else:
                img = img[..., 0].copy()
                if mode == "replace":
                    img[masks[i]] = 0
                img = np.repeat(person.draw(img, tcp[i], r)[..., None], 3, -1)
        return pre(img)

    if picture == "--shape":
        own = np.random.default_rng(99)
        people = [to_sil(q.frame(t)) for q in open_sequences(ROOT / "data/demo/human", split="train",
                                                             random_frames=False) for t in range(len(q))]
        rows = {"robot": [pre(sil[i]) for i in range(n)], label: [sample(i, own) for i in range(n)],
                "the person (train videos)": [pre(f) for f in people]}
        print(silhouette_shape(rows))
        return
    if picture:  # its own generator: the training draws are the same with or without a picture
        own = np.random.default_rng(99)
        save_picture(picture, sil, [sample(i, own, True) for i in range(0, 400, 50)], tcp, camera, pre, to_sil)

    def batch():
        idx = pool[rng.integers(0, len(pool), 32)]
        return silhouette_augment(torch.stack([sample(int(i)) for i in idx]), 2, rng), z_all[idx]

    torch.manual_seed(seed)
    t0 = time.perf_counter()
    fk = None
    if tcp_weight > 0:
        from robot.kinematics_torch import TcpKinematics

        fk = TcpKinematics(data.joint_space(), base, offset)
    net = fit_reader(batch, z_all.shape[1], steps, tcp=fk, tcp_weight=tcp_weight)
    lo, hi = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    reader = Judge(net, 64, data.joint_names, lo, hi, box=box, background=empty)
    line = reader_line(reader, scored_sets() | (median_sets() if median else {}), base, offset)
    extra = ((f", {steps} steps" if steps != 1500 else "")
             + (f", robot data {robot}" if robot != "data/demo/robot" else "")
             + (f", TCP z <= {tcp_z_max}" if tcp_z_max is not None else "")
             + (f", TCP loss {tcp_weight:g}" if tcp_weight > 0 else "")
             + (f", moving {moving:g}" if moving > 0 else ""))
    print(f"{label} {p_stick}{extra}, seed {seed}: {line}; {(time.perf_counter() - t0) / 60:.1f} min", flush=True)


def silhouette_shape(rows: dict) -> str:
    """A table of silhouette shape at J_E's input ([-1, 1] tensors [1, 64, 64] per row name): the share of pixels set,
    the top row set (where the head is), the width and height of what is set, each as median (IQR)."""
    out = ["| silhouettes | frames | pixels set, % | top row | width, px | height, px |", "|---|---|---|---|---|---|"]
    for name, xs in rows.items():
        m = np.stack([x[0].numpy() > 0 for x in xs])
        rows_set, cols_set = m.any(2), m.any(1)
        top = np.array([np.argmax(r) if r.any() else m.shape[1] for r in rows_set])
        height = rows_set.sum(1)
        width = np.array([(np.flatnonzero(c)[-1] - np.flatnonzero(c)[0] + 1) if c.any() else 0 for c in cols_set])

        def q(v):
            a, b, c = np.percentile(v, [25, 50, 75])
            return f"{b:.1f} ({a:.1f}-{c:.1f})"

        out.append(f"| {name} | {len(m)} | {q(100 * m.mean((1, 2)))} | {q(top)} | {q(width)} | {q(height)} |")
    return "\n".join(out)


def save_picture(path: str, sil, drawn, tcp, camera, pre, to_sil) -> None:
    """Three rows at J_E's input (64 px, 3x): robot silhouettes, the same frames as training drew them (the TCP in
    red), and the person's own silhouettes (test demos)."""
    from bench.joint_ceiling import frames_and_truth

    def tile(x, point=None):
        img = cv2.cvtColor(((x[0].numpy() + 1) * 127.5).astype(np.uint8), cv2.COLOR_GRAY2BGR)
        img = cv2.resize(img, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
        if point is not None:
            cv2.circle(img, tuple(int(3 * v) for v in point), 3, (0, 0, 255), -1)
        return img

    def crop_px(world, i):  # the TCP's pixel in J_E's 64 px input
        u, v = camera.project(world[None])[0]
        top, left, side = pre.square_pixels(*sil.shape[1:3])
        return (u - left) * 64 / side, (v - top) * 64 / side

    idx = list(range(0, 400, 50))
    people = frames_and_truth(ROOT / "data/demo/human", "test")[0]
    rows = [[tile(pre(sil[i]), crop_px(tcp[i], i)) for i in idx],
            [tile(d, crop_px(tcp[i], i)) for d, i in zip(drawn, idx, strict=True)],
            [tile(pre(to_sil(f))) for f in people[:: max(1, len(people) // 8)][:8]]]
    cv2.imwrite(path, np.concatenate([np.concatenate(r, 1) for r in rows], 0))


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mode")
    p.add_argument("p", type=float)
    p.add_argument("seed", nargs="?", type=int, default=0)
    p.add_argument("picture", nargs="?")
    p.add_argument("--shape", action="store_true", help="print the silhouettes' shape table; train nothing")
    p.add_argument("--steps", type=int, default=1500, help="training steps of batch 32 (default 1500)")
    p.add_argument("--tcp-z-max", type=float, help="train only on the robot frames whose TCP is at most this high (m)")
    p.add_argument("--robot", default="data/demo/robot", help="the labelled robot data (default data/demo/robot)")
    p.add_argument("--tcp-weight", type=float, default=0.0, help="weight of the TCP distance (m) in the loss")
    p.add_argument("--moving", type=float, default=0.0, help="share of the prior's frames drawn as against a median")
    p.add_argument("--median", action="store_true", help="also score each demo against its own median background")
    a = p.parse_args()
    main(a.mode, a.p, a.seed, "--shape" if a.shape else a.picture, a.steps, a.tcp_z_max, a.robot, a.tcp_weight,
         a.moving, a.median)
