"""The camera that filmed a demonstration, as the metric mapping needs it: intrinsics, extrinsics, image size,
and where the person stands.

Two sources, never the ground truth:
- a human-demos dataset: its manifest's render config (`camera` and `size`), the camera the frames were rendered
  with (`from_manifest`);
- a user's file (`from_file`): this project's camera file (`kind: h2r_camera`, what `python -m camera calibrate`
  writes), the look-at or calibrated form below (YAML or JSON), an OpenCV `cv2.FileStorage` calibration
  (`%YAML:1.0` with `camera_matrix` and `distortion_coefficients`, as OpenCV's calibration sample writes), or a ROS
  `camera_info` YAML (`camera_matrix` and `distortion_coefficients` as rows/cols/data). OpenCV and ROS files hold
  the intrinsics only: the camera's pose in the robot's frame comes with them as `camera_T_world` (or
  `world_T_camera`) and `stand_position` keys added to the file, or from `python -m camera calibrate --board-image`.
  The forms:

      # the render config's look-at form (configs/render/default.yaml, section camera)
      width: 1280
      height: 720
      eye: [2.1, -1.8, 1.9]          # camera position, world metres (z up)
      target: [0.4, 0.0, 1.0]        # a point it looks at
      up: [0, 0, 1]                  # optional, default z up
      fov_deg: 55.0                  # vertical field of view
      stand_position: [0.0, 0.0]     # optional: where the person stands on the floor (world x, y)

      # or the calibrated form (OpenCV's convention: x right, y down, z forward; pixels from the top-left corner)
      width: 1280
      height: 720
      K: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
      distortion: [k1, k2, p1, p2, k3]  # optional: OpenCV's lens distortion coefficients (4, 5, 8, 12 or 14)
      camera_T_world: [[...4 x 4...]]   # or world_T_camera
      stand_position: [0.0, 0.0]

Lens distortion is applied where pixels meet rays: `project` distorts, `backproject` undistorts the pixels first
(cv2.undistortPoints), so the estimators read keypoints off the frames as filmed.

The world frame is the robot's: z up, metres, the robot base (and by default the person) at the origin, the table
along +x. A file in any other frame would put the robot somewhere else; that is the point of calibrating.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import read_manifest
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig

from h2r import typed_config

_LOOK_AT = {"eye", "target", "up", "fov_deg"}
_MATRIX = {"K", "camera_T_world", "world_T_camera", "distortion"}
_COMMON = {"width", "height", "stand_position", "depth_scale"}
_OURS = {"kind", "format_version", "reprojection_error_px", "board"}  # what `python -m camera calibrate` adds
KIND, FORMAT_VERSION = "h2r_camera", 1
DISTORTION_SIZES = (4, 5, 8, 12, 14)  # the lengths OpenCV accepts


class CalibrationError(ValueError):
    """A camera file that cannot be used: names the file, what was expected and what was found."""


@dataclass(frozen=True)
class Calibration:
    K: np.ndarray  # [3, 3] intrinsics for an image of `width` x `height` pixels
    camera_T_world: np.ndarray  # [4, 4], OpenCV convention
    width: int
    height: int
    stand_position: tuple[float, float] = (0.0, 0.0)
    source: str = ""
    distortion: tuple[float, ...] = ()  # OpenCV's (k1, k2, p1, p2[, k3, ...]); () for none
    posed: bool = True  # False: intrinsics only (`from_file(..., need_pose=False)`); camera_T_world is then identity
    # metres per unit of this camera's depth frames (datasets/depth.py), aligned to its colour frames; None: not said
    depth_scale: float | None = None

    def for_image(self, width: int, height: int) -> Calibration:
        """The same camera for frames resized to `width` x `height` (the aspect ratio must be the file's)."""
        if (width, height) == (self.width, self.height):
            return self
        if abs(width / height - self.width / self.height) > 0.01:
            raise CalibrationError(f"{self.source}: the calibration is for {self.width}x{self.height} images, the "
                                   f"video's frames are {width}x{height} (another aspect ratio): give the camera "
                                   "of this video")
        s = np.diag([width / self.width, height / self.height, 1.0])
        # distortion acts on normalised coordinates, which resizing the image does not change
        return Calibration(s @ self.K, self.camera_T_world, width, height, self.stand_position, self.source,
                           self.distortion, self.posed, self.depth_scale)

    @property
    def eye(self) -> np.ndarray:
        R, t = self.camera_T_world[:3, :3], self.camera_T_world[:3, 3]
        return -R.T @ t

    def depth(self, world: np.ndarray) -> np.ndarray:
        """Camera z (metres along the optical axis) of world points [..., 3]."""
        R, t = self.camera_T_world[:3, :3], self.camera_T_world[:3, 3]
        return (np.asarray(world, float) @ R.T + t)[..., 2]

    def project(self, world: np.ndarray) -> np.ndarray:
        """Pixels (u, v) [..., 2] of world points [..., 3] (through the lens distortion, where there is one)."""
        R, t = self.camera_T_world[:3, :3], self.camera_T_world[:3, 3]
        cam = np.asarray(world, float) @ R.T + t
        if any(self.distortion):
            pts, _ = cv2.projectPoints(cam.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K,
                                       np.asarray(self.distortion, float))
            return pts.reshape(*cam.shape[:-1], 2)
        uvw = cam @ self.K.T
        return uvw[..., :2] / uvw[..., 2:3]

    def undistort(self, uv: np.ndarray) -> np.ndarray:
        """Pixels as an ideal pinhole camera with this K would see them (the identity without distortion)."""
        uv = np.asarray(uv, float)
        if not any(self.distortion):
            return uv
        flat = uv.reshape(-1, 1, 2)
        ok = np.isfinite(flat).all(-1)[:, 0]
        out = np.full_like(flat, np.nan)
        if ok.any():
            out[ok] = cv2.undistortPoints(flat[ok], self.K, np.asarray(self.distortion, float), P=self.K,
                                          criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12))
        return out.reshape(uv.shape)

    def backproject(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """World points [..., 3] at pixels `uv` [..., 2] (as filmed: undistorted first) and camera depths
        `depth` [...]."""
        uv = self.undistort(uv)
        rays = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], -1) @ np.linalg.inv(self.K).T
        cam = rays * np.asarray(depth, float)[..., None]
        R, t = self.camera_T_world[:3, :3], self.camera_T_world[:3, 3]
        return (cam - t) @ R  # R^T (cam - t), row-wise

    def to_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "K": self.K.tolist(),
                "camera_T_world": self.camera_T_world.tolist(), "stand_position": list(self.stand_position),
                "source": self.source, **({"distortion": list(self.distortion)} if any(self.distortion) else {})}


