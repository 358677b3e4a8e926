"""Human frames for training and conversion: demo datasets, videos, and folders of frames.

    seqs = open_sequences("data/demo/human")        # a rendered human-demos dataset: train split + random frames
    seqs = open_sequences("my_videos/")            # a folder of videos and/or of frame folders, one sequence each
    seqs = open_sequences("demo.mp4")              # one video
    seqs = open_sequences("frames/")               # one folder of frames (sorted by name)
    seqs[0].frame(3)                               # uint8 RGB [H, W, 3]

Every sequence is a run of consecutive frames, so pairs (t, t+1) for L_seq come from any of them. A frame folder
holding files that are not images is an error naming them: a stray file in a folder of frames is more likely
a mistake than something to skip silently.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from h2r.datasets import format as fmt
from h2r.datasets.depth import DEPTH_DIR, PNG_SCALE, DepthError, read_depth
from h2r.datasets.human_demos import read_manifest, sequence_dir
from h2r.datasets.images import read_image
from h2r.datasets.video import VIDEO_SUFFIXES, VideoError, read_video, video_info
from PIL import Image, UnidentifiedImageError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp", ".tif", ".tiff")
_IGNORED = (".ds_store", "thumbs.db")
DEFAULT_FPS = 15.0  # a folder of frames has no frame rate of its own; the renderer's


class Sequence:
    """Consecutive frames from a video file or a folder of images.

    A video is decoded into memory when the sequence is made (`decode=True`, for training: a broken file fails
    there and not mid-training), or streamed by `frames()` (`decode=False`, for conversion: only the header is
    read up front). `fps` is the video's frame rate, or the dataset's, or None for a folder of frames.
    """

    def __init__(self, name: str, source: Path, files: list[Path] | None = None, decode: bool = True,
                 fps: float | None = None):
        self.name, self.source = name, Path(source)
        # Depth frames aligned to these (datasets/depth.py: a folder of 16-bit PNGs or an array), where there are:
        # a demo folder's depth/, or `convert.py --depth`
        self.depth_source: Path | None = None
        self.depth_scale: float | None = None  # metres per PNG unit; None: the camera file's, else PNG_SCALE
        self._depth: np.ndarray | None = None  # the depth frames once read (`depth`)
        self._files = files
        self._frames: list[np.ndarray] | None = None
        self.fps = fps
        self._length = len(files) if files is not None else None
        if files:
            check_frame_sizes(files)
        if files is None:
            info = video_info(self.source)
            self.fps = fps or info["fps"] or None
            if info["variable_rate"] and not fps:
                lo, hi = info["variable_rate"]
                print(f"warning: {self.source}: a variable frame rate (frames {lo:.0f} to {hi:.0f} ms apart); it is "
                      f"read as {info['fps']:g} fps constant, so times follow frame order, not the video's time "
                      "stamps (convert it to a constant rate first, e.g. ffmpeg -i IN -vsync cfr OUT, or give --fps)",
                      file=sys.stderr)
            if decode:
                self._frames = list(read_video(self.source))
                self._length = len(self._frames)
            else:
                self._length = info["frames"]
                if self._length == 0:
                    raise VideoError(f"{self.source}: the video has no frames")

    @classmethod
    def from_frames(cls, name: str, frames: list[np.ndarray], fps: float | None = None,
                    depth: np.ndarray | None = None) -> Sequence:
        """A sequence of frames already in memory, with their depth frames [N, H, W] metres where given."""
        seq = cls(name, Path(name), files=[], fps=fps)  # not a video: is_video is False
        seq._frames, seq._length = list(frames), len(frames)
        if depth is not None:
            if len(depth) != len(frames):
                raise DepthError(f"{name}: {len(depth)} depth frames for {len(frames)} colour frames")
            seq._depth, seq.depth_source = np.asarray(depth, np.float32), Path(f"{name} (depth in memory)")
        return seq

    @property
    def is_video(self) -> bool:
        return self._files is None

    def __len__(self) -> int:
        """The number of frames (for a streamed video: what its header lists, 0 when it lists none)."""
        return self._length or 0

    def frame(self, i: int) -> np.ndarray:
        if self._frames is not None:
            return self._frames[i]
        if self._files is None:
            raise TypeError(f"{self.source}: a streamed video has no random access; iterate frames()")
        return read_image(self._files[i])

    def depth(self, i: int | None = None, scale: float | None = None) -> np.ndarray:
        """The depth frames aligned to this sequence (`depth_source`), float32 metres, holes NaN: frame `i` [H, W],
        or all of them [N, H, W] when `i` is None; read whole and checked against the frames' count and size once
        (datasets.depth.read_depth), in units of `depth_scale`, else `scale`, else millimetres."""
        if self.depth_source is None:
            raise DepthError(f"{self.source}: no depth frames for this sequence (a demo rendered with --depth=true "
                             "has its depth/; for a video give convert.py --depth)")
        if self._depth is None:
            first = self.frame(0) if self._frames is not None or self._files else next(iter(self.frames()))
            units = self.depth_scale or scale or PNG_SCALE
            self._depth = read_depth(self.depth_source, len(self) or None, (first.shape[1], first.shape[0]), units)
        return self._depth if i is None else self._depth[i]

    def frames(self) -> Iterator[np.ndarray]:
        """Every frame in order, uint8 RGB [H, W, 3]."""
        if self._frames is not None:
            yield from self._frames
        elif self._files is None:
            yield from read_video(self.source)
        else:
            for f in self._files:
                yield read_image(f)


def check_frame_sizes(files: list[Path]) -> tuple[int, int]:
    """Every frame of a folder has the first one's size (read from the headers only); returns it (W, H). A frame of
    another size, or a file that is not a readable image, is an error naming it."""

    first = None
    for f in files:
        try:
            with Image.open(f) as im:
                size = im.size
        except (UnidentifiedImageError, OSError) as exc:
            raise fmt.DatasetFormatError(f"{f}: not a readable image ({exc})") from exc
        if first is None:
            first = size
        elif size != first:
            raise fmt.DatasetFormatError(f"{f}: a frame of {size[0]}x{size[1]} px in a sequence whose first frame "
                                         f"({files[0].name}) is {first[0]}x{first[1]}; the frames of one sequence "
                                         "must share a size")
    return first


def image_files(folder: Path) -> list[Path]:
    """The images of a frame folder, sorted by name; any other file is an error that names it."""
    files, others = [], []
    for p in sorted(Path(folder).iterdir()):
        if p.is_dir() or p.name.startswith(".") or p.name.lower() in _IGNORED:
            continue
        (files if p.suffix.lower() in IMAGE_SUFFIXES else others).append(p)
    if others:
        shown = ", ".join(p.name for p in others[:3]) + (" ..." if len(others) > 3 else "")
        raise fmt.DatasetFormatError(
            f"{folder}: expected only image files ({', '.join(IMAGE_SUFFIXES)}), found {len(others)} other "
            f"file(s): {shown}")
    return files


def _demo_sequences(root: Path, split: str, random_frames: bool) -> list[Sequence]:
    manifest = read_manifest(root)
    names = list(manifest["splits"][split]) if split != "all" else [d["name"] for d in manifest["demos"]]
    if random_frames:
        names += [r["name"] for r in manifest["random"]]
    fps = manifest.get("fps")
    out = []
    for name in names:
        d = sequence_dir(root, name) / fmt.RGB_DIR
        if not d.is_dir():
            raise fmt.DatasetFormatError(f"{d}: listed in {root / fmt.MANIFEST} but missing")
        seq = Sequence(name, d, image_files(d), fps=fps)
        if (sequence_dir(root, name) / DEPTH_DIR).is_dir():
            seq.depth_source = sequence_dir(root, name) / DEPTH_DIR
        out.append(seq)
    return out


def open_sequences(path: str | Path, split: str = "train", random_frames: bool = True,
                   decode: bool = True) -> list[Sequence]:
    """The human sequences under `path` (see the module docstring); `split`/`random_frames` apply to datasets,
    `decode=False` streams videos instead of decoding them here (see `Sequence`)."""
    path = Path(path)
    if not path.exists():
        raise fmt.DatasetFormatError(f"{path}: expected human frames (a demos dataset, videos or frame folders), "
                                     "found nothing")
    if path.is_file():
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise VideoError(f"{path}: expected a video ({', '.join(VIDEO_SUFFIXES)}), found '{path.suffix}'")
        return [Sequence(path.stem, path, decode=decode)]
    if (path / fmt.MANIFEST).is_file():
        return _demo_sequences(path, split, random_frames)
    videos = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES)
    folders = sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith("."))
    if videos or folders:
        seqs = [Sequence(p.stem, p, decode=decode) for p in videos]
        seqs += [Sequence(p.name, p, image_files(p)) for p in folders]
    else:
        seqs = [Sequence(path.name, path, image_files(path))]
    empty = [s.source for s in seqs if not s.is_video and len(s) == 0]
    if empty or not seqs:
        raise fmt.DatasetFormatError(f"{empty[0] if empty else path}: expected frames, found none")
    return seqs
