"""An arm from its model file (MJCF, or URDF through MuJoCo's own URDF import): FK and Jacobian from MuJoCo.

The file is read with :class:`mujoco.MjSpec` and compiled with ``fusestatic`` off, so that a link
attached by a fixed joint (a URDF's tool link, which MuJoCo's URDF import would otherwise fuse
into its parent) keeps a body of its own that the end effector can name. Only kinematics is used:
``mj_kinematics`` for the end-effector position and ``mj_jacSite`` / ``mj_jacBody`` for its
positional Jacobian, restricted to the controlled joints; every other joint is held at the
keyframe. Hinge joints only: the method maps joint *angles* (rad).
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

# MuJoCo picks its OpenGL backend when first imported; this module can be the first, and the camera world renders
# later in the same process: headless EGL unless the user chose (as dmsnn.worlds.camera.rendered_arm sets it)
os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from .arm_file import ArmFile  # noqa: E402
from .base import JointRanges, box_around, check_joint_ranges  # noqa: E402

__all__ = ["MujocoArm", "mujoco_error_text"]


MAX_ROBOT_FILE_BYTES = 16 << 20  # a robot model file or one it includes; the largest shipped is 20 kB
MAX_INCLUDES = 256  # files one model may include, all levels together


def _read_model_file(path: Path, what: str) -> bytes:
    """The bytes of a robot model file that is a regular file of at most MAX_ROBOT_FILE_BYTES, checked before it is
    read: a FIFO would block the read for ever (it is opened non-blocking, and refused), a device never end, and
    a huge file be read whole into memory."""
    try:
        st = os.stat(path)
        _check_model_file(st.st_mode, st.st_size, what)
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise ValueError(f"{what} does not exist") from None
    except OSError as exc:
        raise ValueError(f"{what} cannot be read: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())  # the file opened: a rename since the stat above may have swapped it
        _check_model_file(st.st_mode, st.st_size, what)
        data = fh.read(MAX_ROBOT_FILE_BYTES + 1)
    _check_model_file(stat.S_IFREG, len(data), what)  # it may have grown while read
    _check_utf8(data, what)
    return data


def _check_utf8(data: bytes, what: str) -> None:
    """Refuse a model file that is not UTF-8 text (MuJoCo reads its XML as UTF-8 whatever it declares, and a name
    of other bytes fails later, far from the file, as a bare UnicodeDecodeError), naming the byte offset, the line
    and the element it is in."""
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        at = exc.start
        line = data.count(b"\n", 0, at) + 1
        tag = re.match(rb"<\s*/?\s*([A-Za-z_][\w.:-]*)", data[data.rfind(b"<", 0, at) :] if b"<" in data[:at] else b"")
        element = f", in element <{tag.group(1).decode()}>" if tag else ""
        raise ValueError(
            f"{what} is not UTF-8 text: byte 0x{data[at]:02x} at offset {at} (line {line}{element}); MuJoCo reads "
            "model files as UTF-8: save it as UTF-8"
        ) from None


def mujoco_error_text(exc: BaseException) -> str:
    """MuJoCo's error message on one line (its parse errors put the element and line on a second one)."""
    return "; ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__


def _check_model_file(mode: int, size: int, what: str) -> None:
    """Refuse a robot file (``mode`` and ``size`` in bytes, as stat gives them) that is not a small regular file."""
    if not stat.S_ISREG(mode):
        raise ValueError(f"{what} is not a regular file (a pipe, a device or a directory): give an MJCF or URDF file")
    if size > MAX_ROBOT_FILE_BYTES:
        raise ValueError(
            f"{what} is larger than {MAX_ROBOT_FILE_BYTES >> 20} MiB ({size} bytes): not a robot model file"
        )


def _check_includes(path: Path, data: bytes) -> None:
    """Check every file ``path``'s MJCF ``<include>``s name, at every level, as :func:`_read_model_file` does, before
    MuJoCo reads them: a name is tried beside the main file and beside the file that includes it (MuJoCo's
    releases differ); a name found at neither is left to MuJoCo to report."""
    todo, seen = [(path, data)], {path}
    while todo:
        source, text = todo.pop()
        for name in _include_names(text):
            for candidate in dict.fromkeys([path.parent / name, source.parent / name]):
                if candidate in seen or not os.path.lexists(candidate):
                    continue
                if len(seen) > MAX_INCLUDES:
                    raise ValueError(f"robot.file {str(path)!r} includes more than {MAX_INCLUDES} files")
                seen.add(candidate)
                what = f"robot.file {str(path)!r}: its include {str(candidate)!r}"
                todo.append((candidate, _read_model_file(candidate, what)))


def _include_names(data: bytes) -> list[str]:
    """The ``file`` of each ``<include>`` element of an XML text ([] if it is not XML: MuJoCo then says why)."""
    try:
        root = ElementTree.fromstring(data)
    except ElementTree.ParseError:
        return []
    return [el.get("file", "") for el in root.iter("include") if el.get("file")]


