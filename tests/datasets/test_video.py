"""H.264 video files written and read back through PyAV, with clear errors for bad files."""

import numpy as np
import pytest
from h2r.datasets.video import VideoError, read_video, video_info, write_video


def _frames(n=12, h=48, w=64):
    """A smooth colour gradient with a white square moving across it (video-like content)."""
    y, x = np.mgrid[0:h, 0:w]
    base = np.stack([255 * x / w, 255 * y / h, np.full((h, w), 90.0)], axis=-1).astype(np.uint8)
    frames = []
    for i in range(n):
        f = base.copy()
        f[10:22, 2 * i:2 * i + 12] = 255
        frames.append(f)
    return frames


def test_round_trip(tmp_path):
    frames = _frames()
    path = tmp_path / "v.mp4"
    assert write_video(path, frames, fps=15) == 12
    info = video_info(path)
    assert (info["width"], info["height"], round(info["fps"])) == (64, 48, 15)
    back = list(read_video(path))
    assert len(back) == 12 and back[0].shape == (48, 64, 3)
    assert np.abs(back[5].astype(int) - frames[5]).mean() < 4  # lossy, but the same picture
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_odd_sizes_are_padded(tmp_path):
    write_video(tmp_path / "odd.mp4", _frames(3, 33, 35), fps=10)
    assert next(read_video(tmp_path / "odd.mp4")).shape == (34, 36, 3)


def test_no_frames_writes_nothing(tmp_path):
    with pytest.raises(VideoError, match="no frames to write"):
        write_video(tmp_path / "empty.mp4", [], fps=15)
    assert list(tmp_path.iterdir()) == []


def test_unreadable_and_truncated(tmp_path):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    with pytest.raises(VideoError, match="junk.mp4"):
        list(read_video(junk))
    good = tmp_path / "good.mp4"
    write_video(good, _frames(30), fps=15)
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 3])
    with pytest.raises(VideoError, match="cut.mp4"):
        list(read_video(cut))
    with pytest.raises(VideoError, match="expected a video file, found nothing"):
        list(read_video(tmp_path / "missing.mp4"))

