"""Any MuJoCo arm seen by a rendered RGB-D camera: implements :class:`RobotArm` (its controlled joints) and
:class:`Camera`.

The arm comes from its model file (:class:`~dmsnn.robots.ArmFile`: the UR3's shipped MJCF, or a user's MJCF or
URDF), made into a velocity-controlled arm as a UR controller is: the file's actuators are replaced by a velocity
servo on every hinge and slide joint (:data:`SERVO_KV`, with at least :data:`SERVO_ARMATURE` of rotor inertia;
the joints not controlled are commanded 0 rad/s, so they hold their home angles), gravity is compensated on
every body, contacts are off, and the integrator is ``implicitfast``. A green sphere, the marker the tracker
follows, is added at the tool point (the end-effector site or body, moved by the tool offset in its frame), and
the camera is added to the world where the config puts it.

Rendering needs an OpenGL backend; headless machines use EGL (``MUJOCO_GL=egl``, set here if unset, before MuJoCo
is imported). Anti-aliasing is turned off (``offsamples=0``) so that depth read in the same pass as colour is exact.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from ...robots import ArmFile  # noqa: E402
from ...robots.mujoco_arm import mujoco_error_text  # noqa: E402
from ...sensing.camera import CameraIntrinsics, CameraPose, Frame  # noqa: E402

# MuJoCo cameras look along -z with y up; OpenCV cameras look along +z with y down.
_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])
SERVO_KV = 200.0  # velocity servo gain, N m s/rad (N s/m on a slide): stiff enough to track within 1-3 % in 0.5 s
SERVO_LIMIT = 3.14  # the servos' command range, +-rad/s (m/s on a slide)
SERVO_ARMATURE = 0.05  # least rotor inertia of a servoed joint, kg m^2 (kg on a slide), as the UR3 model has: a
# geared motor's; without it a stiff servo on a light link (a URDF without armature) oscillates at 2 ms steps
MARKER_RADIUS_M = 0.02
MARKER_RGBA = (0.05, 0.85, 0.1, 1.0)  # the green that the tracker's default thresholds select
MARKER_SITE = "dmsnn_marker_center"
CAMERA = "d415"  # the scene camera's name


def look_at_axes(pos: np.ndarray, target: np.ndarray, up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """World rotation (columns: MuJoCo camera x, y, z) of a camera at ``pos`` looking at ``target``."""
    f = np.asarray(target, float) - np.asarray(pos, float)
    f /= np.linalg.norm(f)
    x = np.cross(f, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera.look_at_m and camera.pos_m are aligned with the up direction")
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    return np.stack([x, y, -f], axis=1)


def rolled(axes: np.ndarray, roll_deg: float) -> np.ndarray:
    """``axes`` (columns: MuJoCo camera x, y, z) turned by ``roll_deg`` about the viewing direction (right-handed
    about OpenCV's +z, which is MuJoCo's -z): the image content turns by -roll_deg about the principal point."""
    a = np.deg2rad(roll_deg)
    c, s = np.cos(a), np.sin(a)
    rz_cv = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return axes @ _MJ_TO_CV @ rz_cv @ _MJ_TO_CV


def pose_axes(pose: CameraPose) -> np.ndarray:
    """World rotation (columns: MuJoCo camera x, y, z) of a camera at ``pose``."""
    return rolled(look_at_axes(pose.pos_m, pose.look_at_m), pose.roll_deg)


def _quat(rot: np.ndarray, normalise: bool = True) -> np.ndarray:
    """The quaternion of rotation matrix ``rot``; ``normalise``: as MuJoCo's compiler normalises a camera's (a
    model's ``cam_quat`` set at run time is not)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    if normalise:
        mujoco.mju_normalize4(quat)
    return quat


def _velocity_servos(spec: mujoco.MjSpec) -> None:
    """Replace the file's actuators by a velocity servo on every hinge and slide joint (named, so it can be the
    servo's target), each joint with at least :data:`SERVO_ARMATURE`."""
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    one_dof = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    for k, joint in enumerate(j for j in spec.joints if j.type in one_dof):
        if not joint.name:
            joint.name = f"dmsnn_joint{k}"
        joint.armature = max(joint.armature, SERVO_ARMATURE)
        servo = spec.add_actuator()
        servo.name = f"dmsnn_servo_{joint.name}"
        servo.target = joint.name
        servo.trntype = mujoco.mjtTrn.mjTRN_JOINT
        servo.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        servo.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        servo.gainprm[:3] = [SERVO_KV, 0.0, 0.0]
        servo.biasprm[:3] = [0.0, 0.0, -SERVO_KV]
        servo.ctrlrange = [-SERVO_LIMIT, SERVO_LIMIT]
        servo.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_marker(spec: mujoco.MjSpec, arm: ArmFile) -> None:
    """The green sphere and its centre site at the tool point: ``arm.tool_offset_m`` in the end-effector site's
    frame (or the body's), massless and without contacts."""
    offset = np.asarray(arm.tool_offset_m, dtype=float)
    if arm.site is not None:
        site = spec.site(arm.site)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, np.asarray(site.quat, dtype=float))
        centre = np.asarray(site.pos, dtype=float) + rot.reshape(3, 3) @ offset
        body = site.parent
    else:
        centre, body = offset, spec.body(arm.body)
    body.add_geom(
        name="dmsnn_marker",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[MARKER_RADIUS_M, 0.0, 0.0],
        pos=centre.tolist(),
        rgba=list(MARKER_RGBA),
        contype=0,
        conaffinity=0,
        density=0.0,
    )
    body.add_site(name=MARKER_SITE, pos=centre.tolist(), size=[0.002, 0.0, 0.0])


