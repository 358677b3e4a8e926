"""Video files through PyAV (FFmpeg): H.264 MP4 that browsers play, and reading any container FFmpeg reads.

OpenCV's pip wheels cannot write H.264, and MPEG-4 part 2 (`mp4v`) does not play in browsers, so videos are
written with PyAV's bundled libx264 (yuv420p, +faststart so a browser can start playing before the end).
Writes go to a temporary name and are renamed into place.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")


class VideoError(ValueError):
    """A video that cannot be read or written: names the file (and the frame where it failed)."""


# Frame rates a video or trajectory may have: below a tenth of a frame a second the encoder keeps no rate (PyAV
# falls back to 24; a trajectory slowed 100x from 15 fps is at 0.15), above 1,000 a header that lies (a 90,000 fps
# AVI would resample a short demo into hundreds of thousands of frames).
FPS_RANGE = (0.1, 1000.0)


def check_fps(fps: float, where: str) -> float:
    """`fps` as a float within FPS_RANGE, else a ValueError naming `where` and the range."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        value = float("nan")
    lo, hi = FPS_RANGE
    if not (lo <= value <= hi):  # also NaN
        raise ValueError(f"{where}: expected a frame rate from {lo:g} to {hi:g} frames/s, found {fps!r}")
    return value


def write_video(path: Path, frames: Iterable[np.ndarray], fps: float, crf: int = 18) -> int:
    """Write RGB uint8 frames [H, W, 3] as H.264 MP4; returns the number of frames. Odd sizes are padded."""

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    n = 0
    try:
        with av.open(str(tmp), mode="w", format="mp4", options={"movflags": "+faststart"}) as container:
            stream = None
            for frame in frames:
                frame = np.ascontiguousarray(frame, dtype=np.uint8)
                if frame.ndim != 3 or frame.shape[2] != 3:
                    raise VideoError(f"{path}: expected RGB frames [H, W, 3], found shape {frame.shape}")
                h, w = frame.shape[:2]
                if h % 2 or w % 2:  # yuv420p needs even sizes
                    frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
                if stream is None:

                    stream = container.add_stream("libx264", rate=Fraction(fps).limit_denominator(1001))
                    stream.width, stream.height = frame.shape[1], frame.shape[0]
                    stream.pix_fmt = "yuv420p"
                    stream.options = {"crf": str(crf), "preset": "veryfast"}
                for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
                    container.mux(packet)
                n += 1
            if stream is None:
                raise VideoError(f"{path}: no frames to write")
            for packet in stream.encode():
                container.mux(packet)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return n


def video_info(path: Path) -> dict:
    """{"frames": N or None, "fps": float, "width", "height"} from the container's header."""

    path = Path(path)
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise VideoError(f"{path}: the video has no frames (expected a video stream, found none)")
            s = container.streams.video[0]
            fps = float(s.average_rate) if s.average_rate else 0.0
            return {"frames": s.frames or None, "fps": fps, "width": s.codec_context.width,
                    "height": s.codec_context.height}
    except av.error.FFmpegError as exc:
        raise VideoError(f"{path}: not a readable video ({exc})") from exc


def read_video(path: Path) -> Iterator[np.ndarray]:
    """RGB uint8 frames [H, W, 3] of the first video stream. Errors name the file and the frame index."""

    path = Path(path)
    if not path.is_file():
        raise VideoError(f"{path}: expected a video file, found nothing")
    index = 0
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise VideoError(f"{path}: the video has no frames (expected a video stream, found none)")
            listed = container.streams.video[0].frames or 0
            for frame in container.decode(video=0):
                yield frame.to_ndarray(format="rgb24")
                index += 1
    except av.error.FFmpegError as exc:
        raise VideoError(f"{path}: unreadable at frame {index} ({exc})") from exc
    if index == 0:
        raise VideoError(f"{path}: the video has no frames")
    if index < listed:  # the container's index promises more: the file was cut short
        raise VideoError(f"{path}: truncated: its header lists {listed} frames, the stream ends after frame "
                         f"{index - 1} (frame {index} is missing)")
