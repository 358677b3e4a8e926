import shutil

import numpy as np
import pytest
import torch
from h2r.datasets import format as fmt
from h2r.datasets.robot_frames import RobotFrames


@pytest.fixture
def copy(tmp_path, tiny_dataset):
    out = tmp_path / "ds"
    shutil.copytree(tiny_dataset, out)
    return out


def test_items_have_image_joints_mask_and_meta(tiny_dataset):
    ds = RobotFrames(tiny_dataset)
    assert len(ds) == 40
    item = ds[13]
    assert item["image"].shape == (3, 32, 32) and item["image"].dtype == torch.float32
    assert 0.0 <= item["image"].min() and item["image"].max() <= 1.0
    assert item["joints"].shape == (6,) and ((item["joints"] >= 0) & (item["joints"] <= 1)).all()
    assert item["mask"].shape == (1, 32, 32) and set(item["mask"].unique().tolist()) <= {0.0, 1.0}
    assert item["meta"]["frame_index"] == 13 and item["meta"]["episode"] == 1
    assert item["meta"]["frame_in_episode"] == 3
    assert ds.joint_bank.shape == (40, 6)
    space = ds.joint_space()  # the limits the labels were normalised with: the radians map back onto them
    assert list(space.names) == ds.joint_names
    assert np.allclose(space.normalize(ds.labels["joints_rad"]), ds.labels["joints_norm"], atol=1e-5)


def test_missing_image_names_the_file(copy):
    (copy / "shards/shard_00000/rgb/000004.png").unlink()
    with pytest.raises(fmt.DatasetFormatError, match="000004.png: expected an image file"):
        RobotFrames(copy)[4]


def test_non_image_names_the_file(copy):
    (copy / "shards/shard_00001/rgb/000021.png").write_text("hello")
    with pytest.raises(fmt.DatasetFormatError, match="000021.png: not a readable image"):
        RobotFrames(copy)[21]


def _rewrite_labels(path, **changes):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    np.savez(path, **arrays)


def test_wrong_joint_count(copy):
    path = copy / "shards/shard_00000/labels.npz"
    _rewrite_labels(path, joints_norm=np.zeros((20, 5)))
    with pytest.raises(fmt.DatasetFormatError, match=r"labels.npz: 'joints_norm' should be \[20, 6\]"):
        RobotFrames(copy)


def test_expected_joints_mismatch(tiny_dataset):
    with pytest.raises(fmt.DatasetFormatError, match="expected 7 joints"):
        RobotFrames(tiny_dataset, expected_joints=[f"j{i}" for i in range(7)])


def test_nan_joints(copy):
    path = copy / "shards/shard_00001/labels.npz"
    with np.load(path) as z:
        q = z["joints_rad"].copy()
    q[3, 2] = np.nan
    _rewrite_labels(path, joints_rad=q)
    with pytest.raises(fmt.DatasetFormatError, match="NaN.*frame 23"):
        RobotFrames(copy)


def test_missing_labels_and_manifest(copy):
    (copy / "shards/shard_00001/labels.npz").unlink()
    with pytest.raises(fmt.DatasetFormatError, match="shard_00001/labels.npz: expected the shard's labels"):
        RobotFrames(copy)
    (copy / fmt.MANIFEST).unlink()
    with pytest.raises(fmt.DatasetFormatError, match="dataset.json: expected the manifest"):
        RobotFrames(copy)


def test_other_format_version(copy):
    import json

    m = json.loads((copy / fmt.MANIFEST).read_text())
    m["format_version"] = 7
    (copy / fmt.MANIFEST).write_text(json.dumps(m))
    with pytest.raises(fmt.DatasetFormatError, match="format_version 7"):
        RobotFrames(copy)