class MujocoCameraArm:
    """A simulated arm and camera: the controlled joints by velocity servos, frames by offscreen rendering.

    ``arm``: the model file and the controlled joints (:class:`~dmsnn.robots.ArmFile`); ``read_joints`` and
    ``send_velocity`` see those joints only, in that order (rad, rad/s), as ``URArm`` does. ``camera`` keys:
    ``pos_m``, ``look_at_m`` (world frame, m), ``roll_deg`` (about the optical axis, default 0), ``width``,
    ``height``, ``focal_px`` (fx = fy; MuJoCo renders square pixels with the principal point at the image centre),
    ``depth_noise_m`` (std of additive Gaussian noise, 0 = off). The arm starts at its home posture.
    """

    def __init__(self, arm: ArmFile, camera: Mapping[str, Any], rng: np.random.Generator | None = None) -> None:
        try:
            spec = mujoco.MjSpec.from_file(str(arm.file))
        except Exception as exc:  # MuJoCo's parse errors are plain Exceptions (ValueError in newer releases)
            raise ValueError(
                f"robot.file {str(arm.file)!r}: the camera world cannot load it: {mujoco_error_text(exc)}"
            ) from exc
        spec.compiler.fusestatic = False  # as the kinematic model reads it: a fixed-joint tool link keeps its body
        spec.compiler.discardvisual = False  # a URDF's default would drop the marker (a geom without contacts)
        _velocity_servos(spec)
        for body in spec.bodies:
            body.gravcomp = 1.0
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # stiff servos on light links stay stable
        _add_marker(spec, arm)
        self.camera_pose = CameraPose.configured(camera)
        self._rot = pose_axes(self.camera_pose)
        self.intrinsics = CameraIntrinsics.configured(camera)
        w, h, f = self.intrinsics.width, self.intrinsics.height, self.intrinsics.fy
        spec.visual.quality.offsamples = 0
        spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, w)
        spec.visual.global_.offheight = max(spec.visual.global_.offheight, h)
        spec.worldbody.add_camera(
            name=CAMERA,
            pos=self.camera_pose.pos_m.tolist(),
            quat=_quat(self._rot, normalise=False).tolist(),
            fovy=float(np.degrees(2 * np.arctan(h / 2 / f))),
        )
        try:
            self.model = spec.compile()
        except Exception as exc:  # a mesh the file names but this machine lacks, ...
            raise ValueError(f"robot.file {str(arm.file)!r}: the camera world cannot compile it: {exc}") from exc
        self.data = mujoco.MjData(self.model)
        m = self.model
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in arm.joints]
        self.n_joints = len(ids)
        self._qadr = np.array([m.jnt_qposadr[i] for i in ids], dtype=int)
        servo_of = {int(m.actuator_trnid[a, 0]): a for a in range(m.nu)}
        self._servos = np.array([servo_of[i] for i in ids], dtype=int)
        self._home = arm.home_qpos(m)
        self._camera_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
        self.depth_noise_m = float(camera.get("depth_noise_m", 0.0))
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._rgb = mujoco.Renderer(m, h, w)
        self._depth = mujoco.Renderer(m, h, w)
        self._depth.enable_depth_rendering()
        self.place(self._home[self._qadr])

    # --- robot -------------------------------------------------------------------------
    def place(self, q: Sequence[float]) -> None:
        """Put the arm at rest with the controlled joints at ``q`` (rad) and the others at home (a simulator's
        reset: a real arm is driven there instead, :func:`~dmsnn.worlds.camera.babbling.move_to`)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {self.n_joints} finite joint angles (rad); got {q!r}")
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self._home
        self.data.qpos[self._qadr] = q
        mujoco.mj_forward(self.model, self.data)

    def read_joints(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    def send_velocity(self, qdot: np.ndarray) -> None:
        qd = np.asarray(qdot, float)
        if qd.shape != (self.n_joints,) or not np.all(np.isfinite(qd)):
            raise ValueError(f"joint velocity must be {self.n_joints} finite numbers (rad/s), got {qdot!r}")
        self.data.ctrl[self._servos] = qd

    def wait(self, duration_s: float) -> None:
        n = max(1, int(round(duration_s / self.model.opt.timestep)))
        mujoco.mj_step(self.model, self.data, nstep=n)
        mujoco.mj_kinematics(self.model, self.data)  # mj_step leaves body poses one step behind qpos

    def stop(self) -> None:
        self.data.ctrl[:] = 0.0

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    # --- camera ------------------------------------------------------------------------
    def capture(self) -> Frame:
        self._rgb.update_scene(self.data, CAMERA)
        rgb = self._rgb.render()
        self._depth.update_scene(self.data, CAMERA)
        depth = self._depth.render().astype(np.float32)
        if self.depth_noise_m > 0:
            depth = depth + self._rng.normal(0.0, self.depth_noise_m, depth.shape).astype(np.float32)
        return Frame(rgb, depth, self.intrinsics, self.time_s)

    def move_camera(self, pose: CameraPose) -> None:
        """Put the camera at ``pose`` (a perturbation of the world: :mod:`dmsnn.worlds.perturbations`). The scene is
        then what a scene built with that pose renders, bit for bit."""
        rot = pose_axes(pose)
        self.model.cam_pos[self._camera_id] = pose.pos_m
        self.model.cam_quat[self._camera_id] = _quat(rot)
        self.camera_pose, self._rot = pose, rot
        mujoco.mj_forward(self.model, self.data)

    # --- ground truth (tests, figures, the analytic baseline's camera model) -------------
    def world_to_camera(self, p_world: np.ndarray) -> np.ndarray:
        """OpenCV camera-frame coordinates (m) of world points (..., 3)."""
        return (np.asarray(p_world, float) - self.camera_pose.pos_m) @ self._rot @ _MJ_TO_CV

    @property
    def camera_rotation_cv(self) -> np.ndarray:
        """R with p_cam = R^T (p_world - camera_pose.pos_m): columns are the OpenCV camera axes in the world."""
        return self._rot @ _MJ_TO_CV

    def marker_world(self) -> np.ndarray:
        """The marker's centre in the world frame (m): the tool point."""
        return self.data.site(MARKER_SITE).xpos.copy()

    def close(self) -> None:
        self._rgb.close()
        self._depth.close()
