"""The scene a conversion re-renders the robot in: a YAML file given, else the trajectory's own, else the
checkpoint's `render_config`, else the manifest of its robot dataset, else the defaults."""

from __future__ import annotations

from pathlib import Path

from h2r.datasets.format import dataset_scene
from h2r.sim.config import RenderConfig
from h2r.translation.checkpoint import Checkpoint

from h2r import typed_config


def scene_config(ckpt: Checkpoint | None, override: Path | None = None,
                 recorded: dict | None = None) -> tuple[RenderConfig, str]:
    """The render config for re-rendering, and where it came from: `override` (a YAML file), else `recorded` (a
    trajectory's scene), else the checkpoint's, else its robot dataset's manifest, else the defaults."""
    if override is not None:
        return typed_config.load(RenderConfig, override), str(override)
    if recorded is not None:
        return typed_config.from_dict(RenderConfig, recorded, "the trajectory's scene"), "the trajectory's scene"
    if ckpt is not None and ckpt.render_config is not None:
        return typed_config.from_dict(RenderConfig, ckpt.render_config, "the checkpoint's render_config"), \
            "the checkpoint's render_config"
    return dataset_scene(ckpt.robot_dataset if ckpt is not None else None)
