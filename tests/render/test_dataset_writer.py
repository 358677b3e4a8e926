import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from h2r.datasets import format as fmt
from h2r.render.robot_dataset import merge, render_dataset

from tests.conftest import tiny_config


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_seed_same_dataset_whatever_the_workers(tmp_path, tiny_dataset):
    two = tmp_path / "two"
    render_dataset(tiny_config(), two, frames=40, seed=3, workers=2, progress=False)
    assert _tree(two) == _tree(tiny_dataset)


def test_other_seed_other_frames(tmp_path, tiny_dataset):
    other = tmp_path / "other"
    render_dataset(tiny_config(), other, frames=40, seed=4, workers=1, progress=False)
    a = np.load(tiny_dataset / "shards/shard_00000/labels.npz")["joints_rad"]
    b = np.load(other / "shards/shard_00000/labels.npz")["joints_rad"]
    assert not np.allclose(a, b)


def test_shard_parts_merge_into_the_single_run(tmp_path, tiny_dataset):
    a, b = tmp_path / "a", tmp_path / "b"
    m0 = render_dataset(tiny_config(), a, frames=40, seed=3, workers=1, shard_part=(0, 2), progress=False)
    render_dataset(tiny_config(), b, frames=40, seed=3, workers=1, shard_part=(1, 2), progress=False)
    assert not m0["complete"] and m0["shards"] == ["shard_00000"]
    for d in (b / fmt.SHARDS_DIR).glob("shard_*"):
        shutil.copytree(d, a / fmt.SHARDS_DIR / d.name)
    assert merge(a)["complete"]
    assert _tree(a) == _tree(tiny_dataset)


def test_resume_skips_finished_shards_and_cleans_temporaries(tmp_path, tiny_dataset):
    out = tmp_path / "resume"
    shutil.copytree(tiny_dataset, out)
    shutil.rmtree(out / fmt.SHARDS_DIR / "shard_00001")
    stale = out / fmt.SHARDS_DIR / ".shard_00001.tmp-999"
    (stale / "rgb").mkdir(parents=True)
    before = (out / fmt.SHARDS_DIR / "shard_00000" / fmt.LABELS).stat().st_mtime_ns
    run = render_dataset(tiny_config(), out, frames=40, seed=3, workers=1, progress=False)["run"]
    assert run["rendered_frames"] == 20  # only the missing shard
    assert (out / fmt.SHARDS_DIR / "shard_00000" / fmt.LABELS).stat().st_mtime_ns == before
    assert not stale.exists()
    assert _tree(out) == _tree(tiny_dataset)


def test_other_settings_in_the_same_folder_are_refused(tmp_path, tiny_dataset):
    out = tmp_path / "mixed"
    shutil.copytree(tiny_dataset, out)
    with pytest.raises(fmt.DatasetFormatError, match="other settings"):
        render_dataset(tiny_config(), out, frames=40, seed=99, workers=1, progress=False)


def test_manifest_describes_the_dataset(tiny_dataset):
    m = json.loads((tiny_dataset / fmt.MANIFEST).read_text())
    assert m["format_version"] == fmt.FORMAT_VERSION and m["complete"]
    assert m["frames"] == 40 and m["num_shards"] == 2 and len(m["env_settings"]) == 6
    assert m["joints"]["names"][0] == "shoulder_pan_joint" and len(m["joints"]["lower"]) == 6
    labels = np.load(tiny_dataset / "shards/shard_00001/labels.npz")
    assert list(labels["frame_index"]) == list(range(20, 40))
    assert set(labels["env_setting"]) == {2, 3}  # episodes 2 and 3 -> settings 2 and 3
    assert (tiny_dataset / fmt.PREVIEW).is_file()
