"""Every config table and the class that declares its settings (default, range, unit, meaning: :mod:`dmsnn.params`).

The network's own tables are declared by the classes the network description is made of (``network.stdp`` by
:class:`~dmsnn.model.StdpRule`, ...); the others here. :data:`SECTIONS` lists them all, in the order ``dmsnn
config`` prints them; :func:`defaults` is the config every file is merged over (a config file only needs the keys
it changes), and :func:`section` a validated table as its typed object. ``dmsnn config --reference`` writes the
table of every setting (docs/settings.md, :mod:`dmsnn.settings_reference`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .engine import BACKENDS
from .engine.options import TABLES as ENGINE_TABLES
from .model.layouts import LAYOUTS
from .model.layouts.base import PAPER_NEURONS_PER_BUNDLE
from .model.layouts.conjunctive import ConjunctiveLayout
from .model.network import DriveSpec, InhibitionSpec, SynapseSpec, TimingSpec
from .model.neurons import NEURON_TABLE
from .model.stdp import StdpRule
from .params import (
    BOOLEAN,
    SEED,
    SEEDS,
    choice,
    choices,
    layout_param,
    number,
    number_or_choice,
    numbers,
    pair,
    pair_or_data,
    param,
    params_of,
)

# Where trials happen: "kinematic", the robot's own fk and Jacobian (any [robot]); "camera", the MuJoCo arm seen by
# the rendered RGB-D camera (or the real UR3 and RealSense), whose task space is what the camera sees; "cable", a
# deformable cable shaped by a gripper and seen by a camera, whose task space is its shape's features.
WORLDS = ("kinematic", "camera", "cable")
TARGET_SETS = ("random", "far")  # [shape_servo] target_set: the cable world's start / target pairs
COUNT = number(1, 10_000_000, integer=True)
SPEED = number(0.0, 100.0, lo_open=True)
# The paper's 2-DOF arm (§III-B): the default [robot]. A robot table is checked by the robot factory, whose keys
# depend on its kind, and is replaced whole by a config's [robot].
DEFAULT_ROBOT = {"kind": "planar", "link_lengths_m": [0.3, 0.3], "joint_ranges_deg": [[0.0, 90.0], [30.0, 120.0]]}


@dataclass(frozen=True)
class Engine:
    """Which simulator runs the network (not in the paper)."""

    backend: str = param("numba", choice(*BACKENDS), "", '"numba" (fast) or "brian2" (the reference)')


@dataclass(frozen=True)
class Network:
    """The layout, the bundles' size and coding ranges, the two neuron types."""

    layout: str = param(
        "auto",
        choice("auto", *LAYOUTS),
        "",
        '"separate": 1-D bundles (the paper\'s); "conjunctive": joint (theta, direction) code; "auto": conjunctive '
        "for an arm of more than 2 joints, else separate (docs/layouts.md)",
    )
    neurons_per_bundle: int = layout_param(
        PAPER_NEURONS_PER_BUNDLE,
        number(2, 4096, integer=True),
        "",
        "neurons per bundle: the separate layout's inputs and outputs, the conjunctive layout's outputs",
        paper=True,
    )
    tuning_width_steps: float = param(1.5, number(0.0, 100.0, lo_open=True), "grid steps", "Gaussian tuning sigma")
    xdot_range: Any = param(
        [-1.0, 1.0], pair_or_data(-1e6, 1e6), "m/s", 'range of the task-velocity bundles ("data": training min/max)'
    )
    xdot_whitening: bool = param(False, BOOLEAN, "", "bundles code decorrelated xdot (not in the paper)")
    xdot_subspace: Any = param(
        "full",
        number_or_choice(1, 64, "full", "joints", integer=True),
        "",
        'xdot coordinates coded: "full" (every task dimension), "joints" (the n_joints principal directions of the '
        "training velocities: a task space larger than the arm's reach), or a count (not in the paper)",
    )
    xdot_basis: str = param(
        "principal",
        choice("principal", "regression"),
        "",
        'the coded subspace when smaller than the task: "principal" directions of the training velocities, or '
        '"regression": the rows of the least-squares map theta_dot ~ A xdot, one per joint (not in the paper)',
    )
    thetadot_range: Any = param(
        "data", pair_or_data(-1e6, 1e6), "rad/s", 'range of the output bundles ("data": training min/max)', paper=True
    )
    input_neuron: dict[str, Any] = param(
        {"a": 0.1, "b": 0.2, "c": -65.0, "d": 2.0}, NEURON_TABLE, "", "input neurons: fast spiking", paper=True
    )
    output_neuron: dict[str, Any] = param(
        {"a": 0.02, "b": 0.15, "c": -55.0, "d": 6.0}, NEURON_TABLE, "", "output neurons: tuned integrator", paper=True
    )


