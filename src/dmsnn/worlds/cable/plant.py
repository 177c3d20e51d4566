"""The simulated cable (:class:`CablePlant`): a MuJoCo chain of capsules moved quasi-statically by a gripper.

The cable is ``n_links`` capsules joined by spring hinges about -y (positive angles bend +x towards +z), hanging in
the x-z plane under gravity without contacts; the first hinge sits at the clamp (the origin, pointing +x), the last
link's tip is welded softly to a mocap gripper. The gripper never jumps: every move is cut into sub-moves of at most
``max_submove_m`` / ``max_submove_rad``, and after each the chain is stepped until every hinge is slower than
``settle_tol_rad_s`` (at most ``settle_cap_steps`` steps). A plant that does not settle within the cap is not an
error here: :class:`MoveReport` says so (``converged`` False), and the servo loop stops on it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from ...errors import ConfigError  # noqa: E402
from .spec import CableSpec  # noqa: E402

CAMERA = "cable_camera"
CABLE_RGBA = (0.85, 0.15, 0.10, 1.0)  # flat red (ambient light only): what :mod:`.camera` segments
CLAMP_RGBA = (0.35, 0.35, 0.40, 1.0)
_MIN_SETTLE_STEPS = 5  # a gripper sub-move shows in the hinge speeds after one step; a few more rule out a fluke


def cable_mjcf(spec: CableSpec) -> str:
    """The MJCF text of ``spec``'s cable, clamp, gripper and camera (written from the physical parameters)."""
    n, seg, r = spec.n_links, spec.link_length_m, spec.radius_m
    mass = spec.mass_kg / n
    w, h, ppm = spec.image_width_px, spec.image_height_px, spec.pixels_per_m
    cx, cz = spec.camera_center_m
    roll = math.radians(spec.camera_roll_deg)  # image axes turned by -roll: the scene appears turned by +roll
    cos_r, sin_r = math.cos(roll), math.sin(roll)
    depth = spec.length_m + 1.0  # the orthographic camera's distance from the plane: anything beyond the cable
    links = []
    for k in range(n):
        pos = "0 0 0" if k == 0 else f"{seg} 0 0"
        links.append(
            f'<body name="link{k}" pos="{pos}"><joint name="hinge{k}"/>'
            f'<geom name="capsule{k}" fromto="0 0 0 {seg} 0 0" size="{r}" mass="{mass}"/>'
        )
    links.append(f'<site name="tip" pos="{seg} 0 0" size="{r / 2}"/>')
    chain = "".join(links) + "</body>" * n
    rgba = " ".join(map(str, CABLE_RGBA))
    clamp = " ".join(map(str, CLAMP_RGBA))
    return f"""<mujoco model="cable">
  <compiler angle="radian"/>
  <option timestep="{spec.timestep_s}" integrator="implicitfast" gravity="0 0 {-spec.gravity_m_s2}">
    <flag contact="disable"/>
  </option>
  <visual>
    <quality offsamples="0"/>
    <global offwidth="{max(w, 640)}" offheight="{max(h, 480)}"/>
    <headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/>
  </visual>
  <default>
    <joint type="hinge" axis="0 -1 0" stiffness="{spec.bend_stiffness_nm_per_rad}"
           damping="{spec.damping_nms_per_rad}" armature="{spec.armature_kgm2}"/>
    <geom type="capsule" contype="0" conaffinity="0" rgba="{rgba}"/>
  </default>
  <worldbody>
    <camera name="{CAMERA}" projection="orthographic" fovy="{h / ppm}" pos="{cx} {-depth} {cz}"
            xyaxes="{cos_r} 0 {-sin_r} {sin_r} 0 {cos_r}"/>
    <geom name="clamp" type="box" pos="{-2 * r} 0 0" size="{2 * r} {3 * r} {3 * r}" rgba="{clamp}"/>
    {chain}
    <body name="gripper" mocap="true" pos="{spec.length_m} 0 0"><site name="grip" size="{r / 2}"/></body>
  </worldbody>
  <equality><weld site1="tip" site2="grip" solref="{spec.weld_timeconst_s} 1"/></equality>
</mujoco>"""


def pitch_quat(pitch_rad: float) -> np.ndarray:
    """The quaternion (w, x, y, z) of a frame turned by ``pitch_rad`` from +x towards +z (about -y)."""
    return np.array([math.cos(pitch_rad / 2), 0.0, -math.sin(pitch_rad / 2), 0.0])


@dataclass(frozen=True)
class MoveReport:
    """What one gripper move did: ``steps`` simulation steps over ``submoves`` sub-moves; ``converged``: every
    sub-move settled within the cap; ``residual_rad_s``: the fastest hinge at the end (rad/s); ``weld_residual_m``:
    the gap between the cable's tip and the gripper at the end (m); ``snapped``: a sub-move moved the centre line
    more than ``snap_ratio`` times what the gripper's motion explains (a snap-through to another equilibrium);
    ``clipped``: the target lay outside the gripper box and was moved onto it."""

    steps: int
    submoves: int
    converged: bool
    residual_rad_s: float
    weld_residual_m: float
    snapped: bool
    clipped: bool


@dataclass(frozen=True)
class PlantState:
    """A full saved state of the plant (:meth:`CablePlant.snapshot`)."""

    sim: np.ndarray
    pose: np.ndarray


