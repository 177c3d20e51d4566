"""Experiment configuration: TOML files, command-line overrides and validation.

A config is a nested dict with the sections ``robot``, ``engine``, ``network``,
``training``, ``control``, ``servo`` and the experiments' own. :func:`load_config` merges
a file over the built-in defaults (:data:`DEFAULTS`), applies ``--set section.key=value`` overrides, and validates every
value, raising :class:`~dmsnn.errors.ConfigError` with the field name and allowed range.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .model.layouts import LAYOUTS, Task, make_layout
from .model.layouts.conjunctive import POSTURE_CODES
from .model.neurons import DEFAULT_MODEL, NEURON_MODELS, neuron_from_table

Validator = Callable[[str, Any], Any]
# Where trials happen: "kinematic", the robot's own fk and Jacobian (any [robot]); "camera", the MuJoCo UR3 seen by
# the rendered RGB-D camera (or the real UR3 and RealSense), whose task space is what the camera sees.
WORLDS = ("kinematic", "camera")


def _finite(value: int | float) -> bool:
    """Whether a number is finite as a float (an integer too large for a float is not: TOML integers are unbounded)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _num(lo: float, hi: float, integer: bool = False, lo_open: bool = False) -> Validator:
    kind = "an integer" if integer else "a number"
    left = "(" if lo_open else "["

    def check(field: str, value: Any) -> Any:
        ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type or not _finite(value):
            raise ConfigError(f"{field} must be {kind} in {left}{lo}, {hi}], got {value!r}")
        if value < lo or value > hi or (lo_open and value == lo):
            raise ConfigError(f"{field} must be {kind} in {left}{lo}, {hi}], got {value!r}")
        return int(value) if integer else float(value)

    return check


