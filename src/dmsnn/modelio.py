"""Saving and loading trained models: one file per model, written atomically (:mod:`dmsnn.outputs`) and read as
untrusted input (:mod:`dmsnn.archives`), files of older format versions migrated as they are read.

A model file is a NumPy ``.npz`` archive holding the weights, the least-squares linear
map, the transform of the task velocities the xdot bundles code, the forward kinematics of
the training robot at a few training postures when the model records them
(``posture_theta``, ``posture_x``: what ``attach_robot`` checks a robot against), and a JSON
header (format version, full config, bundle ranges, provenance). Any file that cannot be
read back completely raises :class:`~dmsnn.errors.ModelFileError`.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .archives import NPZ_READ_ERRORS, Member, check_directory, check_members, npz_members
from .config import OLD_CONJUNCTIVE_KEYS, validate, with_defaults
from .engine import Weights
from .errors import ConfigError, ModelFileError
from .model.from_config import differential_map_layout
from .outputs import atomic_write, jsonable
from .settings_tree import Settings, load_settings
from .trained import PostureRecord, TrainedModel
from .training.memory import network_size

FORMAT = "dmsnn-model"
FORMAT_VERSION = 4
# version 1 had no xdot_transform (its bundles coded xdot itself: identity); versions 1 and 2 had
# no network.layout (the paper's separate layout: set at load, as the default is now "auto"). The posture record was
# optional up to version 3 (files written before it existed, or by train_samples, have none); since version 4 a model
# of the kinematic world must have one (its task space is its robot's fk: a record deleted would let it servo another
# arm unchecked). A kinematic-world file of an older version without one is refused, naming the dmsnn that reads it;
# camera and cable models (task spaces that are no fk) need none
READABLE_VERSIONS = (1, 2, 3, 4)
LAST_READER_WITHOUT_POSTURES = "0.17"  # the last dmsnn that reads a kinematic-world model without a posture record
MAX_HEADER_DEPTH = 32  # nesting of the JSON header (a config and provenance nest 4 or 5 deep)
MAX_RANGE = 1e6  # |value| of a bundle range in a model header (the bound of the settings' xdot_range)
# Conjunctive settings added since 0.6, each with the value that reproduces a file written before it existed (not
# today's default): dmsnn < 0.7 kept every input current (input_floor 0); dmsnn < 0.10 spread the centres over the
# joint box itself and drew training postures uniformly over it (centres_margin and edge_margin 0); dmsnn < 0.19 gave
# the layout the network's output size and rest snap (neurons_per_bundle and rest_snap_mv None: the network's own)
OLDER_CONJUNCTIVE = {
    "input_floor": 0.0,
    "centres_margin": 0.0,
    "edge_margin": 0.0,
    "neurons_per_bundle": None,
    "rest_snap_mv": None,
}


def save_model(model: TrainedModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` (``.npz``) atomically. A kinematic-world model without its posture record is
    refused (ConfigError): :func:`load_model` would refuse the file."""
    if model.postures is None and model.settings.world.kind == "kinematic":
        raise ConfigError(
            "a kinematic-world model is saved with its posture record (PostureRecord: the robot's fk at training "
            "postures, which load_model requires); train it with train(), or give train_samples postures="
        )
    header = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "config": model.settings.to_dict(),
        "ranges": model.ranges,
        "reference_speed_m_s": model.reference_speed_m_s,
        "iterations": model.iterations,
        "meta": model.meta,
    }
    arrays = {
        "header": np.frombuffer(json.dumps(jsonable(header)).encode(), dtype=np.uint8),
        "w_exc": model.weights.exc,
        "w_inh": model.weights.inh,
        "linear_map": model.linear_map,
        "xdot_transform": model.xdot_transform,
    }
    if model.postures is not None:
        arrays["posture_theta"] = model.postures.theta
        arrays["posture_x"] = model.postures.x
    return atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))


MAX_HEADER_BYTES = 16 << 20  # the JSON header: a config and provenance, never near this
FLOAT_KINDS = "f"  # weights, maps and postures: real floating point (complex or integer arrays are refused)



