"""Paper §IV on an arm seen by an RGB-D camera (the paper's UR3, or any arm of a model file): in MuJoCo, or on the
real UR3 + RealSense (docs/ur3.md).

One module per job: :mod:`.scene` (the MuJoCo scene, the only one that knows the simulator),
:mod:`.babbling` (recording and commanded motions through ``RobotArm`` + ``Camera``), :mod:`.dataset`
(the file format), :mod:`.calibration` (the camera rotation from babbling), :mod:`.servo_protocol`
(targets, controllers, trials), :mod:`.devices` (``--robot`` / ``--camera``), :mod:`.report` and
:mod:`.pipeline` (the commands).
"""

from .babbling import MotionTimeout, MoveSettings, check_arm, check_in_ranges, move_to, record_babbling
from .calibration import CameraCalibration, estimate_camera_rotation, procrustes_rotation, rotation_angle_deg
from .dataset import DATASET_VERSION, load_dataset, save_dataset
from .devices import DeviceChoice, open_devices, parse_devices
from .pipeline import babble, babble_command, quick_config, reproduce, servo_command, train_from_camera
from .report import report_markdown
from .scene import make_scene, make_targets
from .servo_protocol import ServoTask, babbled_targets, controllers_for, pixel_target, run_trials

__all__ = [
    "DATASET_VERSION",
    "CameraCalibration",
    "DeviceChoice",
    "MotionTimeout",
    "MoveSettings",
    "ServoTask",
    "babble",
    "babble_command",
    "babbled_targets",
    "check_arm",
    "check_in_ranges",
    "controllers_for",
    "estimate_camera_rotation",
    "load_dataset",
    "make_scene",
    "make_targets",
    "move_to",
    "open_devices",
    "parse_devices",
    "pixel_target",
    "procrustes_rotation",
    "quick_config",
    "record_babbling",
    "report_markdown",
    "reproduce",
    "rotation_angle_deg",
    "run_trials",
    "save_dataset",
    "servo_command",
    "train_from_camera",
]