@dataclass(frozen=True)
class Training:
    """The babbling or paper samples and the STDP run."""

    iterations: int = param(3000, COUNT, "", "training samples (Itr* for 2-DOF)", paper=True)
    seed: int = param(0, SEED, "", "samples and initial state")
    data: str = param("paper", choice("paper", "babbling"), "", '"paper": random theta, unit xdot; "babbling"')
    speed_m_s: float = param(1.0, SPEED, "m/s", 'norm of xdot in "paper" data')
    checkpoint_every: int = param(300, COUNT, "iterations", "weights kept every so many iterations")
    mirror_velocities: bool = param(
        False, BOOLEAN, "", "flip (xdot, thetadot) on a random half of the samples (not in the paper)"
    )


@dataclass(frozen=True)
class Babbling:
    """Motor babbling (paper §II-B): random joint motions, sampled at the sensor's rate."""

    kappa_range_rad_s: list[float] = param([0.2, 1.0], pair(1e-6, 100.0), "rad/s", "joint speeds drawn in this range")
    sample_rate_hz: float = param(25.0, number(0.1, 10000.0), "Hz", "samples per second of babbling", paper=True)


@dataclass(frozen=True)
class Control:
    """The control network's clock and readout."""

    period_ms: float = param(20.0, number(1.0, 1000.0), "ms", "control update period", paper=True)
    readout_ms: float = param(100.0, number(1.0, 10000.0), "ms", "sliding spike-count window for decoding")
    warmup_ms: float = param(100.0, number(0.0, 10000.0), "ms", "the network settles on the first input")

    @property
    def period_s(self) -> float:
        """The control period (s)."""
        return self.period_ms / 1e3


@dataclass(frozen=True)
class OnlineLearningSettings:
    """Keep learning while servoing (not in the paper; docs/adaptation.md)."""

    enabled: bool = param(False, BOOLEAN, "", "servo commands use the adapting controller")
    buffer_size: int = param(
        3000, number(1, 1_000_000, integer=True), "samples", "replay buffer: the most recent learned samples"
    )
    iterations_per_period: int = param(
        1, number(0, 1000, integer=True), "", "STDP iterations replayed from the buffer per learned control period"
    )
    min_speed_m_s: float = param(
        0.02, number(0.0, 100.0), "m/s", "observed task speeds below this are not learned (mostly sensor noise)"
    )
    min_speed_ratio: float = param(
        0.5, number(0.0, 10.0), "", "nor those below this x the commanded speed (mostly null-space motion)"
    )
    min_error_deg: float = param(
        15.0, number(0.0, 180.0), "deg", "nor those moving within this angle of the commanded direction"
    )
    teacher_current: float = param(8.0, number(0.0, 1000.0), "x I*", "peak teaching current while learning online")
    coding_rate: float = param(
        0.0, number(0.0, 1.0), "", "step of the input coding's rank-1 refit per period past the speed gates (0: kept)"
    )
    seed: int = param(0, SEED, "", "replay draws and mirror signs")