_FLOATS_2D = Member(2, FLOAT_KINDS, "real floating-point numbers")
MODEL_MEMBERS: Mapping[str, Member] = MappingProxyType(
    {
        "header": Member(1, "u", "bytes (uint8)", itemsize=1, max_bytes=MAX_HEADER_BYTES),
        **dict.fromkeys(("w_exc", "w_inh", "linear_map", "xdot_transform", "posture_theta", "posture_x"), _FLOATS_2D),
    }
)


def _declared_ok(path: Path, members: dict[str, tuple[tuple[int, ...], np.dtype]]) -> None:
    """Refuse, before any array is read, a file without the model's arrays, or with members of the wrong rank or
    kind, or larger than a model holds."""
    missing = [k for k in ("header", "w_exc", "w_inh", "linear_map") if k not in members]
    if missing:
        raise ModelFileError(f"model file {path} is not a dmsnn model (no {missing[0]} array)")
    check_members(f"model file {path}", members, MODEL_MEMBERS, "a model")


def _header(path: Path, raw: np.ndarray) -> dict[str, Any]:
    """The JSON header as a dict of the expected types (ModelFileError naming the first field that is not)."""
    try:
        header = json.loads(bytes(raw).decode())
    except (UnicodeDecodeError, ValueError) as exc:
        raise ModelFileError(f"model file {path}: its header is not JSON text ({exc})") from exc
    except RecursionError as exc:
        raise ModelFileError(f"model file {path}: its header nests too deeply to be a dmsnn header") from exc
    deep = _nesting_beyond(header, MAX_HEADER_DEPTH)
    if deep:
        raise ModelFileError(
            f"model file {path}: its header nests {deep} deeper than {MAX_HEADER_DEPTH} levels (a dmsnn header nests "
            "5 or 6)"
        )
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        what = header.get("format") if isinstance(header, dict) else type(header).__name__
        raise ModelFileError(f"model file {path} is not a dmsnn model (format {what!r})")
    if header.get("format_version") not in READABLE_VERSIONS:
        raise ModelFileError(
            f"model file {path} has format version {header.get('format_version')}, "
            f"this dmsnn reads versions {', '.join(map(str, READABLE_VERSIONS))}"
        )
    types = {"config": dict, "ranges": dict, "reference_speed_m_s": (int, float), "iterations": int, "meta": dict}
    for key, kind in types.items():
        value = header.get(key, {} if key == "meta" else None)
        if not isinstance(value, kind) or isinstance(value, bool):
            raise ModelFileError(f"model file {path}: header field {key!r} has the wrong type ({type(value).__name__})")
    if not 0 <= header["iterations"] <= 10**9 or not abs(header["reference_speed_m_s"]) < 1e300:
        raise ModelFileError(f"model file {path}: header iterations or reference_speed_m_s out of range")
    for name, pair in header["ranges"].items():
        _range_ok(path, name, pair)
    return header


def _nesting_beyond(value: Any, limit: int) -> str:
    """Where ``value`` (parsed JSON) nests deeper than ``limit`` lists and objects ("" nowhere), walked without
    recursion: a deep header must not make the checks after it recurse past Python's limit."""
    stack = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list)):
            if depth >= limit:
                return "arrays or objects"
            stack.extend((v, depth + 1) for v in (item.values() if isinstance(item, dict) else item))
    return ""


def _range_ok(path: Path, name: str, pair: Any) -> None:
    """A bundle range of the header: two numbers (not strings or booleans), lo < hi, within ±MAX_RANGE."""
    numbers = isinstance(pair, list) and len(pair) == 2
    numbers = numbers and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)
    if not (numbers and -MAX_RANGE <= pair[0] < pair[1] <= MAX_RANGE):
        shown = json.dumps(pair)[:80] if _nesting_beyond(pair, 4) == "" else "(nested)"
        raise ModelFileError(
            f"model file {path}: header ranges.{name[:40]} must be two numbers lo < hi in "
            f"[{-MAX_RANGE:g}, {MAX_RANGE:g}], got {shown}"
        )