class CablePlant:
    """The cable and its gripper, moved quasi-statically: ``pose`` is the gripper's (x, z, pitch) in m, m, rad."""

    def __init__(self, spec: CableSpec | None = None) -> None:
        self.spec = spec if spec is not None else CableSpec()
        self.model = mujoco.MjModel.from_xml_string(cable_mjcf(self.spec))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._bodies = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{k}") for k in range(m.njnt)])
        self._tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
        self._grip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "grip")
        self._state_kind = mujoco.mjtState.mjSTATE_INTEGRATION
        self._pose = np.array([self.spec.length_m, 0.0, 0.0])
        self.lo, self.hi = self.spec.gripper_box.T
        self.reset()

    @property
    def pose(self) -> np.ndarray:
        """The gripper's pose (x, z, pitch): m, m, rad."""
        return self._pose.copy()

    def reset(self, pose: np.ndarray | None = None) -> MoveReport:
        """The canonical state: the straight cable settled with the gripper at (length, 0, 0), then moved
        quasi-statically to ``pose`` (default: the spec's home). The cable is bistable: every trial starts here."""
        mujoco.mj_resetData(self.model, self.data)
        self._set_gripper(np.array([self.spec.length_m, 0.0, 0.0]))
        mujoco.mj_forward(self.model, self.data)
        self._settle()
        return self.move_to(np.asarray(self.spec.home if pose is None else pose, dtype=float), detect_snaps=False)

    def command(self, dr: np.ndarray) -> MoveReport:
        """Move the gripper by ``dr`` (m, m, rad), clipped to the box."""
        return self.move_to(self._pose + self._check("dr", dr))

    def move_to(self, pose: np.ndarray, detect_snaps: bool = True) -> MoveReport:
        """Move the gripper to ``pose`` (m, m, rad) clipped to the box, in sub-moves each settled."""
        target = self._check("pose", pose)
        clipped_target = np.clip(target, self.lo, self.hi)
        clipped = bool(np.any(clipped_target != target))
        start = self._pose.copy()
        delta = clipped_target - start
        n = max(
            1,
            math.ceil(
                max(np.hypot(delta[0], delta[1]) / self.spec.max_submove_m, abs(delta[2]) / self.spec.max_submove_rad)
                - 1e-9
            ),
        )
        steps, converged, snapped = 0, True, False
        residual = 0.0
        before = self.centerline_m()
        for k in range(1, n + 1):
            previous = self._pose.copy()
            self._set_gripper(start + delta * (k / n))
            taken, residual = self._settle()
            steps += taken
            converged &= residual < self.spec.settle_tol_rad_s
            after = self.centerline_m()
            if detect_snaps and self._is_snap(before, after, self._pose - previous):
                snapped = True
            before = after
        weld = float(np.linalg.norm(self.data.site_xpos[self._tip] - self.data.site_xpos[self._grip]))
        return MoveReport(steps, n, bool(converged), residual, weld, snapped, clipped)

    def centerline_m(self) -> np.ndarray:
        """The ground-truth centre line, clamp to tip: (n_links + 1, 2) points (x, z) in m (tests and metrics)."""
        pts = np.vstack([self.data.xpos[self._bodies], self.data.site_xpos[self._tip]])
        return pts[:, [0, 2]].copy()

    def snapshot(self) -> PlantState:
        """The full simulation state, to :meth:`restore` (a finite-difference oracle probes and comes back)."""
        state = np.empty(mujoco.mj_stateSize(self.model, self._state_kind))
        mujoco.mj_getState(self.model, self.data, state, self._state_kind)
        return PlantState(state, self._pose.copy())

    def restore(self, state: PlantState) -> None:
        """Back to a :meth:`snapshot`."""
        mujoco.mj_setState(self.model, self.data, state.sim, self._state_kind)
        mujoco.mj_forward(self.model, self.data)
        self._pose = state.pose.copy()

    def close(self) -> None:
        """Release the simulation (the plant holds no other resources)."""
        self.data = None  # type: ignore[assignment]

    # --- internals ---------------------------------------------------------------------------------------------
    def _check(self, name: str, value: np.ndarray) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ConfigError(f"{name} must be 3 finite numbers (x m, z m, pitch rad); got {value!r}")
        return arr

    def _set_gripper(self, pose: np.ndarray) -> None:
        self._pose = pose.astype(float).copy()
        self.data.mocap_pos[0] = [pose[0], 0.0, pose[1]]
        self.data.mocap_quat[0] = pitch_quat(pose[2])

    def _settle(self) -> tuple[int, float]:
        """Step until every hinge is slower than the tolerance or the cap is reached: (steps, fastest rad/s)."""
        m, d, tol = self.model, self.data, self.spec.settle_tol_rad_s
        residual, k = float("inf"), 0
        while k < self.spec.settle_cap_steps:
            mujoco.mj_step(m, d)
            k += 1
            if k >= _MIN_SETTLE_STEPS:
                residual = float(np.abs(d.qvel).max())
                if residual < tol:
                    break
        mujoco.mj_kinematics(m, d)  # a step leaves the positions of the state before it: bring them up to date
        return k, residual

    def _is_snap(self, before: np.ndarray, after: np.ndarray, dpose: np.ndarray) -> bool:
        """The centre line moved more than ``snap_ratio`` times the gripper's motion (|dx, dz| plus half the
        length times |dpitch|), with a 1 mm floor for the weld's give."""
        moved = float(np.linalg.norm(after - before, axis=1).max())
        explained = float(np.hypot(dpose[0], dpose[1]) + 0.5 * self.spec.length_m * abs(dpose[2]))
        return moved > self.spec.snap_ratio * explained + 1e-3