@dataclass(frozen=True)
class Servo:
    """The kinematic servo protocol: targets, trials, the velocity command (paper §III-B); and, in every world, the
    loop's clock (``rate_hz``, its deadlines) and the latency of what the controller senses."""

    targets: int = param(15, number(1, 100000, integer=True), "", "targets per repeat", paper=True)
    repeats: int = param(5, number(1, 100000, integer=True), "", "repeats of the target set", paper=True)
    seed: int = param(100, SEED, "", "targets and start postures")
    max_steps: int = param(1500, COUNT, "periods", "control periods before a trial is called failed")
    success_mm: float = param(1.0, number(0.0, 1e6, lo_open=True), "mm", "success radius", paper=True)
    max_speed_m_s: float = param(0.1, SPEED, "m/s", "commanded speed kappa_x = min(max_speed, gain * ||e||)")
    gain_per_s: float = param(2.0, number(0.0, 1e6, lo_open=True), "1/s", "gain on the distance to the target")
    path_gain_per_s: float | str = param(
        "auto",
        number_or_choice(0.0, 1e6, "auto"),
        "1/s",
        'pull back to the straight line (0: the paper\'s loop; "auto": 10 for an arm with spare joints, else 0)',
    )
    integral_gain_per_s: float | str = param(
        "auto",
        number_or_choice(0.0, 1e6, "auto"),
        "1/s",
        "integral of the sensed velocity's shortfall (0: the paper's loop; \"auto\": 2 with spare joints, else 0)",
    )
    rate_hz: float = param(
        0.0,
        number(0.0, 10_000.0),
        "Hz",
        "steps per second on the wall clock, every world (0: as fast as computed; docs/rate.md); the loop period is "
        "then 1 / rate_hz",
    )
    max_miss_fraction: float = param(
        0.2, number(0.0, 1.0), "", "a trial stops when more of the last miss_window steps than this missed the period"
    )
    miss_window: int = param(50, number(1, 100_000, integer=True), "steps", "the sliding window of max_miss_fraction")
    sensor_delay_ms: float = param(
        0.0, number(0.0, 10_000.0), "ms", "what the controller senses is this old (the loop period converts to steps)"
    )
    sensor_jitter_ms: float = param(
        0.0, number(0.0, 10_000.0), "ms", "each step's delay drawn uniformly within +-this of sensor_delay_ms"
    )
    sensor_delay_seed: int = param(0, SEED, "", "the jitter's draws")
    joint_ranges: str = param(
        "held",
        choice("held", "free"),
        "",
        '"held": a joint stops at its range; "free": joints pass it (the paper\'s §III-B test states no ranges)',
    )
    limit_escape: str = param(
        "none",
        choice("none", "resolve"),
        "",
        '"resolve": while a joint is held, the others re-solve v_d on a sensed Jacobian (docs/kinematic.md)',
    )


@dataclass(frozen=True)
class Reproduce:
    """What ``dmsnn reproduce planar2dof`` trains: the output neurons' b, seeds, longer and other-layout runs."""

    output_b: list[float] = param([0.1, 0.15, 0.2], numbers(-1.0, 1.0), "", "output neurons' b (Fig. err_trials)", True)
    seeds: list[int] = param([0, 1, 2], SEEDS, "", "training seeds")
    extra_iterations: int = param(
        3000, number(0, 10_000_000, integer=True), "", "b = 0.15 also trained this much longer (stability)"
    )
    extra_layouts: list[str] = param(["conjunctive"], choices(*LAYOUTS), "", "layouts also trained beside network's")


@dataclass(frozen=True)
class Summation:
    """The layout-selection task (paper §III-A)."""

    value_range: list[float] = param([0.0, 1.0], pair(-1e6, 1e6), "", "n1, n2 drawn here; n_sum codes twice it")
    neurons_per_bundle: int = param(20, number(2, 256, integer=True), "", "N: layout (a) has 2N inputs, (b) N^2")
    iterations: int = param(3000, COUNT, "", "training samples")
    test_samples: int = param(200, number(1, 1_000_000, integer=True), "", "test sums")
    seeds: list[int] = param([0, 1, 2], SEEDS, "", "training seeds")
    settle_ms: float = param(100.0, number(0.0, 10000.0), "ms", "after a new test input, before counting")
    readout_ms: float = param(100.0, number(1.0, 10000.0), "ms", "spike-count window for the decoded sum")


