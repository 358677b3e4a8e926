"""Make docs/robot_frames.png, the README picture: a frame, its robot mask, the same pose randomised.

    .venv/bin/python docs/make_readme_figure.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from render.robot_dataset import episode_settings  # noqa: E402
from sim.config import RenderConfig  # noqa: E402
from sim.robot_scene import RobotScene  # noqa: E402
from typed_config import load  # noqa: E402


def main() -> None:
    q = np.array([0.35, -1.1, 1.4, -1.6, -1.5, 0.2])
    tiles = []
    for name in ("default", "randomized"):
        cfg = load(RenderConfig, ROOT / "configs" / "render" / f"{name}.yaml", ["size=256"])
        with RobotScene(cfg) as scene:
            s = episode_settings(cfg, np.random.default_rng([7, 1]), 1)
            scene.scene.place_block(s["env_setting"])
            scene.scene.set_colors(s["table_color"], s["background_color"], s["floor_color"])
            scene.set_joints(q)
            rgb, mask = scene.render(s["camera"], s["light"])
        tiles.append(rgb)
        if name == "default":
            tiles.append(np.repeat(mask[:, :, None], 3, axis=2).astype(np.uint8) * 255)
    out = ROOT / "docs" / "robot_frames.png"
    cv2.imwrite(str(out), np.hstack(tiles)[:, :, ::-1])
    print(out)


if __name__ == "__main__":
    main()