def load_model(path: str | Path) -> TrainedModel:
    """Read a model file; ModelFileError if it is missing, corrupt, or of another format version.

    Member shapes and dtypes are read from the archive's ``.npy`` headers and checked (rank, real floats, the
    weights' shape against the network the config describes) before any array is inflated, so that a damaged or
    hostile file is refused without reading it whole."""
    path = Path(path)
    if path.is_dir():
        raise ModelFileError(f"model file {path} is a directory, not a model file")
    if not path.is_file():
        raise ModelFileError(f"model file {path} does not exist")
    try:
        check_directory(f"model file {path}", path, MODEL_MEMBERS, "a dmsnn model")
        members = npz_members(path)
        _declared_ok(path, members)
        with np.load(path, allow_pickle=False) as z:
            header = _header(path, z["header"])
            older = _world_of_older_files(
                _conjunctive_of_older_files(_layout_of_older_files(header["config"])), "posture_theta" in members
            )
            settings = load_settings(_validated_one_key(with_defaults(older), *members["linear_map"][0]))
            _posture_record_present(path, header, settings, "posture_theta" in members or "posture_x" in members)
            spec_shape = _network_shape(path, settings, members)
            w_exc, w_inh, lin = z["w_exc"], z["w_inh"], z["linear_map"]
            transform = z["xdot_transform"] if "xdot_transform" in z.files else np.eye(lin.shape[1])
            posture = [z[k] for k in ("posture_theta", "posture_x") if k in z.files]
    except ModelFileError:
        raise
    except ConfigError as exc:
        raise ModelFileError(f"model file {path} holds an invalid model: {exc}") from exc
    except NPZ_READ_ERRORS as exc:
        raise ModelFileError(f"model file {path} is corrupt or not a dmsnn model ({_read_error(exc)})") from exc
    try:
        model = TrainedModel(
            settings,
            header["ranges"],
            Weights(w_exc, w_inh),
            float(header["reference_speed_m_s"]),
            int(header["iterations"]),
            lin,
            transform,
            header.get("meta", {}),
            postures=_postures(path, posture, lin.shape),
        )
        spec = model.spec
    except (ConfigError, KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"model file {path} holds an invalid model: {exc}") from exc
    _robot_record_matches(path, settings, model.meta, lin.shape[0])
    if (spec.n_inputs, spec.n_outputs) != spec_shape:
        raise ModelFileError(f"model file {path}: its bundle ranges do not give the network its config describes")
    task_dim = lin.shape[1]
    coded = settings.coded_dim(lin.shape[0], task_dim)
    if transform.shape != (coded, task_dim) or not np.all(np.isfinite(transform)):
        raise ModelFileError(
            f"model file {path}: xdot_transform must be a finite ({coded}, {task_dim}) matrix, got shape "
            f"{transform.shape}"
        )
    _check_values(path, model, spec.synapses.c_e, spec.synapses.c_i)
    return model


def _network_shape(
    path: Path, settings: Settings, members: dict[str, tuple[tuple[int, ...], np.dtype]]
) -> tuple[int, int]:
    """(inputs, outputs) of the network the settings describe, which the declared weight shapes must equal."""
    lin_shape = members["linear_map"][0]
    try:
        n_inputs, n_outputs = network_size(settings, *lin_shape)
    except (ConfigError, KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"model file {path} holds an invalid model: {exc}") from exc
    for name in ("w_exc", "w_inh"):
        if members[name][0] != (n_inputs, n_outputs):
            raise ModelFileError(
                f"model file {path}: weights of shape {members[name][0]} do not fit the network ({n_inputs}, "
                f"{n_outputs})"
            )
    return n_inputs, n_outputs


def _posture_record_present(path: Path, header: dict[str, Any], settings: Settings, present: bool) -> None:
    """A kinematic-world model must carry its posture record (its task space is its robot's fk, which attach_robot
    checks against the record); a file of version 3 or older without one is refused naming the dmsnn that reads
    it."""
    if present or settings.world.kind != "kinematic":
        return
    version = header["format_version"]
    if version < FORMAT_VERSION:
        raise ModelFileError(
            f"model file {path} (format version {version}) has no posture record (posture_theta, posture_x), which "
            f"this dmsnn requires of a kinematic-world model; dmsnn {LAST_READER_WITHOUT_POSTURES} reads it "
            f"(pip install 'dmsnn=={LAST_READER_WITHOUT_POSTURES}.*'), or train it again"
        )
    raise ModelFileError(
        f"model file {path} has no posture record (posture_theta, posture_x), which a kinematic-world model of "
        f"format version {version} must have: it was removed; train the model again"
    )


