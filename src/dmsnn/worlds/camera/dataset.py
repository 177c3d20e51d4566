"""Babbling datasets on disk: one ``.npz``, versioned, written atomically, validated when read and written.

Format 2 (this version) per sample: ``theta`` (rad) and ``thetadot`` (rad/s) of the controlled
joints, ``xdot`` the camera-frame velocity of the filtered marker position (m/s, the task
dimensions), ``raw`` / ``filtered`` the marker's camera-frame position (m, task dimensions),
``time`` (s, the camera's clock), ``marker_px`` (u, v) and ``marker_m`` (x1, x2, depth) of the
unfiltered observation; ``enc_xdot`` (m/s) only when a camera rotation was given to the recorder.
Per dataset: ``lost_frames`` and ``intrinsics`` (width, height, fx, fy, cx, cy of the camera that
recorded it). Format 1 (dmsnn 0.3) lacks ``marker_px``, ``marker_m`` and ``intrinsics``: it still
trains, but targets and the camera rotation need format 2 (:func:`require_observations`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...archives import Member, read_checked_npz
from ...control.visual_servo import VisualServoSettings
from ...errors import ModelFileError
from ...outputs import atomic_write
from ...robots import make_robot

DATASET_VERSION = 2
READABLE_VERSIONS = (1, 2)
OBSERVATION_KEYS = ("marker_px", "marker_m", "intrinsics")  # new in format 2


LATER_CAMERA_KEYS = {"roll_deg": 0.0}  # camera keys added after format 2: left out of the meta at these values,
# so that recordings made before them still match a config that keeps them there


def _setup(cfg: Mapping[str, Any]) -> tuple[Any, ...]:
    """The setup a dataset was recorded with: robot, camera, vision. A robot's model file is named by its content
    (SHA-256), not its path, so that a recording still loads from another checkout or folder, and not once the file
    has changed."""
    camera = {k: v for k, v in cfg["camera"].items() if LATER_CAMERA_KEYS.get(k, object()) != v}
    robot = dict(cfg["robot"])
    if "file" in robot:
        robot["file"] = "sha256:" + hashlib.sha256(Path(robot["file"]).read_bytes()).hexdigest()
    return robot, camera, cfg["vision"]


def _meta(setup: tuple[Any, ...], version: int) -> str:
    """A dataset's ``meta``: its format version and :func:`_setup`."""
    return repr((version, *setup))


def _columns(cfg: Mapping[str, Any], version: int) -> dict[str, tuple[int, ...] | None]:
    """Per-sample trailing shape of each key (None: one value per sample)."""
    n_joints = make_robot(cfg["robot"]).n_joints
    dims = VisualServoSettings.from_config(cfg).dims
    columns: dict[str, tuple[int, ...] | None] = {
        "theta": (n_joints,),
        "thetadot": (n_joints,),
        "xdot": (dims,),
        "raw": (dims,),
        "filtered": (dims,),
        "time": None,
    }
    if version >= 2:
        columns |= {"marker_px": (2,), "marker_m": (3,)}
    return columns


def check_dataset(data: Mapping[str, np.ndarray], cfg: Mapping[str, Any], where: str, version: int) -> None:
    """ModelFileError naming ``where`` and the key if any array is missing, misshapen or not finite."""
    n = len(data["theta"]) if "theta" in data else 0
    columns = _columns(cfg, version)
    if "enc_xdot" in data:  # optional: recorded only with a known camera rotation
        columns["enc_xdot"] = columns["xdot"]
    shapes: dict[str, tuple[int, ...]] = {k: (n,) + (w or ()) for k, w in columns.items()}
    if version >= 2:
        shapes["intrinsics"] = (6,)
    for key, shape in shapes.items():
        arr = data.get(key)
        if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
            got = (
                "missing"
                if arr is None
                else f"shape {arr.shape}" + ("" if np.all(np.isfinite(arr)) else " with NaN/inf")
            )
            raise ModelFileError(f"{where}: {key} must be a finite array of shape {shape}, got {got}")
    if n == 0 or "lost_frames" not in data:
        raise ModelFileError(f"{where} holds no samples or no lost_frames count")


def save_dataset(path: str | Path, data: Mapping[str, np.ndarray], cfg: Mapping[str, Any]) -> Path:
    """Write a format-2 dataset recorded with ``cfg``'s robot, camera and vision settings (atomically)."""
    arrays = {k: np.asarray(v) for k, v in data.items() if k != "format_version"}
    check_dataset(arrays, cfg, f"babbling dataset for {path}", DATASET_VERSION)
    meta = np.frombuffer(_meta(_setup(cfg), DATASET_VERSION).encode(), dtype=np.uint8)
    return atomic_write(path, lambda fh: np.savez_compressed(fh, meta=meta, **arrays))


# what a dataset file may hold (every format), checked from the member headers before anything is read
DATASET_MEMBERS = dict.fromkeys(
    ("meta", "lost_frames", "theta", "thetadot", "xdot", "raw", "filtered", "time", "enc_xdot", *OBSERVATION_KEYS),
    Member(None, "biuf", "real numbers"),
)


def load_dataset(path: str | Path, cfg: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """A recorded babbling dataset, with ``format_version`` added; ModelFileError if it is missing, corrupt,
    of an unknown format, or recorded with another robot/camera/vision setup."""
    data = read_checked_npz(f"babbling dataset {path}", path, DATASET_MEMBERS, "a recording")
    meta = bytes(data.pop("meta", b"")).decode(errors="replace")
    setup = _setup(cfg)  # once: it may hash a model file
    version = next((v for v in READABLE_VERSIONS if meta == _meta(setup, v)), None)
    if version is None:
        if meta.startswith("(") and not any(meta.startswith(f"({v},") for v in READABLE_VERSIONS):
            raise ModelFileError(
                f"babbling dataset {path} has an unknown format (this dmsnn reads formats {list(READABLE_VERSIONS)})"
            )
        raise ModelFileError(f"babbling dataset {path} was recorded with another robot, camera or vision setup")
    check_dataset(data, cfg, f"babbling dataset {path}", version)
    data["format_version"] = np.array(version)
    return data


def consecutive_rows(time_s: np.ndarray, period_s: float) -> np.ndarray:
    """Indices k >= 1 whose frame followed row k - 1's within 0.5 to 2 sample periods (no lost frame between)."""
    gap = np.diff(np.asarray(time_s, float))
    return np.flatnonzero((gap >= 0.5 * period_s) & (gap <= 2.0 * period_s)) + 1


def require_observations(data: Mapping[str, np.ndarray], purpose: str) -> None:
    """ModelFileError unless ``data`` holds the marker observations of format 2 (``purpose`` names the user)."""
    if any(k not in data for k in OBSERVATION_KEYS):
        raise ModelFileError(
            f"this babbling dataset (format {int(data.get('format_version', 1))}) has no marker observations, which "
            f"{purpose} needs: record it again with `dmsnn babble CONFIG --out FILE` (format {DATASET_VERSION})"
        )
