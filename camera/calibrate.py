"""Checkerboard calibration with OpenCV: the intrinsics and lens distortion from several photos of a board, and the
camera's pose in the robot's world frame from one photo of the board lying flat at a known place.

The board convention (`world_T_board`): the board lies flat and face up; its first inner corner (the one OpenCV
finds first, `cv2.findChessboardCorners` on the photo) is at `origin` (world metres); its first row of corners runs
along the direction `yaw` degrees from the robot's +x axis (towards +y for positive yaw), in the table's plane.
OpenCV's board frame has z into the board, so it points down: x = (cos yaw, sin yaw, 0), z = (0, 0, -1), y = z x x.
"""

from __future__ import annotations

import glob
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from h2r.datasets.camera_file import Calibration, CalibrationError
from h2r.datasets.images import write_png_atomic

CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)


@dataclass
class Intrinsics:
    K: np.ndarray
    distortion: np.ndarray
    width: int
    height: int
    rms_px: float  # OpenCV's RMS reprojection error over every corner of every used photo
    per_view_px: list[float]
    used: list[str]  # the photos whose board was found
    skipped: list[str]  # the photos without a whole board


def board_points(board: tuple[int, int], square: float) -> np.ndarray:
    """The inner corners [cols * rows, 3] in the board's frame (metres, z = 0), in OpenCV's order."""
    cols, rows = board
    grid = np.zeros((rows * cols, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return grid


def find_corners(image: np.ndarray, board: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners [N, 1, 2] of the board in a BGR or grey image, or None when it is not all seen."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    found, corners = cv2.findChessboardCorners(grey, board, cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return None
    return cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), CRITERIA).reshape(-1, 1, 2)


def read_image(path: str | Path) -> np.ndarray:
    image = cv2.imread(str(path))
    if image is None:
        raise CalibrationError(f"{path}: not a readable image (expected a photo of the checkerboard)")
    return image


def intrinsics(pattern: str, board: tuple[int, int], square: float, fix_aspect: bool = False) -> Intrinsics:
    """Calibrate from every photo matching `pattern` (a glob) in which the whole board is found."""
    paths = sorted(glob.glob(pattern))
    if not paths:
        raise CalibrationError(f"{pattern}: no photos match")
    obj, img, used, skipped, size = [], [], [], [], None
    for p in paths:
        image = read_image(p)
        if size is None:
            size = image.shape[1], image.shape[0]
        elif (image.shape[1], image.shape[0]) != size:
            raise CalibrationError(f"{p}: {image.shape[1]}x{image.shape[0]} pixels, the first photo is "
                                   f"{size[0]}x{size[1]}: calibrate one camera at one resolution")
        corners = find_corners(image, board)
        if corners is None:
            skipped.append(p)
            continue
        obj.append(board_points(board, square))
        img.append(corners)
        used.append(p)
    if len(used) < 3:
        raise CalibrationError(f"{pattern}: the whole {board[0]}x{board[1]} board (inner corners) was found in "
                               f"{len(used)} of {len(paths)} photos; calibration needs at least 3 (check --board: "
                               "inner corners per row x per column)")
    flags = cv2.CALIB_FIX_ASPECT_RATIO if fix_aspect else 0
    K0 = np.eye(3)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, size, K0, None, flags=flags)
    per_view = []
    for o, i, r, t in zip(obj, img, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - i.reshape(-1, 2)) ** 2, axis=-1)))))
    return Intrinsics(K, dist.reshape(-1), size[0], size[1], float(rms), per_view, used, skipped)


def world_T_board(origin: tuple[float, float, float], yaw_deg: float) -> np.ndarray:
    """The board's pose in the world for a board lying face up (module docstring)."""
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    x, z = np.array([c, s, 0.0]), np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = origin
    return T


def extrinsics(image_path: str | Path, K: np.ndarray, distortion: np.ndarray, board: tuple[int, int], square: float,
               origin: tuple[float, float, float], yaw_deg: float,
               annotated: Path | None = None) -> tuple[np.ndarray, float]:
    """(camera_T_world [4, 4], the RMS reprojection error in pixels of the board's corners) from one photo of the
    board at `origin` / `yaw_deg`. `annotated`: the photo written there with the corners found, the origin corner
    circled and the direction of its row drawn, to check that the board lies as `origin` and `yaw_deg` say."""
    image = read_image(image_path)
    corners = find_corners(image, board)
    if corners is None:
        raise CalibrationError(f"{image_path}: the whole {board[0]}x{board[1]} board was not found in the photo")
    obj = board_points(board, square)
    ok, r, t = cv2.solvePnP(obj, corners, K, distortion, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise CalibrationError(f"{image_path}: OpenCV could not solve for the board's pose")
    proj, _ = cv2.projectPoints(obj, r, t, K, distortion)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - corners.reshape(-1, 2)) ** 2, axis=-1))))
    if annotated is not None:
        shown = cv2.drawChessboardCorners(image.copy(), board, corners, True)
        a, b = (tuple(int(round(v)) for v in corners[k, 0]) for k in (0, 1))
        cv2.circle(shown, a, 12, (0, 0, 255), 3)
        cv2.arrowedLine(shown, a, tuple(int(round(2 * bb - aa)) for aa, bb in zip(a, b, strict=True)), (0, 0, 255), 3)
        write_png_atomic(Path(annotated), shown)  # encoded in memory, written whole or not at all (OSError)
    cam_T_board = np.eye(4)
    cam_T_board[:3, :3], cam_T_board[:3, 3] = cv2.Rodrigues(r)[0], t.reshape(3)
    return cam_T_board @ np.linalg.inv(world_T_board(origin, yaw_deg)), err


def calibration(intr: Intrinsics, camera_T_world: np.ndarray, stand: tuple[float, float], source: str) -> Calibration:
    return Calibration(intr.K, camera_T_world, intr.width, intr.height, stand, source,
                       tuple(float(v) for v in intr.distortion))
