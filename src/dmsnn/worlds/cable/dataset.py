"""The cable world's babbling run on disk: one ``.npz``, versioned, written atomically, validated when read.

Per move: ``pose`` (m, m, rad) and ``features`` before it, ``dpose`` and ``dfeatures`` over it; per run ``dropped``
(moves left out for a snap, a failed settle or a lost contour) and ``meta``: the format version, the ``[cable]`` and
the feature settings it was recorded with. A run recorded with another object or other features is refused.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...archives import Member, read_checked_npz
from ...errors import ModelFileError
from ...outputs import atomic_write
from ...params import params_of
from ...settings import Cable
from .shape_servo import Babble

DATASET_VERSION = 1
FEATURE_KEYS = ("features", "harmonics", "points", "sensor")  # the [shape_servo] keys a recording depends on
MEMBERS = dict.fromkeys(("meta", "dropped", "pose", "features", "dpose", "dfeatures"), Member(None, "biuf", "numbers"))


def recording_meta(cfg: Mapping[str, Any]) -> str:
    """What a run was recorded with: the format version, the object and the features (JSON, keys sorted)."""
    shape = {k: cfg["shape_servo"][k] for k in FEATURE_KEYS}
    return json.dumps({"version": DATASET_VERSION, "cable": cfg["cable"], "features": shape}, sort_keys=True)


def save_babbling(path: str | Path, data: Babble, cfg: Mapping[str, Any]) -> Path:
    """Write ``data`` as recorded with ``cfg`` (atomically)."""
    meta = np.frombuffer(recording_meta(cfg).encode(), dtype=np.uint8)
    arrays = {"pose": data.pose, "features": data.features, "dpose": data.dpose, "dfeatures": data.dfeatures}
    return atomic_write(path, lambda fh: np.savez_compressed(fh, meta=meta, dropped=np.array(data.dropped), **arrays))


def load_babbling(path: str | Path, cfg: Mapping[str, Any], n_features: int) -> Babble:
    """A recorded babbling run; ModelFileError if it is missing, corrupt, of another format, recorded with another
    object or features, or holds arrays of the wrong shape or not finite."""
    where = f"babbling run {path}"
    data = read_checked_npz(where, path, MEMBERS, "a recording")
    try:
        meta = json.loads(bytes(data.pop("meta", b"")).decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ModelFileError(f"{where} is not a cable babbling run (no readable meta)") from None
    if not isinstance(meta, dict) or meta.get("version") != DATASET_VERSION:
        raise ModelFileError(f"{where} has an unknown format (this dmsnn reads format {DATASET_VERSION})")
    want = json.loads(recording_meta(cfg))
    if isinstance(meta.get("cable"), dict):  # a key declared after the run was recorded reads as its default
        meta["cable"] = {**{k: p.default for k, p in params_of(Cable).items()}, **meta["cable"]}
    for key in ("cable", "features"):
        if meta.get(key) != want[key]:
            diff = sorted(
                k for k in {**want[key], **(meta.get(key) or {})} if (meta.get(key) or {}).get(k) != want[key].get(k)
            )
            raise ModelFileError(
                f"{where} was recorded with other [{'cable' if key == 'cable' else 'shape_servo'}] "
                f"settings: {', '.join(diff)} differ"
            )
    n = len(data.get("pose", ()))
    shapes = {"pose": (n, 3), "dpose": (n, 3), "features": (n, n_features), "dfeatures": (n, n_features)}
    for key, shape in shapes.items():
        arr = data.get(key)
        if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
            got = "missing" if arr is None else f"shape {arr.shape}"
            raise ModelFileError(f"{where}: {key} must be a finite array of shape {shape}, got {got}")
    if n == 0:
        raise ModelFileError(f"{where} holds no moves")
    return Babble(data["pose"], data["features"], data["dpose"], data["dfeatures"], int(data.get("dropped", 0)))