def render_settings(calib: Calibration) -> list[str]:
    """The render config settings (`--camera.eye=...`, ...) of the renderer's look-at camera that films as `calib`
    does: its centre square, since the renderer's images are square and every model reads the centre square of a
    frame. Refused where the renderer cannot match it: a principal point off the centre, or fx and fy apart (more
    than 1%). Lens distortion is not rendered: the renders are what the lens would show undistorted."""
    K, R = calib.K, calib.camera_T_world[:3, :3]
    if abs(K[0, 0] - K[1, 1]) > 0.01 * K[1, 1] or abs(K[0, 2] - calib.width / 2) > 0.01 * calib.width \
            or abs(K[1, 2] - calib.height / 2) > 0.01 * calib.height:
        raise CalibrationError(f"{calib.source}: the renderer's camera has square pixels and its principal point at "
                               f"the centre; this one has fx {K[0, 0]:.1f}, fy {K[1, 1]:.1f}, principal point "
                               f"({K[0, 2]:.1f}, {K[1, 2]:.1f}) in {calib.width}x{calib.height}")
    side = min(calib.width, calib.height)  # the centre square's vertical field of view
    fov = float(np.degrees(2 * np.arctan(side / 2 / K[1, 1])))
    eye = calib.eye
    forward, down = R[2], R[1]  # the camera's z and y axes, in the world
    vec = lambda v: "[" + ",".join(f"{float(x):.6g}" for x in v) + "]"  # noqa: E731
    return [f"--camera.eye={vec(eye)}", f"--camera.target={vec(eye + forward)}", f"--camera.up={vec(-down)}",
            f"--camera.fov_deg={fov:.6g}", f"--human.stand_position={vec(calib.stand_position)}"]


