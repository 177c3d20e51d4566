"""The camera world: an arm (the paper's UR3, or any arm of a model file) seen by an RGB-D camera, in MuJoCo or on
the real UR3 + RealSense (docs/ur3.md), servoed in the image.

One module per job: :mod:`.rendered_arm` (any MuJoCo arm of a model file as velocity servos and a rendered RGB-D
camera), :mod:`.scene` (the MuJoCo scene of a config, the only one that imports :mod:`.rendered_arm`),
:mod:`.babbling` (recording and commanded motions through ``RobotArm`` + ``Camera``), :mod:`.dataset`
(the file format), :mod:`.calibration` (the camera rotation from babbling), :mod:`.servo_protocol`
(targets, controllers, trials), :mod:`.world` (one trial), :mod:`.devices` (``--robot`` / ``--camera``),
:mod:`.heldout` (the held-out protocol of sweeps), :mod:`.commands` (babble, train, servo).
"""

from .babbling import MotionTimeout, MoveSettings, check_arm, check_in_ranges, move_to, record_babbling
from .calibration import (
    CameraCalibration,
    encoder_camera_velocity,
    estimate_camera_rotation,
    procrustes_rotation,
    rotation_angle_deg,
)
from .commands import (
    CameraWorld,
    babble,
    babble_command,
    babbling_note,
    find_dataset,
    sample_period_s,
    servo_command,
    train_from_camera,
)
from .dataset import DATASET_VERSION, load_dataset, save_dataset
from .devices import DeviceChoice, open_devices, parse_devices
from .scene import make_scene, make_targets, true_camera_rotation
from .servo_protocol import babbled_targets, controllers_for, pixel_target, run_trials
from .world import CameraTrials, ServoTask

__all__ = [
    "DATASET_VERSION",
    "CameraCalibration",
    "CameraTrials",
    "CameraWorld",
    "DeviceChoice",
    "MotionTimeout",
    "MoveSettings",
    "ServoTask",
    "babble",
    "babble_command",
    "babbled_targets",
    "babbling_note",
    "check_arm",
    "check_in_ranges",
    "controllers_for",
    "encoder_camera_velocity",
    "estimate_camera_rotation",
    "find_dataset",
    "load_dataset",
    "make_scene",
    "make_targets",
    "move_to",
    "open_devices",
    "parse_devices",
    "pixel_target",
    "procrustes_rotation",
    "record_babbling",
    "rotation_angle_deg",
    "run_trials",
    "sample_period_s",
    "save_dataset",
    "servo_command",
    "train_from_camera",
    "true_camera_rotation",
]