def _compile(path: Path) -> tuple[mujoco.MjModel, bytes]:
    """The model of robot file ``path`` (its files checked and bounded first), and the file's bytes."""
    data = _read_model_file(path, f"robot.file {str(path)!r}")
    _check_includes(path, data)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.compiler.fusestatic = False
        _kinematics_only(spec)
        return spec.compile(), data
    except Exception as exc:  # MuJoCo's parse and compile errors are plain Exceptions (ValueError in newer releases)
        raise ValueError(f"robot.file {str(path)!r} is not a model MuJoCo can load: {mujoco_error_text(exc)}") from exc


def _kinematics_only(spec: mujoco.MjSpec) -> None:
    """Drop what only rendering, contacts and inertia read from other files (meshes, textures, height fields, skins,
    and the geoms and materials that use them): a model file often names them by paths that are not on this
    machine (a URDF's ``package://`` meshes), and frames, joints and sites do not depend on them. Moving bodies
    left without mass get a small one so the model compiles; their masses play no part in kinematics."""
    file_backed = (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_SDF)
    for geom in list(spec.geoms):
        if geom.type in file_backed:
            spec.delete(geom)
    for element in [*spec.skins, *spec.meshes, *spec.hfields, *spec.materials, *spec.textures]:
        spec.delete(element)
    for element in [*spec.geoms, *spec.sites]:
        element.material = ""
    spec.compiler.boundmass = max(spec.compiler.boundmass, 1e-6)
    spec.compiler.boundinertia = max(spec.compiler.boundinertia, 1e-9)


def _named(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, what: str, names: list[str]) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise ValueError(f"robot.{what} {name!r} is not in the model; it has {names}")
    return int(idx)


def _all_names(model: mujoco.MjModel, count: int, get: Any) -> list[str]:
    return [get(i).name for i in range(count) if get(i).name]


