"""A probe: the paper's translation, in silhouette space. A small CycleGAN learns robot silhouettes -> person
silhouettes (unpaired: the robot frames of `data/demo/robot` and the person's unlabelled train frames, both against
the empty scene, 64 px in the workspace crop). The silhouette reader R is then trained with the robot frames' joints
on the translated robot silhouettes, binarised (no faint hidden code survives a threshold), mixed with the robot's
own at share MIX, and scored on the reference renders, the test demos and the seed-1 demos (TCP cm, median and p90).
GEO > 0 adds a geometry loss: within a Gaussian window (3 px) around the TCP's pixel, the translation must keep the
robot's silhouette, so the person's hand is drawn where the gripper is (the TCP's pixel comes from the robot's own
labels). The same reader also reads the person's silhouettes translated to the robot's by F (R(F(x)), the paper's
R(G(x)) in silhouette space). Writes a picture of robot silhouettes, their translations, and the TCP marked
(runs/exp2/silhouette_cyclegan_SOURCE_GEO.png). SOURCE `stick`: the translation starts from the robot silhouettes
with the robot erased and a stick person drawn reaching its TCP (`bench/probes/stick_person.py`), so the geometry is a
person's already and the CycleGAN only has to make it look like one.

    .venv/bin/python bench/probes/silhouette_cyclegan.py [GAN_STEPS] [MIX] [SEED] [GEO] [robot|stick]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(gan_steps: int = 3000, mix: float = 0.5, seed: int = 0, geo: float = 0.0, source: str = "robot",
         reader_steps: int = 1500) -> None:
    import cv2
    import torch
    from torch import nn

    from bench.joint_ceiling import fit_reader, human_train_frames, probe_scene, reader_line, scored_sets
    from datasets.robot_frames import RobotFrames
    from datasets.transforms import Silhouette, silhouette_augment
    from evaluation.judge import Judge, to_input
    from render.camera import Camera
    from robot.ur_ik import tcp_position
    from translation.discriminator import PatchDiscriminator
    from translation.generator import ResnetGenerator

    torch.set_num_threads(2)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    scene, box, empty, base, offset = probe_scene()
    data = RobotFrames(ROOT / "data/demo/robot", load_masks=source == "stick")
    tcp = tcp_position(np.asarray(data.labels["joints_rad"]), base, offset)
    frames = np.stack([data.rgb(i) for i in range(len(data))])
    if source == "stick":  # the robot erased and a stick person drawn reaching its TCP (bench/probes/stick_person.py)
        from datasets.person_prior import StickPerson

        to_sil = Silhouette(empty)
        person_prior = StickPerson(Camera.from_config(scene.camera, frames.shape[1]),
                                   np.array([*scene.human.stand_position, 0.0]))
        drawn = []
        for i in range(len(data)):
            img = to_sil(frames[i])[..., 0].copy()
            img[np.asarray(data[i]["mask"][0]) > 0] = 0
            drawn.append(np.repeat(person_prior.draw(img, tcp[i], rng)[..., None], 3, -1))
        robot = to_input(np.stack(drawn), 64, box)[:, :1]
    else:
        robot = to_input(frames, 64, box, empty)[:, :1]
    person = to_input(human_train_frames(ROOT / "data/demo/human"), 64, box, empty)[:, :1]
    z_all = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    # Where the TCP is in each robot input (64 px crop), and a Gaussian window around it: with GEO > 0 the
    # translation must keep the robot's silhouette there, so that the person's hand is drawn where the gripper is.
    frame = frames.shape[1]
    uv = Camera.from_config(scene.camera, frame).project(tcp)
    top, left, side = box
    uv = (uv - [left * frame, top * frame]) * 64 / (side * frame)
    yy, xx = np.mgrid[0:64, 0:64]
    window = np.exp(-((xx[None] - uv[:, 0, None, None]) ** 2 + (yy[None] - uv[:, 1, None, None]) ** 2) / (2 * 3.0**2))
    window = torch.from_numpy(window.astype(np.float32))[:, None]

    def gen():
        return ResnetGenerator(1, 1, ngf=16, n_blocks=4)

    G, F = gen(), gen()  # G: robot -> person, F: person -> robot
    D_p, D_r = PatchDiscriminator(1, ndf=16, n_layers=3), PatchDiscriminator(1, ndf=16, n_layers=3)
    opt_g = torch.optim.Adam([*G.parameters(), *F.parameters()], lr=2e-4, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam([*D_p.parameters(), *D_r.parameters()], lr=2e-4, betas=(0.5, 0.999))
    mse = nn.functional.mse_loss
    t0 = time.perf_counter()
    for _ in range(gan_steps):
        ia = rng.integers(0, len(robot), 8)
        a = robot[ia]
        b = person[rng.integers(0, len(person), 8)]
        with torch.autocast("cpu", dtype=torch.bfloat16):
            fake_b, fake_a = G(a), F(b)
            pb, pa = D_p(fake_b), D_r(fake_a)
            loss_g = (mse(pb.float(), torch.ones_like(pb, dtype=torch.float32))
                      + mse(pa.float(), torch.ones_like(pa, dtype=torch.float32))
                      + 10 * ((F(fake_b).float() - a).abs().mean() + (G(fake_a).float() - b).abs().mean()))
            if geo > 0:
                w = window[ia]
                loss_g = loss_g + geo * (w * (fake_b.float() - a).abs()).sum() / w.sum()
        opt_g.zero_grad(set_to_none=True)
        loss_g.backward()
        opt_g.step()
        with torch.autocast("cpu", dtype=torch.bfloat16):
            loss_d = 0.0
            for D, real, fake in ((D_p, b, fake_b), (D_r, a, fake_a)):
                r, f = D(real).float(), D(fake.detach()).float()
                loss_d = loss_d + 0.5 * (mse(r, torch.ones_like(r)) + mse(f, torch.zeros_like(f)))
        opt_d.zero_grad(set_to_none=True)
        loss_d.backward()
        opt_d.step()
    gan_min = (time.perf_counter() - t0) / 60
    G.eval()
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        translated = torch.cat([G(robot[i:i + 64]).float() for i in range(0, len(robot), 64)])
    translated = torch.where(translated > 0, 1.0, -1.0)  # binarised: shape only
    pick = np.linspace(0, len(robot) - 1, 8).astype(int)
    grid = np.concatenate([np.concatenate([((t[0].numpy() + 1) * 127.5).astype(np.uint8) for t in rows[pick]], 1)
                           for rows in (robot, translated)], 0)
    grid = np.repeat(grid[..., None], 3, -1)
    for k, i in enumerate(pick):  # the TCP, red, on the translations
        u, v = int(round(uv[i, 0])) + 64 * k, int(round(uv[i, 1])) + 64
        grid[max(v - 1, 64):v + 2, max(u - 1, 0):u + 2] = (0, 0, 255)
    out = ROOT / f"runs/exp2/silhouette_cyclegan_{source}_{geo:g}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), cv2.resize(grid, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST))

    robot3, translated3 = robot.expand(-1, 3, -1, -1), translated.expand(-1, 3, -1, -1)

    def batch():
        idx = torch.from_numpy(rng.integers(0, len(robot), 32))
        use = torch.from_numpy(rng.random(32) < mix)[:, None, None, None]
        return silhouette_augment(torch.where(use, translated3[idx], robot3[idx]), 2, rng), z_all[idx]

    net = fit_reader(batch, z_all.shape[1], reader_steps)
    lo, hi = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    reader = Judge(net, 64, data.joint_names, lo, hi, box=box, background=empty)
    sets = scored_sets()
    line = reader_line(reader, sets, base, offset)
    # The other direction, the paper's R(G(x)) in silhouette space: the person's silhouettes translated to the robot's
    # by F, binarised, and read by the same reader.
    F.eval()
    as_robot = {}
    for name, (x, hand) in sets.items():
        with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
            fx = torch.cat([F(to_input(x[i:i + 64], 64, box, empty)[:, :1]).float() for i in range(0, len(x), 64)])
        fx = ((torch.where(fx > 0, 1.0, -1.0) + 1) * 127.5).to(torch.uint8).expand(-1, 3, -1, -1)
        as_robot[name] = (fx.permute(0, 2, 3, 1).contiguous().numpy(), hand)
    line_f = reader_line(Judge(net, 64, data.joint_names, lo, hi), as_robot, base, offset)
    print(f"silhouette CycleGAN from {source} {gan_steps} steps ({gan_min:.1f} min), geometry {geo}, mix {mix}, "
          f"seed {seed}: {line}; "
          f"{(time.perf_counter() - t0) / 60:.1f} min; reading F(x): {line_f}", flush=True)


if __name__ == "__main__":
    a = sys.argv[1:]
    main(int(a[0]) if a else 3000, float(a[1]) if len(a) > 1 else 0.5, int(a[2]) if len(a) > 2 else 0,
         float(a[3]) if len(a) > 3 else 0.0, a[4] if len(a) > 4 else "robot")
