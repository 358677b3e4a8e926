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


class VideoWriter:
    """An H.264 MP4 written frame by frame (RGB uint8 [H, W, 3]; odd sizes padded), under a temporary name until
    `close` renames it into place; `abort` (or an error inside `with`) removes it. `bytes` is the size of the
    video encoded so far, for writers that split at a size."""

    def __init__(self, path: Path, fps: float, crf: int = 18):
        self.path, self.fps, self.crf = Path(path), fps, crf
        self.tmp = self.path.with_name(f".{self.path.stem}.tmp-{os.getpid()}{self.path.suffix}")
        self.frames = 0
        self.bytes = 0  # the encoded video so far (the encoder holds a few frames back until it is closed)
        self._container = av.open(str(self.tmp), mode="w", format="mp4", options={"movflags": "+faststart"})
        self._stream = None

    def write(self, frame: np.ndarray) -> None:
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise VideoError(f"{self.path}: expected RGB frames [H, W, 3], found shape {frame.shape}")
        h, w = frame.shape[:2]
        if h % 2 or w % 2:  # yuv420p needs even sizes
            frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        if self._stream is None:
            self._stream = self._container.add_stream("libx264", rate=Fraction(self.fps).limit_denominator(1001))
            self._stream.width, self._stream.height = frame.shape[1], frame.shape[0]
            self._stream.pix_fmt = "yuv420p"
            self._stream.options = {"crf": str(self.crf), "preset": "veryfast"}
        for packet in self._stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
            self._mux(packet)
        self.frames += 1

    def _mux(self, packet) -> None:
        self.bytes += packet.size
        self._container.mux(packet)

    def close(self) -> int:
        """Finish the file and rename it into place; returns its number of frames."""
        try:
            if self._stream is None:
                raise VideoError(f"{self.path}: no frames to write")
            for packet in self._stream.encode():
                self._mux(packet)
            self._container.close()
            os.replace(self.tmp, self.path)
        except BaseException:
            self.abort()
            raise
        return self.frames

    def abort(self) -> None:
        try:
            self._container.close()
        except (av.error.FFmpegError, ValueError, OSError):
            pass  # the file is being removed: what closing it says no longer matters
        self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, kind, *rest) -> None:
        if kind is not None:
            self.abort()


def write_video(path: Path, frames: Iterable[np.ndarray], fps: float, crf: int = 18) -> int:
    """Write RGB uint8 frames [H, W, 3] as H.264 MP4; returns the number of frames. Odd sizes are padded."""
    with VideoWriter(path, fps, crf) as writer:
        for frame in frames:
            writer.write(frame)
        return writer.close()


# A video's frame rate is variable when more than VFR_SHARE of its frame intervals (the time stamps of its first
# VFR_PACKETS packets, sorted) lie more than VFR_TOLERANCE from their median: phone cameras drop and stretch
# frames; a constant-rate file's intervals are exact, or jitter by a time-base tick.
VFR_PACKETS = 3000
VFR_TOLERANCE = 0.25
VFR_SHARE = 0.02


def frame_intervals(container, stream, limit: int = VFR_PACKETS) -> np.ndarray:
    """The intervals (s) between the time stamps of the stream's first `limit` packets, in presentation order;
    read from the container without decoding."""
    pts = []
    for packet in container.demux(stream):
        if packet.pts is not None:
            pts.append(packet.pts)
        if len(pts) >= limit:
            break
    if len(pts) < 3 or stream.time_base is None:
        return np.zeros(0)
    return np.diff(np.sort(np.asarray(pts, np.float64))) * float(stream.time_base)


def variable_rate(intervals: np.ndarray) -> tuple[float, float] | None:
    """(shortest, longest) frame interval in ms when they say the rate is variable (VFR_TOLERANCE, VFR_SHARE), else
    None."""
    dt = intervals[intervals > 0]
    if len(dt) < 2:
        return None
    med = float(np.median(dt))
    off = np.abs(dt - med) > VFR_TOLERANCE * med
    return (1000 * float(dt.min()), 1000 * float(dt.max())) if off.mean() > VFR_SHARE else None


def video_info(path: Path) -> dict:
    """{"frames": N or None, "fps": float, "width", "height", "variable_rate": None or (shortest, longest) frame
    interval in ms} from the container's header and its packets' time stamps."""

    path = Path(path)
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise VideoError(f"{path}: the video has no frames (expected a video stream, found none)")
            s = container.streams.video[0]
            fps = float(s.average_rate) if s.average_rate else 0.0
            info = {"frames": s.frames or None, "fps": fps, "width": s.codec_context.width,
                    "height": s.codec_context.height}
            info["variable_rate"] = variable_rate(frame_intervals(container, s))
            return info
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