def _bool(field: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{field} must be true or false, got {value!r}")
    return value


def _choice(*options: str) -> Validator:
    def check(field: str, value: Any) -> Any:
        if value not in options:
            raise ConfigError(f"{field} must be one of {list(options)}, got {value!r}")
        return value

    return check


def _optional(inner: Validator) -> Validator:
    """Accept ``false`` (TOML has no null), 0 or None as 'off', else validate with ``inner``."""

    def check(field: str, value: Any) -> Any:
        if value is None or value is False or value == 0:
            return None
        return inner(field, value)

    return check


def _range_or_data(field: str, value: Any) -> Any:
    if value == "data":
        return value
    pair = _pair(-1e6, 1e6)(field, value)
    return pair


def _pair(lo: float, hi: float) -> Validator:
    def check(field: str, value: Any) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ConfigError(f"{field} must be a pair [low, high] within [{lo}, {hi}], got {value!r}")
        a = _num(lo, hi)(field, value[0])
        b = _num(lo, hi)(field, value[1])
        if not a < b:
            raise ConfigError(f"{field} must have low < high, got {value!r}")
        return [a, b]

    return check


def _neuron(field: str, value: Any) -> Any:
    """A neuron table: ``model`` (default izhikevich) and exactly that model's parameters, each in its range."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"{field} must be a table of neuron parameters, got {value!r}")
    name = value.get("model", DEFAULT_MODEL)
    if name not in NEURON_MODELS:
        raise ConfigError(f"{field}.model must be one of {list(NEURON_MODELS)}, got {name!r}")
    model = NEURON_MODELS[name]
    keys = [p.name for p in model.parameters]
    if set(value) - {"model"} != set(keys):
        raise ConfigError(
            f"{field} ({name}) must have exactly the keys {', '.join(keys)}, got {sorted(value)}; a table that "
            f'changes the model replaces the old one, so give it whole: {field}={{model = "{name}", ...}}'
        )
    out = {"model": name} if "model" in value else {}
    for p in model.parameters:
        out[p.name] = _num(p.lo, p.hi, lo_open=p.lo_open)(f"{field}.{p.name}", value[p.name])
    try:
        neuron_from_table(out)
    except ValueError as exc:
        raise ConfigError(f"{field}: {exc}") from exc
    return out


def _seeds(field: str, value: Any) -> Any:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{field} must be a non-empty list of integers in [0, 2**32-1], got {value!r}")
    return [_num(0, 2**32 - 1, integer=True)(f"{field}[{k}]", v) for k, v in enumerate(value)]


def _layouts(field: str, value: Any) -> Any:
    if not isinstance(value, list):
        raise ConfigError(f"{field} must be a list of layout names from {list(LAYOUTS)}, got {value!r}")
    return [_choice(*LAYOUTS)(f"{field}[{k}]", v) for k, v in enumerate(value)]


def _floats(lo: float, hi: float) -> Validator:
    def check(field: str, value: Any) -> Any:
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{field} must be a non-empty list of numbers in [{lo}, {hi}], got {value!r}")
        return [_num(lo, hi)(f"{field}[{k}]", v) for k, v in enumerate(value)]

    return check


def _num_or_choice(lo: float, hi: float, *options: str, integer: bool = False) -> Validator:
    """One of ``options``, or a number (``integer``: an integer) in [lo, hi]."""
    kind = "an integer" if integer else "a number"

    def check(field: str, value: Any) -> Any:
        if isinstance(value, str):
            return _choice(*options)(field, value)
        try:
            return _num(lo, hi, integer=integer)(field, value)
        except ConfigError:
            raise ConfigError(
                f"{field} must be one of {list(options)} or {kind} in [{lo}, {hi}], got {value!r}"
            ) from None

    return check


def _scales_or_choice(*options: str) -> Validator:
    """One of ``options``, or a list of scales in [0, 1] with at least one above 0."""

    def check(field: str, value: Any) -> Any:
        if isinstance(value, str):
            return _choice(*options)(field, value)
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{field} must be one of {list(options)} or a list of numbers in [0, 1], got {value!r}")
        out = [_num(0.0, 1.0)(f"{field}[{k}]", v) for k, v in enumerate(value)]
        if max(out) <= 0:
            raise ConfigError(f"{field} must have a number above 0, got {value!r}")
        return out

    return check


# ranges shared by a general key and the conjunctive layout's key that replaces it
_INPUT_FLOOR = _num(0.0, 0.5)  # a fraction of the peak input current (docs/engine.md)
_INPUT_CURRENT = _num(0.0, 1000.0)
_STDP_S = _num(0.0, 100.0)
_BUDGET = _num(0.0, 1e9, lo_open=True)

SCHEMA: dict[str, dict[str, Validator]] = {
    "engine": {
        "backend": _choice("numba", "brian2"),
    },
    "engine.numba": {
        "skip_settled": _bool,
    },
    "engine.brian2": {
        "target": _choice("numpy", "cython"),
    },
    "network": {
        "layout": _choice(*LAYOUTS),
        "neurons_per_bundle": _num(2, 4096, integer=True),
        "tuning_width_steps": _num(0.0, 100.0, lo_open=True),
        "xdot_range": _range_or_data,
        "xdot_whitening": _bool,
        "thetadot_range": _range_or_data,
        "input_neuron": _neuron,
        "output_neuron": _neuron,
    },
    "network.conjunctive": {
        "joints_per_neuron": _num(0, 64, integer=True),
        "grid": _num(2, 256, integer=True),
        "width_steps": _num(0.0, 100.0, lo_open=True),
        "directions": _num_or_choice(2, 4096, "auto", integer=True),
        "direction_width_steps": _num(0.0, 100.0, lo_open=True),
        "input_current": _INPUT_CURRENT,
        "input_floor": _INPUT_FLOOR,
        "s": _STDP_S,
        "outgoing_budget": _BUDGET,
        "weight_scale": _num(0.0, 100.0, lo_open=True),
        "min_speed_fraction": _num(0.0, 1.0),
        "posture_code": _choice(*POSTURE_CODES),
        "max_input_neurons": _num(2, 1_000_000, integer=True),
        "centres_width": _num(0.0, 100.0, lo_open=True),
        "centres_weight_scale": _num(0.0, 100.0, lo_open=True),
        "joint_scales": _scales_or_choice("data", "equal"),
        "centres_margin": _num(0.0, 1.0),
        "edge_margin": _num(0.0, 1.0),
    },
    "network.timing": {
        "dt_ms": _num(0.01, 10.0),
        "substeps": _num(1, 100, integer=True),
        "iteration_ms": _num(1.0, 10000.0),
    },
    "network.drive": {
        "input_current": _INPUT_CURRENT,
        "teacher_current": _num(0.0, 1000.0),
        "output_bias": _num(0.0, 10.0),
        "input_floor": _INPUT_FLOOR,
    },
    "network.synapses": {
        "c_e": _num(0.0, 1000.0, lo_open=True),
        "c_i": _num(-1000.0, 0.0),
        "initial_e": _num(0.0, 1000.0),
        "initial_i": _num(-1000.0, 0.0),
        "inhibitory_update": _choice("same", "opposite"),
        "incoming_budget": _optional(_BUDGET),
        "outgoing_budget": _optional(_BUDGET),
    },
    "network.stdp": {
        "kind": _choice("symmetric", "antisymmetric"),
        "s": _STDP_S,
        "tau1_ms": _num(0.0, 1000.0, lo_open=True),
        "tau2_ms": _num(0.0, 1000.0, lo_open=True),
        "s_a": _num(0.0, 100.0),
        "s_b": _num(0.0, 100.0),
        "tau_a_ms": _num(0.0, 1000.0, lo_open=True),
        "tau_b_ms": _num(0.0, 1000.0, lo_open=True),
        "window_ms": _num(0.0, 1000.0, lo_open=True),
        "decay_sign": _choice("negative", "printed"),
        "pairing": _choice("nearest", "all"),
    },
    "network.inhibition": {
        "sigma_n": _num(0.0, 10.0, lo_open=True),
        "gain": _num(0.0, 1000.0),
    },
    "training": {
        "iterations": _num(1, 10_000_000, integer=True),
        "seed": _num(0, 2**32 - 1, integer=True),
        "data": _choice("paper", "babbling"),
        "speed_m_s": _num(0.0, 100.0, lo_open=True),
        "checkpoint_every": _num(1, 10_000_000, integer=True),
        "mirror_velocities": _bool,
    },
    "training.babbling": {
        "kappa_range_rad_s": _pair(1e-6, 100.0),
        "sample_rate_hz": _num(0.1, 10000.0),
    },
    "control": {
        "period_ms": _num(1.0, 1000.0),
        "readout_ms": _num(1.0, 10000.0),
        "warmup_ms": _num(0.0, 10000.0),
    },
    "control.online_learning": {
        "enabled": _bool,
        "buffer_size": _num(1, 1_000_000, integer=True),
        "iterations_per_period": _num(0, 1000, integer=True),
        "min_speed_m_s": _num(0.0, 100.0),
        "min_speed_ratio": _num(0.0, 10.0),
        "min_error_deg": _num(0.0, 180.0),
        "teacher_current": _num(0.0, 1000.0),
        "seed": _num(0, 2**32 - 1, integer=True),
    },
    "servo": {
        "targets": _num(1, 100000, integer=True),
        "repeats": _num(1, 100000, integer=True),
        "seed": _num(0, 2**32 - 1, integer=True),
        "max_steps": _num(1, 10_000_000, integer=True),
        "success_mm": _num(0.0, 1e6, lo_open=True),
        "max_speed_m_s": _num(0.0, 100.0, lo_open=True),
        "gain_per_s": _num(0.0, 1e6, lo_open=True),
        "path_gain_per_s": _num_or_choice(0.0, 1e6, "auto"),
        "integral_gain_per_s": _num_or_choice(0.0, 1e6, "auto"),
    },
    "summation": {
        "value_range": _pair(-1e6, 1e6),
        "neurons_per_bundle": _num(2, 256, integer=True),
        "iterations": _num(1, 10_000_000, integer=True),
        "test_samples": _num(1, 1_000_000, integer=True),
        "seeds": _seeds,
        "settle_ms": _num(0.0, 10000.0),
        "readout_ms": _num(1.0, 10000.0),
    },
    "world": {
        "kind": _choice(*WORLDS),
    },
    "camera": {
        "pos_m": _floats(-100.0, 100.0),
        "look_at_m": _floats(-100.0, 100.0),
        "width": _num(16, 4096, integer=True),
        "height": _num(16, 4096, integer=True),
        "focal_px": _num(1.0, 100000.0),
        "depth_noise_m": _num(0.0, 1.0),
        "roll_deg": _num(-360.0, 360.0),
    },
    "vision": {
        "hsv_lo": _floats(0, 255),
        "hsv_hi": _floats(0, 255),
        "blur_ksize": _num(1, 99, integer=True),
        "morph_ksize": _num(1, 99, integer=True),
        "min_area_px": _num(0.0, 1e7),
        "marker_radius_m": _num(0.0, 1.0),
        "depth_window_px": _num(0, 50, integer=True),
        "filter_lambda": _num(0.0, 1.0, lo_open=True),
    },
    "visual_servo": {
        "task": _choice("planar", "spatial"),
        "targets": _num(1, 100000, integer=True),
        "seed": _num(0, 2**32 - 1, integer=True),
        "max_time_s": _num(0.1, 3600.0),
        "success_px": _num(0.0, 1000.0, lo_open=True),
        "success_depth_mm": _num(0.0, 1000.0, lo_open=True),
        "max_speed_m_s": _num(0.0, 10.0, lo_open=True),
        "gain_per_s": _num(0.0, 1000.0, lo_open=True),
        "gif_stride": _num(1, 1000, integer=True),
        "move_speed_rad_s": _num(0.0, math.pi, lo_open=True),
        "move_timeout_s": _num(0.1, 3600.0),
    },
    "hardware": {
        "max_joint_speed_rad_s": _num(0.0, math.pi, lo_open=True),  # the UR3's slowest joint: 180 deg/s
    },
    "reproduce": {
        "output_b": _floats(-1.0, 1.0),
        "seeds": _seeds,
        "extra_iterations": _num(0, 10_000_000, integer=True),
        "extra_layouts": _layouts,
    },
}
"""Every settable key, by dotted section, with its validator (``robot`` is checked by the robot factory)."""

CLI_FLAGS: dict[str, Validator] = {
    "workers": _num(1, 64, integer=True),
    "bench_iterations": _num(1, 20_000, integer=True),  # bounds the (iterations x neurons) current array
    "tune_max_steps": _num(1, 100, integer=True),
    "tune_e_th": _num(0.0, 10.0, lo_open=True),
    "current": _num(-1000.0, 1000.0),
    "crosscheck_seconds": _num(0.001, 600.0, lo_open=True),  # simulated control time
    "crosscheck_iterations": _num(1, 100_000, integer=True),
    "crosscheck_targets": _num(1, 1000, integer=True),
}
"""Validators of the command-line numbers that are not config keys (their defaults live in argparse)."""


def _defaults() -> dict[str, Any]:
    text = resources.files("dmsnn.presets").joinpath("defaults.toml").read_text()
    return tomllib.loads(text)


def preset_names() -> list[str]:
    """Names of the configs shipped in :mod:`dmsnn.presets` (without ``.toml``)."""
    return sorted(
        p.name[:-5]
        for p in resources.files("dmsnn.presets").iterdir()
        if p.name.endswith(".toml") and p.name != "defaults.toml"
    )


MAX_CONFIG_BYTES = 1 << 20  # a config is a page of TOML; a larger file is not one (and is not read whole)


def read_text_file(path: str | Path, what: str) -> str:
    """The UTF-8 text of a small regular file (at most MAX_CONFIG_BYTES), ConfigError naming ``what`` otherwise:
    a pipe or a device would block the read or never end, and nothing dmsnn reads as text is large."""
    path = Path(path)
    try:
        if path.is_dir():
            raise ConfigError(f"{what} {path} is a directory, not a TOML file")
        if not path.exists():
            raise ConfigError(f"{what} {path}: no such file")
        if not path.is_file():
            raise ConfigError(f"{what} {path} is not a regular file (a pipe or a device): give a TOML file")
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{what} {path} is larger than {MAX_CONFIG_BYTES >> 20} MiB: not a config file")
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {path} is not UTF-8 text (byte {exc.start}): a TOML file is UTF-8") from exc
    except OSError as exc:  # a name the file system refuses (too long), no permission, ...
        raise ConfigError(f"{what} {str(path)[:200]} cannot be read: {exc.strerror or exc}") from exc


def parse_toml(text: str, what: str) -> dict[str, Any]:
    """TOML text as a dict; ConfigError naming ``what`` if it is not valid TOML or nests too deeply."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what} is not valid TOML: {exc}") from exc
    except RecursionError as exc:  # tomllib reads nested arrays and inline tables recursively
        raise ConfigError(f"{what} nests arrays or tables too deeply for a config") from exc


