"""A probe: how a joint-route checkpoint's J_E errs on people, on the built-in test demos and the seed-1 demos.

- the TCP error's mean offset (world xyz) and how much of it one constant per demo explains;
- the error in the image (pixels at 128 px) and in depth from the camera, and the slope of the depth J_E reads on the
  true depth (1: it follows the hand's depth; 0: it reads one depth whatever the person does);
- what the error would be with the true depth along J_E's own ray (an oracle, so the share the image position holds);
- test-time changes of J_E's silhouettes: 1 px thicker or thinner, shifted by 1 px, and their mean (test-time
  augmentation);
- J_E's readings stretched back out: each axis of the TCP scaled about J_E's mean reading of the person's unlabelled
  train frames to the spread of the robot data's TCP (`data/demo/robot`), as if the shrinkage were a scale error.

    .venv/bin/python bench/probes/error_structure.py runs/quick_joint/checkpoints/final.pt
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(path: str) -> None:
    import torch

    from bench.joint_ceiling import SEED1, frames_and_truth
    from conversion.inference import Translator
    from conversion.robot import RobotStage, dataset_scene
    from datasets.robot_frames import RobotFrames
    from evaluation.artifacts import load_demos
    from render.camera import Camera
    from robot.ur_ik import tcp_position

    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    cam, eye = Camera.from_config(scene.camera, 128), np.asarray(scene.camera.eye, float)
    model = Translator.load(path, device="cpu")
    if model.silhouette is None:
        raise SystemExit(f"{path}: this probe is for a J_E that reads silhouettes")
    lo, hi = model.joint_limits
    with RobotStage(scene) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
    robot = RobotFrames(ROOT / "data/demo/robot", load_masks=False)
    robot_spread = tcp_position(np.asarray(robot.labels["joints_rad"]), base, offset).std(0)
    train_frames = frames_and_truth(ROOT / "data/demo/human", "train")[0]  # the frames only, no labels
    read_train = np.concatenate([model.infer(train_frames[i:i + 64], images=False)["joints"]
                                 for i in range(0, len(train_frames), 64)])
    read_train = tcp_position(lo + read_train * (hi - lo), base, offset)
    centre, scale = read_train.mean(0), robot_spread / read_train.std(0)
    pool = torch.nn.functional.max_pool2d
    changes = {"as trained": lambda x: x, "1 px thicker": lambda x: pool(x, 3, 1, 1),
               "1 px thinner": lambda x: -pool(-x, 3, 1, 1)}
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        changes[f"shifted ({dx}, {dy}) px"] = lambda x, dx=dx, dy=dy: torch.roll(x, (dy, dx), (2, 3))
    for name, demos in (("test", load_demos(ROOT / "data/demo/human", "test")[0]),
                        ("seed 1", load_demos(ROOT / SEED1, "all")[0])):
        tcp = {k: [] for k in [*changes, "mean of all (TTA)"]}
        hand = []
        for d in demos:
            with torch.inference_mode():
                x = model.prepare(d.frames, silhouettes=True)
                z = {k: model.nets["J_E"](f(x), fp32_head=True).float().numpy() for k, f in changes.items()}
            z["mean of all (TTA)"] = np.mean(list(z.values()), axis=0)
            for k, v in z.items():
                tcp[k].append(tcp_position(lo + v * (hi - lo), base, offset))
            hand.append(d.truth["hand_position"])
        p, h = np.concatenate(tcp["as trained"]), np.concatenate(hand)
        err = p - h
        cm = lambda e: 100 * np.median(np.linalg.norm(e, axis=-1))  # noqa: E731
        per_demo = np.concatenate([e - e.mean(0) for e in np.split(err, np.cumsum([len(x) for x in hand])[:-1])])
        depth_p, depth_h = np.linalg.norm(p - eye, axis=1), np.linalg.norm(h - eye, axis=1)
        ray = (p - eye) / depth_p[:, None]
        print(f"{name}: median {cm(err):.1f} cm; mean offset xyz {np.round(100 * err.mean(0), 1)} cm "
              f"(the camera looks along {np.round(ray.mean(0), 2)}); "
              f"less the overall offset {cm(err - err.mean(0)):.1f}, "
              f"less each demo's {cm(per_demo):.1f} cm")
        px = np.linalg.norm(cam.project(p) - cam.project(h), axis=1)
        print(f"  image: median {np.median(px):.1f} px at 128 px; "
              f"depth: mean {100 * (depth_p - depth_h).mean():+.1f} cm, "
              f"median |error| {100 * np.median(np.abs(depth_p - depth_h)):.1f} cm, slope on the true depth "
              f"{np.polyfit(depth_h, depth_p, 1)[0]:.2f}; with the true depth on J_E's ray "
              f"{cm(eye + ray * depth_h[:, None] - h):.1f} cm")
        print("  test-time changes: " + ", ".join(f"{k} {cm(np.concatenate(v) - h):.1f}" for k, v in tcp.items()))
        print(f"  stretched to the robot data's spread (x{np.round(scale, 2)} per axis): "
              f"{cm(centre + (p - centre) * scale - h):.1f} cm", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
