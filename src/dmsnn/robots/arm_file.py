"""A robot as its model file describes it: what a simulated world needs to build the arm it shows.

A kinematic model that has a MuJoCo model file (the UR3 and its shipped MJCF, an ``mjcf`` arm) answers
:func:`arm_file_of` with an :class:`ArmFile`; the camera world (:mod:`dmsnn.worlds.camera.rendered_arm`) builds its
scene from that record alone, so a new camera-seen arm is its model file and a config, with no code of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ArmFile", "arm_file_of"]


@dataclass(frozen=True)
class ArmFile:
    """The model ``file`` (MJCF, or URDF through MuJoCo's import), the controlled ``joints`` (names, in the kinematic
    model's joint order) and the tool point: ``tool_offset_m`` (m) in the frame of the end-effector ``site``, or of
    ``body`` (one of the two).

    Home posture, the one the joints not controlled are held at: the file's qpos ``keyframe_qpos`` (rad and m in the
    model's qpos order; None: its reference posture ``qpos0``), then ``joint_home`` (joint name, rad) pairs set on top.
    """

    file: Path
    joints: tuple[str, ...]
    site: str | None = None
    body: str | None = None
    tool_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    keyframe_qpos: tuple[float, ...] | None = None
    joint_home: tuple[tuple[str, float], ...] = ()

    def home_qpos(self, model: Any) -> np.ndarray:
        """The home posture as ``model``'s qpos vector (``model``: this file compiled, a ``mujoco.MjModel``)."""
        import mujoco

        qpos = np.array(model.qpos0 if self.keyframe_qpos is None else self.keyframe_qpos, dtype=float)
        for name, angle in self.joint_home:
            qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]] = angle
        return qpos


def arm_file_of(robot: Any) -> ArmFile | None:
    """``robot``'s model file record (its ``arm_file()``), or None for a robot known only by its kinematics."""
    method = getattr(robot, "arm_file", None)
    return None if method is None else method()