@dataclass(frozen=True)
class World:
    """Where trials happen (not in the paper)."""

    kind: str = param(
        "kinematic",
        choice(*WORLDS),
        "",
        '"kinematic": the robot\'s fk and Jacobian; "camera": the rendered RGB-D camera; "cable": a cable\'s shape',
    )


@dataclass(frozen=True)
class Camera:
    """The simulated D415 (OpenCV convention)."""

    pos_m: list[float] = param([0.34, -1.35, 0.29], numbers(-100.0, 100.0), "m", "camera position, world frame")
    look_at_m: list[float] = param([0.34, -0.112, 0.29], numbers(-100.0, 100.0), "m", "the point it looks at")
    width: int = param(640, number(16, 4096, integer=True), "px", "image width")
    height: int = param(480, number(16, 4096, integer=True), "px", "image height")
    focal_px: float = param(615.0, number(1.0, 100000.0), "px", "focal length (D415 colour stream at 640x480)")
    depth_noise_m: float = param(0.0, number(0.0, 1.0), "m", "Gaussian depth noise")
    roll_deg: float = param(0.0, number(-360.0, 360.0), "deg", "rotation about the optical axis (right-handed)")


@dataclass(frozen=True)
class Vision:
    """The marker tracker (OpenCV)."""

    hsv_lo: list[float] = param([40, 80, 40], numbers(0, 255), "", "green marker, OpenCV HSV low bound (H 0..179)")
    hsv_hi: list[float] = param([85, 255, 255], numbers(0, 255), "", "HSV high bound")
    blur_ksize: int = param(5, number(1, 99, integer=True), "px", "Gaussian blur kernel")
    morph_ksize: int = param(3, number(1, 99, integer=True), "px", "morphological opening kernel")
    min_area_px: float = param(20.0, number(0.0, 1e7), "px^2", "smallest marker blob")
    marker_radius_m: float = param(0.02, number(0.0, 1.0), "m", "marker radius (depth to its centre)")
    depth_window_px: int = param(1, number(0, 50, integer=True), "px", "half-width of the depth median window")
    filter_lambda: float = param(
        0.5, number(0.0, 1.0, lo_open=True), "", "first-order filter gain on the position", paper=True
    )


@dataclass(frozen=True)
class VisualServo:
    """The camera servo protocol (paper §IV)."""

    task: str = param("planar", choice("planar", "spatial"), "", '"planar": image x1, x2; "spatial": and depth')
    targets: int = param(20, number(1, 100000, integer=True), "", "targets")
    seed: int = param(100, SEED, "", "targets and start postures")
    max_time_s: float = param(20.0, number(0.1, 3600.0), "s", "a trial fails after this long")
    success_px: float = param(
        3.0, number(0.0, 1000.0, lo_open=True), "px", "success: within this in each image coordinate", paper=True
    )
    success_depth_mm: float = param(
        5.0, number(0.0, 1000.0, lo_open=True), "mm", "and within this in depth (spatial)", paper=True
    )
    max_speed_m_s: float = param(0.1, number(0.0, 10.0, lo_open=True), "m/s", "largest commanded speed")
    gain_per_s: float = param(2.0, number(0.0, 1000.0, lo_open=True), "1/s", "gain on the error")
    gif_stride: int = param(3, number(1, 1000, integer=True), "frames", "every so many control frames into the GIF")
    move_speed_rad_s: float = param(
        0.5, number(0.0, math.pi, lo_open=True), "rad/s", "joint speed to each trial's start posture"
    )
    move_timeout_s: float = param(30.0, number(0.1, 3600.0), "s", "that motion fails if it takes longer")


