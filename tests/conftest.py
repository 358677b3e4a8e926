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


# Human demos for tests: 64 px so that keypoints can be checked against the mask, short random sequences.
TINY_HUMAN = {"size": 64, "human": {"random_episode_frames": 6, "test_every": 2}}


def tiny_human_config(**human) -> RenderConfig:
    return from_dict(RenderConfig, {**TINY_HUMAN, "human": {**TINY_HUMAN["human"], **human}})


@pytest.fixture(scope="session")
def tiny_demos(tmp_path_factory) -> Path:
    from render.human_demos import render_human_demos

    out = tmp_path_factory.mktemp("human") / "demos"
    render_human_demos(tiny_human_config(), out, demos=2, random_frames=6, seed=5, workers=1, progress=False)
    return out
