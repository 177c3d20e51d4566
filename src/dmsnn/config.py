"""Experiment configuration: TOML files, command-line overrides and validation.

A config is a nested dict with the sections ``robot``, ``engine``, ``network``, ``training``, ``control``,
``servo`` and the experiments' own. :func:`load_config` merges a file over the built-in defaults
(:func:`dmsnn.settings.defaults`), applies ``--set section.key=value`` overrides, and validates every value with
the check its setting declares (:mod:`dmsnn.params`), raising :class:`~dmsnn.errors.ConfigError` with the field
name and allowed range.
"""

from __future__ import annotations

import copy
import os
import stat
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from .errors import ConfigError
from .model.layouts import LAYOUTS, Task, make_layout
from .model.layouts.base import AUTO_KEYS, paper_values
from .model.layouts.conjunctive import AUTO_WEIGHT_SCALES
from .model.neurons import DEFAULT_MODEL
from .params import number, params_of, toml_value
from .settings import SECTIONS, defaults

Validator = Callable[[str, Any], Any]
SCHEMA: dict[str, dict[str, Validator]] = {
    name: {key: p.check for key, p in params_of(cls).items()} for name, cls in SECTIONS.items()
}
"""Every settable key, by dotted section, with its check (``robot`` is checked by the robot factory); declared by
the classes of :data:`dmsnn.settings.SECTIONS`."""

CLI_FLAGS: dict[str, Validator] = {
    "workers": number(1, 64, integer=True),
    "bench_iterations": number(1, 20_000, integer=True),  # bounds the (iterations x neurons) current array
    "tune_max_steps": number(1, 100, integer=True),
    "tune_e_th": number(0.0, 10.0, lo_open=True),
    "current": number(-1000.0, 1000.0),
    "crosscheck_seconds": number(0.001, 600.0, lo_open=True),  # simulated control time
    "crosscheck_iterations": number(1, 100_000, integer=True),
    "crosscheck_targets": number(1, 1000, integer=True),
}
"""Validators of the command-line numbers that are not config keys (their defaults live in argparse)."""


def preset_names() -> list[str]:
    """Names of the configs shipped in :mod:`dmsnn.presets` (without ``.toml``)."""
    return sorted(p.name[:-5] for p in resources.files("dmsnn.presets").iterdir() if p.name.endswith(".toml"))


MAX_CONFIG_BYTES = 1 << 20  # a config is a page of TOML; a larger file is not one (and is not read whole)