@dataclass(frozen=True)
class Cable:
    """The cable world's object (not in the paper): a planar cable of capsule links in the vertical x-z plane,
    clamped at the origin pointing +x and welded at its other end to a gripper at pose (x, z, pitch), seen along +y
    by an orthographic camera (docs/shape.md). The defaults are the shipped cable; preset cable-shape-soft is a
    softer, heavier, longer one, preset cable-shape-rolled the shipped one seen by a camera rolled 90 degrees.
    Declared here, checked as a whole by :class:`dmsnn.worlds.cable.CableSpec`."""

    length_m: float = param(0.30, number(0.05, 2.0), "m", "cable length")
    n_links: int = param(20, number(4, 200, integer=True), "", "capsule links joined by spring hinges")
    radius_m: float = param(0.004, number(1e-4, 0.1), "m", "capsule radius (at most half a link)")
    mass_kg: float = param(0.030, number(1e-4, 5.0), "kg", "mass of the whole cable")
    bend_stiffness_nm_per_rad: float = param(0.35, number(1e-4, 100.0), "N m/rad", "spring of each hinge")
    damping_nms_per_rad: float = param(0.02, number(1e-5, 10.0), "N m s/rad", "damping of each hinge")
    armature_kgm2: float = param(2e-5, number(0.0, 1.0), "kg m^2", "hinge armature: stable springs at timestep_s")
    timestep_s: float = param(0.002, number(1e-4, 0.01), "s", "physics time step")
    weld_timeconst_s: float = param(0.004, number(2e-4, 1.0), "s", "the soft weld to the gripper (>= 2 time steps)")
    gravity_m_s2: float = param(9.81, number(0.0, 50.0), "m/s^2", "gravity, along -z")
    x_range_m: list[float] = param([0.17, 0.27], pair(0.0, 2.0), "m", "gripper box: x")
    z_range_m: list[float] = param([-0.10, 0.06], pair(-2.0, 2.0), "m", "gripper box: z")
    pitch_range_rad: list[float] = param(
        [-math.pi / 4, math.pi / 4], pair(-math.pi / 2, math.pi / 2), "rad", "gripper box: pitch from +x towards +z"
    )
    home: list[float] = param([0.22, -0.02, 0.0], numbers(-2.0, 2.0), "m, m, rad", "the pose of the reset")
    settle_tol_rad_s: float = param(2e-3, number(1e-6, 1.0), "rad/s", "settled: every hinge slower than this")
    settle_cap_steps: int = param(1500, number(5, 1_000_000, integer=True), "steps", "a move that has not settled")
    max_submove_m: float = param(0.004, number(1e-4, 0.05), "m", "moves are cut into settled sub-moves of this")
    max_submove_rad: float = param(math.radians(4.0), number(1e-4, 0.5), "rad", "... and of this turn")
    snap_ratio: float = param(5.0, number(1.0, 1000.0), "", "a snap: the shape moved this many times the gripper")
    image_width_px: int = param(400, number(16, 4096, integer=True), "px", "camera image width")
    image_height_px: int = param(320, number(16, 4096, integer=True), "px", "camera image height")
    pixels_per_m: float = param(1000.0, number(10.0, 1e5), "px/m", "orthographic scale")
    camera_center_m: list[float] = param([0.14, -0.05], numbers(-2.0, 2.0), "m", "image centre (x, z)")
    camera_roll_deg: float = param(
        0.0,
        number(-180.0, 180.0),
        "deg",
        "the camera turned about its axis after calibration: the sensed shape turns by this about the image centre",
    )