def _read(source: str | Path) -> dict[str, Any]:
    """A preset by its bare name, else a TOML file (:func:`read_text_file`). A file in the working directory named
    like a preset is refused rather than read in its place (a directory of that name, e.g. a run's output, cannot
    be a config)."""
    path = Path(source)
    try:
        exists, is_file = path.exists(), path.is_file()
    except OSError:  # a name too long for the file system: read_text_file below says so
        exists, is_file = True, False
    if str(source) in preset_names() and is_file:
        raise ConfigError(
            f"config {source!s} is the name of a preset and of a file in the working directory: write "
            f"./{source!s} for the file, or run elsewhere for the preset"
        )
    if str(source) in preset_names():
        resource = resources.files("dmsnn.presets").joinpath(f"{source}.toml")
        text, path = resource.read_text(), Path(str(resource))
    elif not exists:
        raise ConfigError(f"config {source!s}: no such file and not a preset (presets: {preset_names()})")
    else:
        text = read_text_file(path, "config")
    return _files_beside(parse_toml(text, f"config {source!s}"), path.parent)


def _files_beside(cfg: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``robot.file``, when relative, is read relative to the TOML file that names it: made absolute here, so that
    the config (and a model saved from it) means the same file from any working directory."""
    robot = cfg.get("robot")
    if isinstance(robot, dict) and isinstance(robot.get("file"), str) and robot["file"]:
        robot["file"] = str((folder / Path(robot["file"]).expanduser()).resolve())
    return cfg


def _switches_model(base: Mapping[str, Any], over: Mapping[str, Any]) -> bool:
    """Whether ``over`` names another neuron model than ``base``: its table then replaces the old one whole, as
    the two models' parameters have nothing in common."""
    return "model" in over and over["model"] != base.get("model", DEFAULT_MODEL)


def _merge(base: dict[str, Any], over: Mapping[str, Any], prefix: str = "") -> None:
    for key, value in over.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and isinstance(base.get(key), dict) and not _switches_model(base[key], value):
            _merge(base[key], value, dotted + ".")
        else:
            base[key] = copy.deepcopy(value)


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``section.key=value``; the value is read as a TOML literal, else kept as a string."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like section.key=value")
    path, raw = text.split("=", 1)
    keys = path.strip().split(".")
    if len(keys) < 2 or not all(keys):
        raise ConfigError(f"override {text!r}: the key must be dotted, e.g. training.iterations=500")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    except RecursionError as exc:
        raise ConfigError(f"override {text!r} nests arrays or tables too deeply") from exc
    return keys, value