def write_file(calib: Calibration | None, path: Path, extra: dict | None = None,
               intrinsics: tuple[np.ndarray, np.ndarray, int, int] | None = None) -> Path:
    """This project's camera file (`kind: h2r_camera`, YAML), written atomically; `extra` adds keys of _OURS.
    With `calib` None, the intrinsics alone (K, distortion, width, height), which the metric route refuses until
    a pose is added."""
    K, dist, width, height = intrinsics if calib is None else (calib.K, calib.distortion, calib.width, calib.height)
    body = {"kind": KIND, "format_version": FORMAT_VERSION, "width": int(width), "height": int(height),
            "K": np.round(K, 6).tolist(), "distortion": [round(float(v), 9) for v in dist]}
    if calib is not None:
        body.update(camera_T_world=np.round(calib.camera_T_world, 9).tolist(),
                    stand_position=[float(v) for v in calib.stand_position])
        head = ("# A camera for h2r (datasets/camera_file.py): OpenCV's convention, the robot's world frame (z up, "
                "metres)")
    else:
        head = ("# Intrinsics only: add camera_T_world (python -m camera calibrate --board-image ...) before the "
                "metric route can use it")
    fmt.write_text_atomic(Path(path), head + "\n" + yaml.safe_dump({**body, **(extra or {})}, sort_keys=False))
    return Path(path)