@dataclass(frozen=True)
class ShapeServo:
    """The cable world's shape features and servo protocol (not in the paper; docs/shape.md)."""

    features: str = param(
        "fourier", choice("fourier", "points"), "", '"fourier": the T-RO series of the centre line; "points": 3 points'
    )
    harmonics: int = param(2, number(0, 20, integer=True), "", "Fourier harmonics N: 2 (N + 1) features")
    points: int = param(41, number(8, 2000, integer=True), "", "centre-line points, equally spaced in arc length")
    sensor: str = param(
        "vision", choice("vision", "truth"), "", '"vision": rendered image through OpenCV; "truth": the simulator\'s'
    )
    babble_samples: int = param(3000, COUNT, "", "babbling moves toward random poses in the gripper box")
    targets: int = param(20, number(1, 100000, integer=True), "", "targets (shapes at random poses)")
    seed: int = param(100, SEED, "", "targets and start poses")
    target_set: str = param(
        "random",
        choice(*TARGET_SETS),
        "",
        '"random": start and target poses uniform in the gripper box; "far": only the pairs of the same draws whose '
        "start shape is at least far_min_rms_mm (contour RMS) from the target's",
    )
    far_min_rms_mm: float = param(
        65.0,
        number(0.0, 300.0, lo_open=True),
        "mm",
        'the "far" set\'s least start contour RMS: the top quarter of random pairs (75th percentile 63-66 mm, '
        "truth sensor, 200 pairs each of seeds 1 and 2)",
    )
    max_steps: int = param(150, number(1, 100000, integer=True), "", "a trial fails after this many gripper moves")
    success_rms_mm: float = param(2.0, number(0.0, 100.0, lo_open=True), "mm", "success: contour RMS below this")
    max_step_mm: float = param(3.0, number(0.0, 50.0, lo_open=True), "mm", "largest gripper move in x and in z")
    max_step_deg: float = param(3.0, number(0.0, 30.0, lo_open=True), "deg", "largest gripper turn")
    gain: float = param(0.5, number(0.0, 2.0, lo_open=True), "", "each step asks for this fraction of the error")
    period_s: float = param(0.1, number(0.0001, 10.0), "s", "the time a step stands for: velocities are moves / period")


@dataclass(frozen=True)
class Hardware:
    """The real UR arm of ``--robot ur:HOST`` (docs/hardware.md)."""

    max_joint_speed_rad_s: float = param(
        0.6, number(0.0, math.pi, lo_open=True), "rad/s", "URArm's limit on every command (the UR3's slowest: pi)"
    )


SECTIONS: dict[str, type] = {
    "engine": Engine,
    **{table: options for options, table in ENGINE_TABLES.items()},  # each backend's own: declared with the engine
    "network": Network,
    "network.conjunctive": ConjunctiveLayout,
    "network.timing": TimingSpec,
    "network.drive": DriveSpec,
    "network.synapses": SynapseSpec,
    "network.stdp": StdpRule,
    "network.inhibition": InhibitionSpec,
    "training": Training,
    "training.babbling": Babbling,
    "control": Control,
    "control.online_learning": OnlineLearningSettings,
    "servo": Servo,
    "reproduce": Reproduce,
    "summation": Summation,
    "world": World,
    "camera": Camera,
    "vision": Vision,
    "visual_servo": VisualServo,
    "cable": Cable,
    "shape_servo": ShapeServo,
    "hardware": Hardware,
}
"""Every config table (dotted name, ``robot`` apart) and the class that declares its settings."""


def _node(cfg: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    node = cfg
    for part in name.split("."):
        node = node[part]
    return node


def section(cfg: Mapping[str, Any], name: str) -> Any:
    """The validated table ``name`` of ``cfg`` as its class's object (its settings, not its sub-tables; not
    ``network.conjunctive``, whose layout :func:`~dmsnn.model.layouts.make_layout` builds for a task)."""
    cls = SECTIONS[name]
    node = _node(cfg, name)
    return cls(**{key: node[key] for key in params_of(cls)})


def defaults() -> dict[str, Any]:
    """The default config: every declared setting at its default (as a config file writes it), the paper's arm."""
    out: dict[str, Any] = {"robot": copy.deepcopy(DEFAULT_ROBOT)}
    for name, cls in SECTIONS.items():
        node = out
        for part in name.split("."):
            node = node.setdefault(part, {})
        node.update({key: copy.deepcopy(p.default) for key, p in params_of(cls).items()})
    return out
