"""Human frames from videos, frame folders and demo datasets; the one preprocessing for training and conversion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from h2r.datasets.format import DatasetFormatError
from h2r.datasets.sequences import open_sequences
from h2r.datasets.transforms import Preprocess, to_uint8
from h2r.datasets.video import VideoError, write_video


def frames(n, h=48, w=64, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def test_videos_and_frame_folders_become_sequences(tmp_path):
    write_video(tmp_path / "a.mp4", frames(5), fps=15)
    (tmp_path / "b").mkdir()
    for i, f in enumerate(frames(3, seed=1)):
        cv2.imwrite(str(tmp_path / "b" / f"{i:03d}.png"), f[:, :, ::-1])
    seqs = open_sequences(tmp_path)
    assert [(s.name, len(s)) for s in seqs] == [("a", 5), ("b", 3)]
    assert seqs[1].frame(2).shape == (48, 64, 3)
    assert np.array_equal(seqs[1].frame(1), frames(3, seed=1)[1])  # PNG frames come back exactly, as RGB
    assert [len(s) for s in open_sequences(tmp_path / "a.mp4")] == [5]


def test_bad_human_inputs_name_the_file(tmp_path):
    (tmp_path / "f").mkdir()
    cv2.imwrite(str(tmp_path / "f" / "0.png"), frames(1)[0])
    (tmp_path / "f" / "notes.txt").write_text("not a frame")
    with pytest.raises(DatasetFormatError, match="notes.txt"):
        open_sequences(tmp_path / "f")
    (tmp_path / "broken.mp4").write_bytes(b"\x00" * 100)
    with pytest.raises(VideoError, match="broken.mp4"):
        open_sequences(tmp_path / "broken.mp4")
    with pytest.raises(DatasetFormatError, match="found nothing"):
        open_sequences(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetFormatError, match="found none"):
        open_sequences(tmp_path / "empty")


def test_demo_dataset_gives_train_split_and_random_frames(tiny_demos):
    from h2r.datasets.human_demos import read_manifest

    m = read_manifest(tiny_demos)
    names = [s.name for s in open_sequences(tiny_demos)]
    assert names == list(m["splits"]["train"]) + [r["name"] for r in m["random"]]
    assert not set(names) & set(m["splits"]["test"])


def test_preprocess_crops_square_resizes_and_scales():
    p = Preprocess(load_size=32, crop_size=32)
    img = np.zeros((40, 60, 3), np.uint8)
    img[:, 10:50] = 255  # the centre square is all white
    t = p(img)
    assert t.shape == (3, 32, 32) and float(t.min()) == 1.0
    assert np.array_equal(to_uint8(t), np.full((32, 32, 3), 255, np.uint8))
    rng = np.random.default_rng(0)
    crops = {tuple(Preprocess(36, 32)(np.arange(36 * 36 * 3, dtype=np.uint8).reshape(36, 36, 3) % 251, rng)
                   .flatten()[:3].tolist()) for _ in range(10)}
    assert len(crops) > 1  # training crops are random; without rng they are centred and fixed
    with pytest.raises(ValueError, match="RGB uint8"):
        p(np.zeros((4, 4), np.float32))