def set_value(cfg: dict[str, Any], keys: Sequence[str], value: Any, what: str) -> None:
    """Set the dotted key ``keys`` of ``cfg`` to ``value`` (in place); ``what`` names the input in errors."""
    node = cfg
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{what}: {k} is not a section")
    node[keys[-1]] = value


def apply_overrides(cfg: dict[str, Any], overrides: Iterable[str]) -> None:
    """Set each ``section.key=value`` in ``cfg`` (in place)."""
    for text in overrides:
        set_value(cfg, *parse_override(text), f"override {text!r}")


def validate(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Return a validated deep copy of ``cfg``; unknown sections or keys are errors."""
    from .robots import arm_file_of, make_robot

    out: dict[str, Any] = copy.deepcopy(dict(cfg))
    known_top = {name.split(".")[0] for name in SCHEMA} | {"robot", "experiment"}
    for key in out:
        if key not in known_top:
            raise ConfigError(f"unknown config section [{key}]; allowed: {sorted(known_top)}")
    for section, fields in SCHEMA.items():
        node: Any = out
        for part in section.split("."):
            node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"[{section}] must be a table")
        subsections = {
            s.split(".")[-1] for s in SCHEMA if s.startswith(section + ".") and s.count(".") == section.count(".") + 1
        }
        for key in node:
            if key not in fields and key not in subsections:
                raise ConfigError(f"unknown key {section}.{key}; allowed: {sorted(fields) + sorted(subsections)}")
        for key, check in fields.items():
            if key not in node:
                raise ConfigError(f"{section}.{key} is required")
            node[key] = check(f"{section}.{key}", node[key])
    _check_experiment(out.get("experiment"))
    _check_timing(out)
    if "robot" not in out or not isinstance(out["robot"], dict):
        raise ConfigError('[robot] section is required (e.g. kind = "planar")')
    try:
        robot = make_robot(out["robot"])
    except ValueError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith("robot.") else f"robot.{msg}") from exc
    if out["world"]["kind"] == "camera" and arm_file_of(robot) is None:
        raise ConfigError(
            f'world.kind = "camera" renders the robot from its model file: it needs robot.kind "ur3" or "mjcf"; got '
            f'robot.kind {out["robot"].get("kind")!r}: use world.kind = "kinematic"'
        )
    # the layout's size, refused here before anything is allocated (robot.task_dim bounds the sensed task's)
    make_layout(out["network"], Task.differential_map(robot.n_joints, robot.task_dim))
    return out


def _check_experiment(section: Any) -> None:
    """``[experiment]`` is optional; when present it holds only ``name``, a non-empty string."""
    if section is None:
        return
    if not isinstance(section, dict):
        raise ConfigError("[experiment] must be a table with the key name")
    unknown = sorted(set(section) - {"name"})
    if unknown:
        raise ConfigError(f"unknown key experiment.{unknown[0]}; allowed: ['name']")
    if not isinstance(section.get("name"), str) or not section["name"]:
        raise ConfigError(f"experiment.name must be a non-empty string, got {section.get('name')!r}")


def _check_timing(cfg: Mapping[str, Any]) -> None:
    """Every simulated span must hold at least one step, and the readout at least one control period."""
    dt = cfg["network"]["timing"]["dt_ms"]
    spans = {
        "network.timing.iteration_ms": cfg["network"]["timing"]["iteration_ms"],
        "control.period_ms": cfg["control"]["period_ms"],
    }
    for field, value in spans.items():
        if value < dt:
            raise ConfigError(
                f"{field} ({value:g}) must be at least network.timing.dt_ms ({dt:g}): it needs one simulation step"
            )
    if cfg["control"]["readout_ms"] < cfg["control"]["period_ms"]:
        raise ConfigError(
            f"control.readout_ms ({cfg['control']['readout_ms']:g}) must be at least control.period_ms "
            f"({cfg['control']['period_ms']:g}): the readout counts whole control periods"
        )


def with_defaults(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``cfg`` completed with the current defaults for keys it lacks (configs saved by older versions)."""
    out = _defaults()
    if "robot" in cfg:  # a robot is described whole: its keys depend on its kind
        out["robot"] = {}
    _merge(out, cfg)
    return out


def load_config(source: str | Path | Mapping[str, Any] | None = None, overrides: Iterable[str] = ()) -> dict[str, Any]:
    """Defaults ← file or preset name (or dict) ← overrides, validated."""
    cfg = with_defaults({} if source is None else source if isinstance(source, Mapping) else _read(source))
    apply_overrides(cfg, overrides)
    return validate(cfg)


def _leaves(node: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The dotted keys of a nested table and their values (lists are values)."""
    out: dict[str, Any] = {}
    for key, value in node.items():
        if isinstance(value, Mapping):
            out |= _leaves(value, f"{prefix}{key}.")
        else:
            out[f"{prefix}{key}"] = value
    return out


# The controllers' names in every experiment, command and results file: the trained network (learning online where
# control.online_learning is on), the analytic resolved-rate baseline pinv(J) (in the camera world pinv(R^T J), R the
# camera rotation estimated from babbling), the reference linear map. Here, not in dmsnn.control, so that the command
# line's parser gets them without importing the controllers (0.16 s of its start-up).
CONTROLLERS = ("dmsnn", "pinv", "linear")

# servo.path_gain_per_s and servo.integral_gain_per_s = "auto" on an arm with spare joints (1/s): chosen on the
# UR5e's and the Panda's held-out servo seeds 300-700 (docs/layouts.md)
AUTO_LOOP_GAINS_PER_S = (10.0, 2.0)


def auto_loop_gains(n_joints: int, task_dim: int) -> tuple[float, float]:
    """The servo loop's (path gain, integral gain) in 1/s that "auto" stands for: :data:`AUTO_LOOP_GAINS_PER_S` for
    an arm with spare joints (more joints than task dimensions: with one held at its range the others can bring
    the end effector back to the line), 0 for the others (the paper's loop)."""
    return AUTO_LOOP_GAINS_PER_S if n_joints > task_dim else (0.0, 0.0)


def _auto_resolved(cfg: Mapping[str, Any], layout: Any, n_joints: int, task_dim: int) -> dict[str, tuple[Any, str]]:
    """What each "auto" setting of ``cfg`` stands for on this arm and layout: key → (value, why)."""
    out: dict[str, tuple[Any, str]] = {}
    if cfg["network"]["layout"] == "conjunctive" and cfg["network"]["conjunctive"]["directions"] == "auto":
        out["network.conjunctive.directions"] = (layout.n_directions, f"auto: a {task_dim}-D task")
    arm = f"auto: {n_joints} joints for a {task_dim}-D task"
    for key, value in zip(("path_gain_per_s", "integral_gain_per_s"), auto_loop_gains(n_joints, task_dim)):
        if cfg["servo"][key] == "auto":
            out[f"servo.{key}"] = (value, arm)
    return out


def effective_settings(source: str | Path | None = None, overrides: Iterable[str] = ()) -> list[tuple[str, Any, str]]:
    """Every setting of the validated config as (dotted key, value, where it came from), in the defaults' order.

    Where: ``default``, ``preset NAME`` or ``file PATH`` (the config given), ``--set``, or ``layout NAME`` for the
    keys the network layout replaces (the engine gets that value, not the config's: :meth:`Layout.config_overrides`;
    the config's value and origin follow in brackets), or ``auto: ...`` for an "auto" setting, shown as the value
    it stands for on the config's robot."""
    from .robots import make_robot

    overrides = list(overrides)
    cfg = load_config(source, overrides)
    origin = {key: "default" for key in _leaves(_defaults())}
    if source is not None:
        given = _read(source)
        if "robot" in given:  # a robot table is described whole: the defaults' robot keys are not in the config
            origin = {k: v for k, v in origin.items() if not k.startswith("robot.")}
        where = f"preset {source}" if str(source) in preset_names() else f"file {source}"
        origin |= {key: where for key in _leaves(given)}
    for text in overrides:
        origin[".".join(parse_override(text)[0])] = "--set"
    robot = make_robot(cfg["robot"])
    layout = make_layout(cfg["network"], Task.differential_map(robot.n_joints, robot.task_dim))
    replaced = layout.config_overrides()
    auto = _auto_resolved(cfg, layout, robot.n_joints, robot.task_dim)
    rows = []
    for key, value in _leaves(cfg).items():
        if key in replaced:
            rows.append((key, replaced[key], f"layout {layout.name} [config: {shown(value)}, {origin[key]}]"))
        elif key in auto:
            rows.append((key, auto[key][0], f"{auto[key][1]} [config: {shown(value)}, {origin.get(key, 'default')}]"))
        else:
            rows.append((key, value, origin.get(key, "default")))
    return rows


def shown(value: Any) -> str:
    """A setting as TOML writes it; None (a setting that is off) as ``false``, as a config file says it."""
    return "false" if value is None else _toml_value(value)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise ConfigError(f"cannot write {value!r} to TOML")


def dumps_toml(cfg: Mapping[str, Any]) -> str:
    """A validated config as TOML that :func:`load_config` reads back to the same dict (None → false)."""
    lines: list[str] = []

    def section(name: str, node: Mapping[str, Any]) -> None:
        scalars = {
            k: v for k, v in node.items() if not (isinstance(v, Mapping) and f"{name}.{k}".lstrip(".") in _TABLES)
        }
        if scalars:
            lines.append(f"[{name}]")
            lines.extend(f"{k} = {_toml_value(False if v is None else v)}" for k, v in scalars.items())
            lines.append("")
        for k, v in node.items():
            if k not in scalars:
                section(f"{name}.{k}", v)

    for top, node in cfg.items():
        section(top, node)
    return "\n".join(lines)


_TABLES = set(SCHEMA) | {"robot", "experiment"}