class MujocoArm(JointRanges):
    """The position of an end-effector ``site`` (or ``body`` origin) of a MuJoCo model as a function of its hinge
    ``joints``: ``fk`` in the world frame (m), ``jacobian`` (3, n_joints) m/rad.

    ``keyframe``: the posture the other joints are held at and the ranges are centred on (default the model's
    first keyframe, else its reference posture ``qpos0``); ``home_deg`` instead sets the controlled joints'
    home (deg; a URDF has no keyframes). Ranges: ``joint_ranges_deg`` as given, or
    ``half_range_deg`` around the keyframe cut to the model's joint limits; either must lie within those limits.
    """

    task_dim = 3

    def __init__(
        self,
        file: str | Path,
        joints: Sequence[str],
        site: str | None = None,
        body: str | None = None,
        keyframe: str | None = None,
        half_range_deg: float | None = None,
        joint_ranges_deg: Sequence[Sequence[float]] | None = None,
        home_deg: Sequence[float] | None = None,
    ) -> None:
        self.file = Path(file).resolve()
        self._args = (str(self.file), tuple(joints), site, body, keyframe, half_range_deg, joint_ranges_deg, home_deg)
        self.model, data = _compile(self.file)
        self.sha256 = hashlib.sha256(data).hexdigest()
        m = self.model
        if (site is None) == (body is None):
            raise ValueError("robot.site or robot.body (the end effector) is required, one of them")
        if body is not None:
            self.site_id = -1
            self.body_id = _named(m, mujoco.mjtObj.mjOBJ_BODY, body, "body", _all_names(m, m.nbody, m.body))
        else:
            self.site_id = _named(m, mujoco.mjtObj.mjOBJ_SITE, site, "site", _all_names(m, m.nsite, m.site))
            self.body_id = int(m.site_bodyid[self.site_id])
        if not joints or len(set(joints)) != len(joints):
            raise ValueError(f"robot.joints must name distinct joints of the model, got {list(joints)}")
        joint_names = _all_names(m, m.njnt, m.joint)
        ids = [_named(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joints", joint_names) for j in joints]
        for j, i in zip(joints, ids):
            if m.jnt_type[i] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"robot.joints: {j!r} is not a hinge joint (dmsnn controls joint angles)")
        self.joints = tuple(joints)
        self.n_joints = len(ids)
        self._joint_ids = ids
        self._qadr = np.array([m.jnt_qposadr[i] for i in ids])
        self._dadr = np.array([m.jnt_dofadr[i] for i in ids])
        self._home = self._keyframe(keyframe)
        if home_deg is not None:
            if keyframe is not None:
                raise ValueError("robot.keyframe or robot.home_deg sets the home posture, not both")
            home = np.asarray(home_deg, dtype=float)
            if home.shape != (self.n_joints,) or not np.all(np.isfinite(home)):
                raise ValueError(
                    f"robot.home_deg must be {self.n_joints} angles (one per robot.joints), got {home_deg!r}"
                )
            self._home[self._qadr] = np.deg2rad(home)
        limits = np.array(
            [np.rad2deg(m.jnt_range[i]) if m.jnt_limited[i] else [-360.0, 360.0] for i in ids], dtype=float
        )
        ranges = _ranges(np.rad2deg(self._home[self._qadr]), limits, half_range_deg, joint_ranges_deg, self.joints)
        self._ranges_deg, self._ranges_rad = check_joint_ranges(ranges.tolist(), self.n_joints)
        self._data = mujoco.MjData(m)
        self._jac = np.zeros((3, m.nv))

    def _keyframe(self, name: str | None) -> np.ndarray:
        m = self.model
        if name is None:
            return (m.key_qpos[0] if m.nkey else m.qpos0).copy()
        keys = _all_names(m, m.nkey, m.key)
        return m.key_qpos[_named(m, mujoco.mjtObj.mjOBJ_KEY, name, "keyframe", keys)].copy()

    @property
    def home_rad(self) -> np.ndarray:
        """The controlled joints at the keyframe (rad), shape (n_joints,)."""
        return self._home[self._qadr].copy()

    def _pose(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {self.n_joints} finite joint angles (rad); got {q!r}")
        d = self._data
        d.qpos[:] = self._home
        d.qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, d)

    def _point(self) -> np.ndarray:
        d = self._data
        return (d.site_xpos[self.site_id] if self.site_id >= 0 else d.xpos[self.body_id]).copy()

    def fk(self, q: np.ndarray) -> np.ndarray:
        """End-effector position in the world frame (m), shape (3,)."""
        self._pose(q)
        return self._point()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Positional Jacobian of the end effector over the controlled joints, (3, n_joints) m/rad."""
        self._pose(q)
        mujoco.mj_comPos(self.model, self._data)
        if self.site_id >= 0:
            mujoco.mj_jacSite(self.model, self._data, self._jac, None, self.site_id)
        else:
            mujoco.mj_jacBody(self.model, self._data, self._jac, None, self.body_id)
        return self._jac[:, self._dadr].copy()

    @cached_property
    def workspace_reach_m(self) -> float:
        """An upper bound of the end effector's distance from the world origin (the arm's base frame), m: the
        first controlled joint's anchor from the origin, plus the (rigid) distances from each controlled joint's
        anchor to the next and from the last to the end effector. A constant of the arm: computed once."""
        self._pose(self.home_rad)
        m, d = self.model, self._data
        anchors = np.array([d.xanchor[i] for i in self._joint_ids])
        # the anchors in chain order: by depth of the joint's body (a serial chain's joints are nested)
        depth = [_depth(m, int(m.jnt_bodyid[i])) for i in self._joint_ids]
        chain = np.vstack([anchors[np.argsort(depth, kind="stable")], self._point()])
        return float(np.linalg.norm(chain[0]) + np.linalg.norm(np.diff(chain, axis=0), axis=1).sum())

    def arm_file(self) -> ArmFile:
        """This file, the controlled joints and the end effector, the other joints at the keyframe."""
        _, _, site, body = self._args[:4]
        return ArmFile(self.file, self.joints, site=site, body=body, keyframe_qpos=tuple(self._home.tolist()))

    def record(self) -> dict[str, Any]:
        """What a saved model records of this robot: its file, the file's SHA-256 and the controlled joints."""
        return {"file": str(self.file), "sha256": self.sha256, "joints": list(self.joints)}

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # MjModel and MjData are rebuilt from the file in another process (Dask workers), not pickled
        return (MujocoArm, self._args)

    def __repr__(self) -> str:
        return f"MujocoArm({self.file.name!r}, joints={list(self.joints)})"


def _depth(model: mujoco.MjModel, body: int) -> int:
    n = 0
    while body > 0:
        body = int(model.body_parentid[body])
        n += 1
    return n


def _ranges(
    home_deg: np.ndarray,
    limits_deg: np.ndarray,
    half_range_deg: float | None,
    joint_ranges_deg: Sequence[Sequence[float]] | None,
    joints: tuple[str, ...],
) -> np.ndarray:
    """The controlled joints' ranges (deg): explicit, or a box of ``half_range_deg`` around home cut to the limits."""
    if (half_range_deg is None) == (joint_ranges_deg is None):
        raise ValueError("robot.half_range_deg or robot.joint_ranges_deg is required (one of them)")
    if joint_ranges_deg is not None:
        ranges, _ = check_joint_ranges(joint_ranges_deg, len(joints))
        outside = [j for j, r, lim in zip(joints, ranges, limits_deg) if r[0] < lim[0] or r[1] > lim[1]]
        if outside:
            raise ValueError(
                f"robot.joint_ranges_deg: joint {outside[0]!r} exceeds the model's limits "
                f"{limits_deg[joints.index(outside[0])].round(3).tolist()} deg"
            )
        return np.array(ranges)
    return box_around(home_deg, limits_deg, half_range_deg, joints)
