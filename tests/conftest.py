"""Shared fixtures: tiny render configs and one small rendered dataset per test session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from render.config import RenderConfig
from typed_config import from_dict

TINY = {"size": 32, "shard_frames": 20, "motion": {"episode_frames": 10}}


def tiny_config(**extra) -> RenderConfig:
    data = {**TINY, **extra}
    data["motion"] = {**TINY["motion"], **extra.get("motion", {})}
    return from_dict(RenderConfig, data)


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    # Prepared URDFs go to a per-session cache so tests never depend on (or pollute) the user's cache.
    os.environ["H2R_CACHE"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    from render.robot_dataset import render_dataset

    out = tmp_path_factory.mktemp("robot") / "ds"
    render_dataset(tiny_config(), out, frames=40, seed=3, workers=1, progress=False)
    return out