def _robot_record_matches(path: Path, settings: Settings, meta: dict[str, Any], n_joints: int) -> None:
    """The header's record of the training robot (``meta.robot``) names the settings' robot kind (unless a custom
    robot) and the model's joint count. The cable world's record is of its gripper, which no ``[robot]`` builds."""
    record = meta.get("robot")
    if record is None or settings.world.kind == "cable":
        return
    if not isinstance(record, dict):
        raise ModelFileError(f"model file {path}: header meta.robot must be an object, got {type(record).__name__}")
    kind, config_kind = record.get("kind"), settings.robot["kind"]
    custom = isinstance(kind, str) and kind.startswith("custom")
    if not custom and kind != config_kind:
        raise ModelFileError(
            f"model file {path}: header meta.robot.kind {str(kind)[:40]!r} is not its config's robot.kind "
            f"{config_kind!r}"
        )
    if record.get("n_joints", n_joints) != n_joints:
        raise ModelFileError(
            f"model file {path}: header meta.robot.n_joints {str(record.get('n_joints'))[:20]} is not the model's "
            f"{n_joints} joints"
        )


def _world_of_older_files(config: Any, has_postures: bool) -> Any:
    """``config`` with the ``[world]`` it was trained in where it has none (written by dmsnn < 0.8, which chose the
    world from the robot's kind): a UR3 model trained on camera babbling (no posture record: its task space is the
    camera's) is of the camera world, every other model of the kinematic one."""
    if not isinstance(config, dict) or "world" in config:
        return config
    robot = config.get("robot")
    camera = isinstance(robot, dict) and robot.get("kind") == "ur3" and not has_postures
    return {**config, "world": {"kind": "camera" if camera else "kinematic"}}


def _layout_of_older_files(config: Any) -> Any:
    """``config`` with ``network.layout = "separate"`` where it names no layout (format 1 and 2 files: the paper's
    layout, the only one there was), not today's default "auto", which could stand for another on the same arm."""
    network = config.get("network") if isinstance(config, dict) else None
    if isinstance(network, dict) and "layout" not in network:
        return {**config, "network": {**network, "layout": "separate"}}
    return config


def _conjunctive_of_older_files(config: Any) -> Any:
    """``config`` with each :data:`OLDER_CONJUNCTIVE` setting it has none of set to its older value, where it is a
    file's of dmsnn 0.19 or older (whose ``[network.conjunctive]`` always holds ``s``: :data:`CONJUNCTIVE_0_19`)."""
    network = config.get("network") if isinstance(config, dict) else None
    conj = network.get("conjunctive") if isinstance(network, dict) else None
    if isinstance(conj, dict) and "s" in conj and not OLDER_CONJUNCTIVE.keys() <= conj.keys():
        return {**config, "network": {**network, "conjunctive": {**OLDER_CONJUNCTIVE, **conj}}}
    return config


# dmsnn 0.19's [network.conjunctive] keys for values of the network's own keys (dmsnn.config.OLD_CONJUNCTIVE_KEYS)
# and centres_weight_scale, each with the value 0.19 read where a file has none (its default)
CONJUNCTIVE_0_19 = {
    "s": 0.02,
    "input_current": 12.0,
    "input_floor": 0.05,
    "rest_snap_mv": 0.001,
    "neurons_per_bundle": 68,
    "outgoing_budget": 24.0,
    "centres_weight_scale": 64.0,
}