def look_at(eye, target, up, fov_deg: float, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(K, camera_T_world) of a pinhole camera at `eye` looking at `target` (the renderer's camera, whose field of
    view is vertical; sim/camera.py)."""

    cam = Camera(tuple(map(float, eye)), tuple(map(float, target)), tuple(map(float, up)), float(fov_deg), 0.1, 8.0,
                 int(width), int(height))
    return cam.intrinsics(), cam.extrinsics()


def from_render_config(cfg, source: str) -> Calibration:
    """The camera of a render config (`sim.config.RenderConfig`), at its image size."""
    K, T = look_at(cfg.camera.eye, cfg.camera.target, cfg.camera.up, cfg.camera.fov_deg, cfg.size, cfg.size)
    return Calibration(K, T, cfg.size, cfg.size, tuple(map(float, cfg.human.stand_position)), source)


def from_manifest(root: str | Path) -> Calibration:
    """The camera a human-demos dataset was rendered with (its manifest's config)."""

    path = Path(root) / fmt.MANIFEST
    manifest = read_manifest(Path(root))
    if not isinstance(manifest.get("config"), dict):
        raise CalibrationError(f"{path}: expected the render config (key 'config') to take the camera from; "
                               "give --camera FILE")
    cfg = typed_config.from_dict(RenderConfig, manifest["config"], f"{path} (config)")
    if cfg.randomize.camera_position > 0 or cfg.randomize.camera_target > 0:
        source = f"{path} (config; the camera was randomised per sequence, this is its nominal pose)"
    else:
        source = f"{path} (config)"
    return from_render_config(cfg, source)


def _matrix(data: dict, key: str, shape: tuple[int, int], path: Path) -> np.ndarray:
    try:
        m = np.asarray(data[key], float)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{path}: '{key}' must be a {shape[0]}x{shape[1]} matrix of numbers, found "
                               f"{data[key]!r}") from exc
    if m.shape != shape:
        raise CalibrationError(f"{path}: '{key}' must be a finite {shape[0]}x{shape[1]} matrix, found shape "
                               f"{list(m.shape)}")
    _finite(m, key, path)
    return m


def _finite(values: np.ndarray, key: str, path: Path) -> None:
    """A CalibrationError naming the first value of `values` that is NaN or infinite, where one is."""
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        at = tuple(int(i) for i in bad[0])
        raise CalibrationError(f"{path}: '{key}' must hold finite numbers, found {values[at]} at "
                               f"{list(at) if len(at) > 1 else at[0]} ({len(bad)} such value(s) in all)")


def _vector(data: dict, key: str, n: int, path: Path) -> np.ndarray:
    try:
        v = np.asarray(data[key], float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{path}: '{key}' must be {n} numbers, found {data[key]!r}") from exc
    if v.shape != (n,) or not np.isfinite(v).all():
        raise CalibrationError(f"{path}: '{key}' must be {n} finite numbers, found {data[key]!r}")
    return v


MAX_FILE_BYTES = 1 << 20


class _PlainLoader(yaml.SafeLoader):
    """YAML without anchors and aliases: a camera file needs none, and aliases can expand a small file into
    gigabytes (a "billion laughs")."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.YAMLError(f"line {event.start_mark.line + 1}: anchors and aliases (&, *) are not read in a "
                                 "camera file")
        return super().compose_node(parent, index)


def _opencv_file(path: Path) -> dict:
    """An OpenCV `cv2.FileStorage` calibration (`%YAML:1.0`, `!!opencv-matrix`) as this module's keys; what OpenCV
    cannot parse (a file cut short, a matrix whose data does not fill its rows and cols) is a CalibrationError."""
    try:
        return _read_opencv(path)
    except cv2.error as exc:
        said = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise CalibrationError(f"{path}: OpenCV cannot read this calibration file ({said}); expected a whole "
                               "cv2.FileStorage YAML with camera_matrix as an !!opencv-matrix of rows x cols numbers"
                               ) from exc


def _read_opencv(path: Path) -> dict:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise CalibrationError(f"{path}: not a readable OpenCV FileStorage file")

        def node(*names):
            for name in names:
                n = fs.getNode(name)
                if not n.empty():
                    return n
            return None

        out: dict = {}
        for key, names in (("width", ("image_width", "width")), ("height", ("image_height", "height"))):
            n = node(*names)
            if n is not None:
                value = n.real()
                if not (n.isInt() or n.isReal()) or not float(value).is_integer():
                    shown = n.string() if n.isString() else value
                    raise CalibrationError(f"{path}: '{names[0]}' must be a whole number of pixels, found {shown!r}")
                out[key] = int(value)
        for key, names in (("K", ("camera_matrix", "K", "M1")), ("distortion", ("distortion_coefficients", "D1")),
                           ("camera_T_world", ("camera_T_world",)), ("world_T_camera", ("world_T_camera",))):
            n = node(*names)
            if n is not None:
                m = n.mat()
                if m is None:
                    raise CalibrationError(f"{path}: '{names[0]}' is not an !!opencv-matrix")
                out[key] = m.reshape(-1).tolist() if key == "distortion" else m.tolist()
        n = node("stand_position")
        if n is not None:
            out["stand_position"] = [n.at(i).real() for i in range(n.size())]
        n = node("depth_scale")
        if n is not None:
            out["depth_scale"] = n.real() if (n.isReal() or n.isInt()) else n.string()
        if "K" not in out:
            raise CalibrationError(f"{path}: an OpenCV calibration file without 'camera_matrix'")
        return out
    finally:
        fs.release()


def _ros_camera_info(data: dict, path: Path) -> dict:
    """A ROS `camera_info` YAML (camera_matrix / distortion_coefficients as rows, cols, data) as this module's keys."""
    def matrix(key, shape=None):
        m = data[key]
        if not isinstance(m, dict) or "data" not in m:
            raise CalibrationError(f"{path}: ROS camera_info '{key}' must hold rows, cols and data, found {m!r}")
        try:
            a = np.asarray(m["data"], float)
            return a.reshape(int(m.get("rows", 1)), int(m.get("cols", a.size))) if shape is None else a.reshape(shape)
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"{path}: ROS camera_info '{key}': {exc}") from exc

    if data.get("distortion_model", "plumb_bob") not in ("plumb_bob", "rational_polynomial"):
        raise CalibrationError(f"{path}: distortion_model {data['distortion_model']!r}; expected plumb_bob or "
                               "rational_polynomial (OpenCV's)")
    out = {"width": data.get("image_width"), "height": data.get("image_height"), "K": matrix("camera_matrix", (3, 3))
           .tolist()}
    if "distortion_coefficients" in data:
        out["distortion"] = matrix("distortion_coefficients").reshape(-1).tolist()
    for key in ("camera_T_world", "world_T_camera", "stand_position", "depth_scale"):
        if key in data:
            out[key] = data[key]
    return out


def from_file(path: str | Path, need_pose: bool = True) -> Calibration:
    """A camera file in any of the forms of the module docstring. `need_pose` False: a file of intrinsics only
    (an OpenCV or ROS calibration) is taken too, for what needs no camera pose (the body mapping's undistortion);
    its Calibration says `posed=False`."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: expected a camera file (YAML or JSON), found nothing")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise CalibrationError(f"{path}: {path.stat().st_size:,} bytes; a camera file is a few hundred bytes (at most "
                               f"{MAX_FILE_BYTES:,} are read)")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"{path}: not a text file (byte {exc.start} is not UTF-8); expected a camera file in "
                               "YAML or JSON") from exc
    if text.lstrip().startswith("%YAML:") or "!!opencv-matrix" in text:
        data = _opencv_file(path)
    else:
        try:
            data = json.loads(text) if path.suffix.lower() == ".json" else yaml.load(text, _PlainLoader)
        except (json.JSONDecodeError, yaml.YAMLError) as exc:
            raise CalibrationError(f"{path}: not valid {'JSON' if path.suffix.lower() == '.json' else 'YAML'}: "
                                   f"{str(exc).splitlines()[0]}") from exc
        if not isinstance(data, dict):
            raise CalibrationError(f"{path}: expected a mapping of camera keys, found {type(data).__name__}")
        if "camera_matrix" in data and "image_width" in data:  # ROS camera_info
            ros = {"camera_name", "image_width", "image_height", "camera_matrix", "distortion_model",
                   "distortion_coefficients", "rectification_matrix", "projection_matrix"}
            extra = sorted(set(data) - ros - {"camera_T_world", "world_T_camera", "stand_position", "depth_scale"})
            if extra:
                raise CalibrationError(f"{path}: unknown keys {extra} in a ROS camera_info file")
            data = _ros_camera_info(data, path)
    if data.get("kind", KIND) != KIND or data.get("format_version", FORMAT_VERSION) != FORMAT_VERSION:
        raise CalibrationError(f"{path}: kind {data.get('kind')!r} format_version {data.get('format_version')!r}; "
                               f"this version reads kind {KIND!r} format_version {FORMAT_VERSION}")
    data = {k: v for k, v in data.items() if k not in _OURS}
    unknown = sorted(set(data) - _LOOK_AT - _MATRIX - _COMMON)
    if unknown:
        raise CalibrationError(f"{path}: unknown keys {unknown}; expected {sorted(_COMMON)} with either "
                               f"{sorted(_LOOK_AT)} or K and camera_T_world (or world_T_camera)")
    for key in ("width", "height"):
        v = data.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise CalibrationError(f"{path}: '{key}' must be the image's size in pixels (a positive integer), "
                                   f"found {v!r}")
    width, height = data["width"], data["height"]
    stand = tuple(_vector(data, "stand_position", 2, path)) if "stand_position" in data else (0.0, 0.0)
    has_look, has_mat = bool(_LOOK_AT & set(data)), bool(_MATRIX & set(data))
    intrinsics_only = False
    if has_look == has_mat:
        raise CalibrationError(f"{path}: give the camera either as eye/target/fov_deg or as K with camera_T_world "
                               f"(or world_T_camera), found {'both' if has_look else 'neither'}")
    if has_look:
        missing = [k for k in ("eye", "target", "fov_deg") if k not in data]
        if missing:
            raise CalibrationError(f"{path}: the look-at form needs {missing}")
        eye, target = _vector(data, "eye", 3, path), _vector(data, "target", 3, path)
        up = _vector(data, "up", 3, path) if "up" in data else np.array([0.0, 0.0, 1.0])
        fov = data["fov_deg"]
        if not isinstance(fov, int | float) or not 1 < fov < 179:
            raise CalibrationError(f"{path}: 'fov_deg' must be the vertical field of view in degrees (1-179), "
                                   f"found {fov!r}")
        if np.linalg.norm(target - eye) < 1e-6 or np.linalg.norm(np.cross(target - eye, up)) < 1e-6:
            raise CalibrationError(f"{path}: 'eye' and 'target' must differ and the view must not be along 'up'")
        K, T = look_at(eye, target, up, float(fov), width, height)
    else:
        posed = bool({"camera_T_world", "world_T_camera"} & set(data))
        if "K" in data and not posed and not need_pose:
            data = {**data, "camera_T_world": np.eye(4).tolist()}  # no pose: identity, and `posed` says so
            intrinsics_only = True
        elif "K" in data and not posed:
            raise CalibrationError(f"{path}: holds the camera's intrinsics (K) but not where it is in the robot's "
                                   "frame: add exactly one of camera_T_world and world_T_camera (and stand_position), "
                                   "or make the file with `python -m camera calibrate ... --board-image PHOTO "
                                   "--board-origin X,Y,Z`")
        if "K" not in data or ("camera_T_world" in data) == ("world_T_camera" in data):
            raise CalibrationError(f"{path}: the calibrated form needs K and exactly one of camera_T_world and "
                                   "world_T_camera")
        K = _matrix(data, "K", (3, 3), path)
        if (K[0, 0] <= 0 or K[1, 1] <= 0 or abs(K[2, 2] - 1) > 1e-6 or np.any(K[2, :2] != 0) or K[1, 0] != 0
                or abs(K[0, 1]) > 0.1 * K[0, 0] or np.linalg.cond(K) > 1e8):
            raise CalibrationError(f"{path}: K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with positive focal "
                                   f"lengths and a skew s under a tenth of fx, found {K.tolist()}")
        key = "camera_T_world" if "camera_T_world" in data else "world_T_camera"
        T = _matrix(data, key, (4, 4), path)
        R = T[:3, :3]
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-4 or np.linalg.det(R) < 0 or np.abs(T[3] - [0, 0, 0, 1]).max():
            raise CalibrationError(f"{path}: '{key}' must be a rigid transform (a rotation and a translation, last "
                                   "row 0 0 0 1)")
        if key == "world_T_camera":
            T = np.linalg.inv(T)
    dist: tuple[float, ...] = ()
    if "distortion" in data and data["distortion"] is not None:
        d = data["distortion"]
        try:
            d = np.asarray(d, float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"{path}: 'distortion' must be OpenCV's coefficients (numbers), found "
                                   f"{d!r}") from exc
        if len(d) == 0 or not any(d):
            d = np.zeros(0)
        elif d.size not in DISTORTION_SIZES:
            raise CalibrationError(f"{path}: 'distortion' must be {DISTORTION_SIZES[0]}, 5, 8, 12 or 14 finite "
                                   f"numbers (k1, k2, p1, p2, k3, ...), found {d.size}")
        else:
            _finite(d, "distortion", path)
        dist = tuple(float(v) for v in d)
    depth_scale = data.get("depth_scale")
    if depth_scale is not None and (isinstance(depth_scale, bool) or not isinstance(depth_scale, int | float)
                                    or not np.isfinite(depth_scale) or depth_scale <= 0):
        raise CalibrationError(f"{path}: 'depth_scale' must be the metres per unit of the depth frames (above 0; "
                               f"0.001 for millimetres), found {depth_scale!r}")
    return Calibration(K, T, width, height, stand, str(path), dist, not intrinsics_only,
                       None if depth_scale is None else float(depth_scale))