def read_text_file(path: str | Path, what: str) -> str:
    """The UTF-8 text of a small regular file (at most MAX_CONFIG_BYTES), ConfigError naming ``what`` otherwise:
    a pipe or a device would block the read or never end, and nothing dmsnn reads as text is large. The file is
    opened without blocking and checked on its open descriptor, so a name swapped for a pipe after a check of the
    name cannot block the read."""
    path = Path(path)
    try:
        if path.is_dir():
            raise ConfigError(f"{what} {path} is a directory, not a TOML file")
        if not path.exists():
            raise ConfigError(f"{what} {path}: no such file")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as f:
            info = os.fstat(f.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise ConfigError(f"{what} {path} is not a regular file (a pipe or a device): give a TOML file")
            data = f.read(MAX_CONFIG_BYTES + 1)
        if len(data) > MAX_CONFIG_BYTES:
            raise ConfigError(f"{what} {path} is larger than {MAX_CONFIG_BYTES >> 20} MiB: not a config file")
        return data.decode("utf-8")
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
    if out["network"]["layout"] == "auto":
        out["network"]["layout"] = auto_layout(robot.n_joints)[0]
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
    out = defaults()
    if "robot" in cfg:  # a robot is described whole: its keys depend on its kind
        out["robot"] = {}
    _merge(out, cfg)
    return out


def load_config(source: str | Path | Mapping[str, Any] | None = None, overrides: Iterable[str] = ()) -> dict[str, Any]:
    """Defaults ← file or preset name (or dict) ← overrides, validated."""
    return validate(merged_config(source, overrides))


def merged_config(source: str | Path | Mapping[str, Any] | None, overrides: Iterable[str]) -> dict[str, Any]:
    """Defaults ← file or preset name (or dict) ← overrides, as given (not validated: "auto" still "auto"), the
    file's ``[with_layout.NAME]`` values of the run's layout taken in beneath the overrides."""
    given = _given(source)
    cfg = with_defaults({k: v for k, v in given.items() if k != "with_layout"})
    overrides = list(overrides)
    keys = {".".join(parse_override(text)[0]) for text in overrides}
    for old, key in OLD_CONJUNCTIVE_KEYS.items():
        if f"network.conjunctive.{old}" in keys:
            raise ConfigError(
                f"network.conjunctive.{old} is {key} since dmsnn 0.20 (one key for every layout): set that"
            )
    apply_overrides(cfg, overrides)
    _take_layout_values(cfg, given, keys)
    return cfg


def _given(source: str | Path | Mapping[str, Any] | None) -> dict[str, Any]:
    """The config file or preset (or dict) as given, its 0.19 keys migrated (:func:`_migrated_0_19`)."""
    if source is None:
        return {}
    return _migrated_0_19(copy.deepcopy(dict(source)) if isinstance(source, Mapping) else _read(source))


# The keys of [network.conjunctive] that dmsnn 0.19 had for values of the network's own keys, with the key each is
# now; with that layout they replaced those keys (its outgoing budget replaced the incoming one too)
OLD_CONJUNCTIVE_KEYS = {
    "s": "network.stdp.s",
    "input_current": "network.drive.input_current",
    "input_floor": "network.drive.input_floor",
    "rest_snap_mv": "network.drive.rest_snap_mv",
    "neurons_per_bundle": "network.neurons_per_bundle",
    "outgoing_budget": "network.synapses.outgoing_budget",
}


def _migrated_0_19(given: dict[str, Any]) -> dict[str, Any]:
    """A config as written for dmsnn 0.19, whose ``[network.conjunctive]`` set the network's values for that layout:
    each such key becomes the same value in ``[with_layout.conjunctive]`` (``false`` for the output size or the rest
    snap meant the network's own: the file's, else the paper's). ConfigError where the file sets the network's own
    key to another value (one of the two was ignored), and for ``centres_weight_scale`` (now ``weight_scale``,
    whose "auto" depends on the posture code)."""
    network = given.get("network")
    conj = network.get("conjunctive") if isinstance(network, dict) else None
    if not isinstance(conj, dict):
        return given
    if "centres_weight_scale" in conj:
        raise ConfigError(
            "network.conjunctive.centres_weight_scale is network.conjunctive.weight_scale since dmsnn 0.20 (one "
            f'multiplier; "auto": {AUTO_WEIGHT_SCALES}, by the posture code): set that one'
        )
    file_values = _leaves(given)
    for old in [k for k in OLD_CONJUNCTIVE_KEYS if k in conj]:
        key, value = OLD_CONJUNCTIVE_KEYS[old], conj.pop(old)
        if value is False or value is None:
            value = file_values.get(key, paper_values()[key])
        pairs = {key: value} | ({"network.synapses.incoming_budget": False} if old == "outgoing_budget" else {})
        for new, v in pairs.items():
            if new in file_values and file_values[new] != v:
                raise ConfigError(
                    f"network.conjunctive.{old} = {toml_value(value)} (dmsnn 0.19's key for the conjunctive layout) "
                    f"and {new} = {toml_value(file_values[new])}: one key holds this value now; keep {new} (or give "
                    "the conjunctive layout its own in [with_layout.conjunctive])"
                )
            set_value(given, ["with_layout", "conjunctive", *new.split(".")], v, "[with_layout.conjunctive]")
    return given


def _take_layout_values(cfg: dict[str, Any], given: Mapping[str, Any], overridden: set[str]) -> None:
    """Set in ``cfg`` (in place) the values the file gives in ``[with_layout.NAME]`` for the run's layout
    (``network.layout``, "auto" resolved on ``cfg``'s robot), each a key of :data:`AUTO_KEYS` checked as that key,
    unless ``--set`` gives it (``overridden``). ConfigError for another key, an unknown layout, or a value the file
    also gives as the key itself, differently."""
    from .robots import make_robot

    tables = given.get("with_layout", {})
    if not isinstance(tables, dict):
        raise ConfigError("[with_layout] must be a table of layout names")
    scoped: dict[str, dict[str, Any]] = {}
    for name, table in tables.items():
        if name not in LAYOUTS or not isinstance(table, dict):
            raise ConfigError(f"[with_layout.{name}]: a table per layout, one of {sorted(LAYOUTS)}")
        scoped[name] = _leaves(table)
        for key, value in scoped[name].items():
            if key not in AUTO_KEYS:
                raise ConfigError(
                    f"with_layout.{name}.{key}: only the keys whose default depends on the layout may be given for "
                    f"one layout: {list(AUTO_KEYS)}"
                )
            section, field = key.rsplit(".", 1)
            SCHEMA[section][field](f"with_layout.{name}.{key}", value)
    layout = cfg["network"]["layout"]
    if not isinstance(layout, str):
        return  # validate refuses it, naming network.layout
    if layout == "auto":
        try:
            layout = auto_layout(make_robot(cfg["robot"]).n_joints)[0]
        except (ValueError, TypeError, KeyError):  # validate refuses the robot, naming the field
            return
    file_values = _leaves({k: v for k, v in given.items() if k != "with_layout"})
    for key, value in scoped.get(layout, {}).items():
        if key in file_values and file_values[key] != value:
            raise ConfigError(
                f"with_layout.{layout}.{key} = {toml_value(value)} and {key} = {toml_value(file_values[key])}: "
                f"give one of them"
            )
        if key not in overridden:
            set_value(cfg, key.split("."), value, f"with_layout.{layout}.{key}")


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
CONTROLLERS = ("dmsnn", "pinv", "linear")  # the arms' worlds: the network and the two references
# the cable world: no model to take pinv(J) from; "dmsnn-adapting" learns online even where
# control.online_learning.enabled is false
SHAPE_CONTROLLERS = ("dmsnn", "dmsnn-adapting", "broyden", "fd-jacobian", "linear")

# servo.path_gain_per_s and servo.integral_gain_per_s = "auto" on an arm with spare joints (1/s): chosen on the
# UR5e's and the Panda's held-out servo seeds 300-700 (docs/layouts.md)
AUTO_LOOP_GAINS_PER_S = (10.0, 2.0)


def auto_loop_gains(n_joints: int, task_dim: int) -> tuple[float, float]:
    """The servo loop's (path gain, integral gain) in 1/s that "auto" stands for: :data:`AUTO_LOOP_GAINS_PER_S` for
    an arm with spare joints (more joints than task dimensions: with one held at its range the others can bring
    the end effector back to the line), 0 for the others (the paper's loop)."""
    return AUTO_LOOP_GAINS_PER_S if n_joints > task_dim else (0.0, 0.0)


# network.layout = "auto": the conjunctive layout for an arm of more joints than this (a user's MJCF, DH or longer
# planar arm: its map depends on the posture, which one layer of separate 1-D bundles cannot learn), the paper's
# separate layout up to it (the paper's 2-DOF arm). Measured on held-out arms and seeds (docs/layouts.md)
AUTO_CONJUNCTIVE_ABOVE_JOINTS = 2


def auto_layout(n_joints: int) -> tuple[str, str]:
    """The layout ``network.layout = "auto"`` stands for on an arm of ``n_joints``, and why (for ``dmsnn config``)."""
    if n_joints > AUTO_CONJUNCTIVE_ABOVE_JOINTS:
        return "conjunctive", f"auto: {n_joints} joints, a posture-dependent map (separate 1-D bundles learn none)"
    return "separate", f"auto: {n_joints} joints, the paper's layout"


def _auto_resolved(
    cfg: Mapping[str, Any], requested: Mapping[str, Any], layout: Any, n_joints: int, task_dim: int
) -> dict[str, tuple[Any, str]]:
    """What each "auto" setting of ``requested`` (the config as given) stands for on this arm and layout (``cfg``
    validated): key → (value, why)."""
    out: dict[str, tuple[Any, str]] = {}
    if requested["network"]["layout"] == "auto":
        out["network.layout"] = auto_layout(n_joints)
    if cfg["network"]["layout"] == "conjunctive" and cfg["network"]["conjunctive"]["directions"] == "auto":
        out["network.conjunctive.directions"] = (layout.n_directions, f"auto: a {task_dim}-D task")
    if cfg["network"]["layout"] == "conjunctive" and cfg["network"]["conjunctive"]["weight_scale"] == "auto":
        out["network.conjunctive.weight_scale"] = (layout.control_weight_scale(), f"auto: {layout.posture[0]} code")
    values, given = layout.auto_values(), _leaves(cfg)
    for key in AUTO_KEYS:
        if given[key] == "auto":
            out[key] = (values[key], f"auto: {layout.name} layout")
    arm = f"auto: {n_joints} joints for a {task_dim}-D task"
    for key, value in zip(("path_gain_per_s", "integral_gain_per_s"), auto_loop_gains(n_joints, task_dim)):
        if cfg["servo"][key] == "auto":
            out[f"servo.{key}"] = (value, arm)
    return out


def effective_settings(source: str | Path | None = None, overrides: Iterable[str] = ()) -> list[tuple[str, Any, str]]:
    """Every setting of the validated config as (dotted key, value, where it came from), in the defaults' order.

    Where: ``default``, ``preset NAME`` or ``file PATH`` (the config given; ``[with_layout.NAME]`` added for a value
    the file gives for the run's layout only), ``--set``, or ``auto: ...`` for an "auto" setting, shown as the value
    it stands for on the config's robot and layout (``auto: conjunctive layout``...)."""
    from .robots import make_robot

    overrides = list(overrides)
    requested = merged_config(source, overrides)
    cfg = validate(requested)
    origin = {key: "default" for key in _leaves(defaults())}
    if source is not None:
        given = _given(source)
        if "robot" in given:  # a robot table is described whole: the defaults' robot keys are not in the config
            origin = {k: v for k, v in origin.items() if not k.startswith("robot.")}
        where = f"preset {source}" if str(source) in preset_names() else f"file {source}"
        scoped = given.pop("with_layout", {}).get(cfg["network"]["layout"], {})
        origin |= {key: where for key in _leaves(given)}
        origin |= {key: f"{where} [with_layout.{cfg['network']['layout']}]" for key in _leaves(scoped)}
    for text in overrides:
        origin[".".join(parse_override(text)[0])] = "--set"
    robot = make_robot(cfg["robot"])
    layout = make_layout(cfg["network"], Task.differential_map(robot.n_joints, robot.task_dim))
    auto = _auto_resolved(cfg, requested, layout, robot.n_joints, robot.task_dim)
    rows = []
    for key, value in _leaves(cfg).items():
        if key in auto:
            given = f"{toml_value('auto')}, {origin.get(key, 'default')}"  # what every "auto" key was given
            rows.append((key, auto[key][0], f"{auto[key][1]} [config: {given}]"))
        else:
            rows.append((key, value, origin.get(key, "default")))
    return rows


def dumps_toml(cfg: Mapping[str, Any]) -> str:
    """A validated config as TOML that :func:`load_config` reads back to the same dict (None → false), written by
    ``tomli_w``: every string escaped as TOML requires (newlines, quotes, control characters), so that no value
    can end its line and add keys of its own."""
    try:
        return tomli_w.dumps(_without_none(cfg))
    except (TypeError, ValueError) as exc:  # a value TOML has no type for (tomli_w raises TypeError)
        raise ConfigError(f"cannot write the config as TOML: {exc}") from exc


def _without_none(node: Any) -> Any:
    """``node`` with each None (a setting that is off) as False, as a config file says it."""
    if node is None:
        return False
    if isinstance(node, Mapping):
        return {k: _without_none(v) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [_without_none(v) for v in node]
    return node