def _validated_one_key(config: Any, n_joints: int, task_dim: int) -> dict[str, Any]:
    """``config`` validated; where it is a file's of dmsnn 0.19 or older (its ``[network.conjunctive]`` holds
    :data:`CONJUNCTIVE_0_19` keys), those keys migrated as that version read them: with the conjunctive layout each
    one not off replaced the network's own key (the outgoing budget turned the incoming one off), and
    ``centres_weight_scale`` replaced ``weight_scale`` with the centres code; with the separate layout they were
    unused, and are dropped."""
    network = config.get("network") if isinstance(config, dict) else None
    conj = network.get("conjunctive") if isinstance(network, dict) else None
    if not isinstance(conj, dict) or not conj.keys() & CONJUNCTIVE_0_19.keys():
        return validate(config)
    conj = dict(conj)
    old = {key: conj.pop(key, value) for key, value in CONJUNCTIVE_0_19.items()}
    centres_scale = old.pop("centres_weight_scale")
    network = {k: dict(v) if isinstance(v, dict) else v for k, v in network.items()} | {"conjunctive": conj}
    if network.get("layout") == "conjunctive":
        for key, value in old.items():
            *parts, name = OLD_CONJUNCTIVE_KEYS[key].split(".")[1:]
            node = network.get(parts[0]) if parts else network
            if value is not None and isinstance(node, dict):
                node[name] = value
        if isinstance(network.get("synapses"), dict):
            network["synapses"]["incoming_budget"] = None
    validated = validate({**config, "network": network})
    if validated["network"]["layout"] == "conjunctive" and centres_scale != conj.get("weight_scale"):
        if differential_map_layout(validated, n_joints, task_dim).posture[0] == "centres":
            validated["network"]["conjunctive"]["weight_scale"] = centres_scale
            validated = validate(validated)
    return validated


def _postures(path: Path, arrays: list[np.ndarray], linear_shape: tuple[int, ...]) -> PostureRecord | None:
    """The posture record from its two arrays (none: a file without one), checked against the model's dimensions."""
    if not arrays:
        return None
    n_joints, task_dim = linear_shape
    if len(arrays) != 2:
        raise ModelFileError(f"model file {path}: posture_theta and posture_x must both be present or both absent")
    theta, x = (np.asarray(a, dtype=float) for a in arrays)
    if theta.ndim != 2 or theta.shape[1] != n_joints or x.shape != (len(theta), task_dim) or not len(theta):
        raise ModelFileError(
            f"model file {path}: posture record must be (k, {n_joints}) joint angles and (k, {task_dim}) positions, "
            f"got shapes {theta.shape} and {x.shape}"
        )
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(x))):
        raise ModelFileError(f"model file {path}: posture record contains NaN or inf")
    return PostureRecord(theta, x)


def _read_error(exc: BaseException) -> str:
    """What went wrong reading an archive, without numpy's advice to load untrusted pickles."""
    if isinstance(exc, zipfile.BadZipFile) or (isinstance(exc, ValueError) and "pickle" in str(exc)):
        return "not a NumPy .npz archive"
    return f"{type(exc).__name__}: {exc}"


def _check_values(path: Path, model: TrainedModel, c_e: float, c_i: float) -> None:
    """Weights finite and within their bounds [0, C_E] / [C_I, 0]; a positive reference speed; a finite linear map."""
    w = model.weights
    if not (np.all(np.isfinite(w.exc)) and np.all(np.isfinite(w.inh))):
        raise ModelFileError(f"model file {path}: weights contain NaN or inf")
    tol = 1e-9 * max(1.0, c_e, -c_i)
    if w.exc.min() < -tol or w.exc.max() > c_e + tol or w.inh.max() > tol or w.inh.min() < c_i - tol:
        raise ModelFileError(
            f"model file {path}: weights outside their bounds: excitatory in [{w.exc.min():g}, {w.exc.max():g}] "
            f"(allowed [0, {c_e:g}]), inhibitory in [{w.inh.min():g}, {w.inh.max():g}] (allowed [{c_i:g}, 0])"
        )
    if not (np.isfinite(model.reference_speed_m_s) and model.reference_speed_m_s > 0):
        raise ModelFileError(
            f"model file {path}: reference_speed_m_s must be a finite number > 0, got {model.reference_speed_m_s}"
        )
    if not np.all(np.isfinite(model.linear_map)):
        raise ModelFileError(f"model file {path}: linear_map contains NaN or inf")
