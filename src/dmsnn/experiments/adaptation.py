"""``dmsnn reproduce adaptation``: frozen vs online-learning DMSNN when the world changes after training.

The protocol is data (``adaptation.toml`` beside this module): each case names a preset and the
world wrappers (:mod:`dmsnn.worlds.perturbations`) that perturb its *world* (the camera's roll or
position, a link's length) while the model keeps what it learned in the unperturbed one. Per case,
``targets`` consecutive targets are servoed three times: by the frozen network, by the same network
learning online
(:class:`~dmsnn.control.online_learning.AdaptiveDmsnnController`, weights carried from target to
target) and by the analytic baseline with its now-stale calibration (the camera rotation estimated
from the unperturbed babbling, or the unperturbed arm's Jacobian). The planar arm also runs the
drift check: ``drift_targets`` targets, nothing perturbed, frozen vs adapting.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from ..config import load_config, parse_toml, read_text_file
from ..control.controllers import Controller, DmsnnController
from ..control.online_learning import AdaptiveDmsnnController
from ..control.protocol import run_targets
from ..control.servo import ServoReport, ServoSettings, Trial, trial_pairs
from ..control.visual_servo import VisualServoSettings
from ..errors import ConfigError
from ..outputs import write_json, write_text
from ..plotting import new_figure, save_figure
from ..robots import make_robot
from ..sensing import MarkerTracker
from ..settings_tree import load_settings
from ..trained import TrainedModel
from ..training.trainer import train
from ..worlds import KinematicTrials, make_controller
from ..worlds import camera as ur3
from ..worlds.camera import CameraTrials, ServoTask
from ..worlds.camera.heldout import OracleCamera, OracleTracker
from ..worlds.perturbations import check_perturbation, perturb

PROTOCOL_FILE = "adaptation.toml"
PRESETS = ("ur3-planar", "planar2dof")  # the worlds a case may perturb: the UR3 seen by the camera, the paper's arm
MAX_TARGETS = 100_000  # targets per case (each a servo trial); more is a typo
QUICK = {"targets": 6, "last": 3, "drift_targets": 10, "iterations": 1500}


@dataclass(frozen=True)
class Case:
    """One perturbation: its name, the preset whose world it perturbs, the world wrappers (tables with a
    ``wrapper`` key and its fields) applied in order."""

    name: str
    preset: str
    perturb: tuple[dict[str, Any], ...]


@dataclass(frozen=True)
class Protocol:
    """The whole experiment (``adaptation.toml``)."""

    targets: int
    last: int
    drift_targets: int
    layout: str
    ur3_sensing: str
    cases: tuple[Case, ...]


def read_protocol(path: str | Path) -> Protocol:
    """A protocol file in the shipped one's format (``--protocol``); ConfigError naming the file otherwise."""
    return load_protocol(read_text_file(path, "protocol"), str(path))


def load_protocol(text: str | None = None, where: str = PROTOCOL_FILE) -> Protocol:
    """The shipped protocol (or ``text``, TOML, named ``where`` in errors), validated: ConfigError naming the key
    otherwise."""
    raw = parse_toml(
        text if text is not None else resources.files(__package__).joinpath(PROTOCOL_FILE).read_text(), where
    )
    allowed = {"targets", "last", "drift_targets", "layout", "ur3_sensing", "cases"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]}; allowed: {sorted(allowed)}")
    for key in ("targets", "last", "drift_targets"):
        value = raw.get(key)
        if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= MAX_TARGETS:
            raise ConfigError(f"{where}: {key} must be an integer in [1, {MAX_TARGETS}], got {value!r}")
    if raw["last"] > raw["targets"]:
        raise ConfigError(f"{where}: last ({raw['last']}) must be at most targets ({raw['targets']})")
    if not isinstance(raw.get("layout"), str):
        raise ConfigError(f"{where}: layout must be a string naming network.layout, got {raw.get('layout')!r}")
    if raw.get("ur3_sensing") not in ("oracle", "rendered"):
        raise ConfigError(f"{where}: ur3_sensing must be 'oracle' or 'rendered', got {raw.get('ur3_sensing')!r}")
    cases = []
    for k, c in enumerate(raw.get("cases", [])):
        if not isinstance(c, dict) or set(c) != {"name", "preset", "perturb"}:
            raise ConfigError(f"{where}: cases[{k}] must have exactly the keys name, preset, perturb")
        if c["preset"] not in PRESETS:
            raise ConfigError(f"{where}: cases[{k}].preset must be one of {list(PRESETS)}, got {c['preset']!r}")
        perturb = c["perturb"]
        if not isinstance(perturb, list):
            raise ConfigError(f"{where}: cases[{k}].perturb must be a list of wrapper tables, got {perturb!r}")
        preset_cfg = load_config(c["preset"])
        for j, spec in enumerate(perturb):  # checked now: a typo is refused before any babbling or training
            check_perturbation(spec, preset_cfg, f"{where}: cases[{k}].perturb[{j}]")
        cases.append(Case(str(c["name"]), c["preset"], tuple(dict(spec) for spec in perturb)))
    names = [c.name for c in cases]
    if "none" not in names or len(set(names)) != len(names):
        raise ConfigError(f"{where}: cases need distinct names, one of them 'none' (nothing perturbed); got {names}")
    return Protocol(
        raw["targets"], raw["last"], raw["drift_targets"], str(raw["layout"]), raw["ur3_sensing"], tuple(cases)
    )


@dataclass
class TargetRun:
    """One controller over a case's consecutive targets: success and time to target (s, NaN if not reached)."""

    success: list[bool]
    time_s: list[float]

    def rate(self, last: int | None = None) -> float:
        s = self.success[-last:] if last else self.success
        return float(np.mean(s)) if s else float("nan")

    def median_time(self, last: int | None = None) -> float:
        t = np.array(self.time_s[-last:] if last else self.time_s)
        t = t[np.isfinite(t)]
        return float(np.median(t)) if len(t) else float("nan")


@dataclass
class Trained:
    """A preset's trained model (frozen weights), its config, and the UR3 camera rotation fitted from babbling."""

    cfg: dict[str, Any]
    model: TrainedModel
    rotation: np.ndarray | None = None


def _model_config(preset: str, protocol: Protocol, overrides: Sequence[str], quick: bool) -> dict[str, Any]:
    extra = [f"network.layout={protocol.layout}", *overrides]
    if quick:
        extra.append(f"training.iterations={QUICK['iterations']}")
        extra.append(f"training.checkpoint_every={QUICK['iterations']}")
    return load_config(preset, extra)


def check_model_configs(protocol: Protocol, overrides: Sequence[str], quick: bool) -> None:
    """Each case preset's model config, built before any work (ConfigError naming the field otherwise). The adapting
    condition must learn: ``control.online_learning.iterations_per_period`` 0 with ``coding_rate`` 0 (which servoing
    alone allows: it buffers and never replays, and keeps its coding) would make it a second frozen run."""
    for preset in dict.fromkeys(case.preset for case in protocol.cases):
        cfg = _model_config(preset, protocol, overrides, quick)
        online = cfg["control"]["online_learning"]
        count = online["iterations_per_period"]
        if count < 1 and online["coding_rate"] == 0:
            raise ConfigError(
                f"reproduce adaptation ({preset}): control.online_learning.iterations_per_period must be an integer "
                f"in [1, 1000] (the STDP iterations the adapting condition replays per control period), or "
                f"control.online_learning.coding_rate in (0, 1]; got {count} and 0"
            )


def train_world(
    preset: str,
    protocol: Protocol,
    overrides: Sequence[str],
    out: Path,
    quick: bool,
    dataset: str | Path | None,
    progress: bool,
) -> Trained:
    """Train the preset's model in its unperturbed world (UR3: on babbling recorded there, or ``dataset``)."""
    cfg = _model_config(preset, protocol, overrides, quick)
    if preset == "planar2dof":
        return Trained(cfg, train(load_settings(cfg), progress=progress).model)
    record = out / "babbling.npz"
    run = ur3.train_from_camera(cfg, dataset, record, progress=progress)
    data = ur3.load_dataset(Path(dataset) if dataset is not None else record, cfg)
    robot = make_robot(cfg["robot"])
    rotation = ur3.estimate_camera_rotation(data, robot, 1.0 / cfg["training"]["babbling"]["sample_rate_hz"]).rotation
    return Trained(cfg, run.model, rotation)


def _controllers(world: Trained, visual: bool) -> dict[str, Controller]:
    """The DMSNN frozen (learning off) and adapting (learning online; ``visual``: filtering as the visual loop
    does), the experiment's two conditions of the ``dmsnn`` controller, and the analytic baseline ``pinv`` with the
    unperturbed calibration (:func:`ur3.controllers_for`'s, or :func:`make_controller`'s pinv)."""
    model = world.model
    lam = world.cfg["vision"]["filter_lambda"] if visual else 1.0
    if visual:
        robot = make_robot(world.cfg["robot"])
        analytic = ur3.controllers_for(world.cfg, robot, model, world.rotation, ["pinv"])["pinv"]
    else:
        analytic = make_controller(model, "pinv")
    return {
        "frozen": DmsnnController(model),
        "adapting": AdaptiveDmsnnController(model, filter_lambda=lam),
        "pinv": analytic,
    }


def run_ur3_case(world: Trained, case: Case, protocol: Protocol, n_targets: int) -> dict[str, TargetRun]:
    """The case's perturbed UR3 world: seeded targets (the marker seen with the arm placed at random postures), and
    each controller from seeded random starts, in order."""
    cfg = load_config(world.cfg, [f"visual_servo.targets={n_targets}"])
    robot = make_robot(cfg["robot"])
    settings = VisualServoSettings.from_config(cfg)
    scene = ur3.make_scene(cfg)
    try:
        if protocol.ur3_sensing == "oracle":
            camera, tracker = OracleCamera(scene), OracleTracker(scene)
        else:
            camera, tracker = scene, MarkerTracker.from_config(cfg["vision"])
        camera_world = CameraTrials(scene, camera, tracker, settings, robot.joint_ranges_rad, scene.place)
        perturbed = perturb(camera_world, case.perturb)
        tasks = [ServoTask(start, target) for start, target in ur3.make_targets(cfg, scene, robot)]
        trials = run_targets(perturbed, _controllers(world, visual=True), tasks)
    finally:
        scene.close()
    return _target_runs(trials, lambda t: (bool(t.success), float(t.time_to_reach_s)))


def _target_runs(trials: Mapping[str, Sequence[Any]], outcome: Any) -> dict[str, TargetRun]:
    """Each controller's trials as a :class:`TargetRun` (``outcome(trial)``: success, time to target in s)."""
    out = {}
    for name, ts in trials.items():
        pairs = [outcome(t) for t in ts]
        out[name] = TargetRun([s for s, _ in pairs], [t for _, t in pairs])
    return out


def _planar_trials(world: Trained, specs: Sequence[Mapping[str, Any]], n_targets: int) -> dict[str, list[Trial]]:
    """Every controller of :func:`_controllers` over ``n_targets`` seeded targets of the arm perturbed by
    ``specs``, in order."""
    robot = make_robot(world.cfg["robot"])
    perturbed = perturb(KinematicTrials(robot, ServoSettings.from_config(world.cfg)), specs)
    pairs = trial_pairs(perturbed.robot, n_targets, world.cfg["servo"]["seed"])
    return run_targets(perturbed, _controllers(world, False), pairs)


def run_planar_case(world: Trained, case: Case, n_targets: int) -> dict[str, TargetRun]:
    """The case's perturbed planar arm: seeded reachable targets and starts, each controller in order."""
    period_s = ServoSettings.from_config(world.cfg).period_s
    trials = _planar_trials(world, case.perturb, n_targets)
    return _target_runs(trials, lambda t: (bool(t.success), t.steps * period_s if t.success else float("nan")))


def drift_check(world: Trained, n_targets: int) -> dict[str, Any]:
    """Nothing perturbed, ``n_targets`` planar targets in order: frozen vs adapting success and e_mean (mm)."""
    out: dict[str, Any] = {"n_targets": n_targets}
    for name, trials in _planar_trials(world, (), n_targets).items():
        if name != "pinv":
            s = ServoReport(name, trials).summary()
            out[name] = {key: s[key] for key in ("success_rate", "e_mean_mm", "sigma_servoing_mm", "median_steps")}
    return out


def case_summary(name: str, seqs: Mapping[str, TargetRun], last: int) -> dict[str, Any]:
    """The results.json entry of a case (the ``*_last`` keys: over the last ``last`` targets)."""
    f, a, b = seqs["frozen"], seqs["adapting"], seqs["pinv"]
    return {
        "name": name,
        "frozen_success_rate": f.rate(),
        "adapting_success_rate_last": a.rate(last),
        "adapting_median_time_s_last": a.median_time(last),
        "pinv_success_rate": b.rate(),
        "frozen_success_rate_last": f.rate(last),
        "frozen_median_time_s_last": f.median_time(last),
        "adapting_success_rate": a.rate(),
        "last": last,
        "trials": {k: {"success": v.success, "time_s": v.time_s} for k, v in seqs.items()},
    }


def report_markdown(results: Mapping[str, Any]) -> str:
    """The table of results.json."""
    last = results["protocol"]["last"]
    rows = [
        "## Online adaptation (`dmsnn reproduce adaptation`)",
        "",
        f"{results['protocol']['targets']} consecutive targets per case; adapting = success over the last {last}.",
        "",
        f"| case | frozen | frozen, last {last} | adapting, last {last} | adapting median time (s), last {last} | "
        "pinv (stale) |",
        "|---|---|---|---|---|---|",
    ]
    for c in results["cases"]:
        rows.append(
            f"| {c['name']} | {c['frozen_success_rate']:.0%} | {c['frozen_success_rate_last']:.0%} | "
            f"{c['adapting_success_rate_last']:.0%} | {c['adapting_median_time_s_last']:.2f} | "
            f"{c['pinv_success_rate']:.0%} |"
        )
    d = results["drift_planar"]
    rows += [
        "",
        f"Drift check, planar arm, {d['n_targets']} targets, nothing perturbed: frozen "
        f"{d['frozen']['success_rate']:.1%} (e_mean {d['frozen']['e_mean_mm']:.2f} mm), adapting "
        f"{d['adapting']['success_rate']:.1%} (e_mean {d['adapting']['e_mean_mm']:.2f} mm).",
    ]
    return "\n".join(rows) + "\n"


def reproduce(
    out_dir: str | Path,
    overrides: Sequence[str] = (),
    quick: bool = False,
    dataset: str | Path | None = None,
    progress: bool = True,
    protocol: Protocol | None = None,
) -> dict[str, Any]:
    """Train each preset once, run every case and the drift check; writes results.json, report.md, adaptation.png.

    ``overrides`` (``--set``) apply to the models of both presets; ``dataset``: a recorded UR3 babbling run."""
    t0 = time.perf_counter()
    protocol = protocol or load_protocol()
    check_model_configs(protocol, overrides, quick)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n, last, n_drift = (
        (QUICK["targets"], QUICK["last"], QUICK["drift_targets"])
        if quick
        else (protocol.targets, protocol.last, protocol.drift_targets)
    )
    worlds: dict[str, Trained] = {}
    cases, series = [], {}
    for case in protocol.cases:
        if case.preset not in worlds:
            if progress:
                print(f"training the {case.preset} model ({protocol.layout} layout) ...")
            worlds[case.preset] = train_world(case.preset, protocol, overrides, out, quick, dataset, progress)
        world = worlds[case.preset]
        if progress:
            print(f"case {case.name}: {n} targets, frozen / adapting / pinv ...")
        t1 = time.perf_counter()
        seqs = (
            run_ur3_case(world, case, protocol, n) if case.preset == "ur3-planar" else run_planar_case(world, case, n)
        )
        entry = case_summary(case.name, seqs, last)
        entry["wall_s"] = time.perf_counter() - t1
        cases.append(entry)
        series[case.name] = seqs
        if progress:
            print(
                f"  frozen {entry['frozen_success_rate']:.0%}, adapting last {last} "
                f"{entry['adapting_success_rate_last']:.0%}, pinv {entry['pinv_success_rate']:.0%}"
            )
    if "planar2dof" not in worlds:
        worlds["planar2dof"] = train_world("planar2dof", protocol, overrides, out, quick, None, progress)
    if progress:
        print(f"drift check: planar arm, {n_drift} targets, frozen / adapting ...")
    drift = drift_check(worlds["planar2dof"], n_drift)
    plot_adaptation(
        {k: {c: (v.success, v.time_s) for c, v in s.items()} for k, s in series.items()}, out / "adaptation.png"
    )
    results = {
        "experiment": "adaptation",
        "quick": quick,
        "protocol": {
            "targets": n,
            "last": last,
            "drift_targets": n_drift,
            "layout": protocol.layout,
            "ur3_sensing": protocol.ur3_sensing,
            "cases": [{"name": c.name, "preset": c.preset, "perturb": list(c.perturb)} for c in protocol.cases],
        },
        "online_learning": {p: w.cfg["control"]["online_learning"] for p, w in worlds.items()},
        "cases": cases,
        "drift_planar": drift,
        "timing": {"wall_s": time.perf_counter() - t0},
    }
    write_json(out / "results.json", results)
    write_text(out / "report.md", report_markdown(results))
    return results


def plot_adaptation(
    cases: Mapping[str, Mapping[str, tuple[Sequence[bool], Sequence[float]]]], out: Path, window: int = 5
) -> Path:
    """Fig. adaptation: per case (row), success (running mean over ``window`` targets) and time to target (s)
    against the target index, for each controller (frozen, adapting, pinv)."""
    fig = new_figure(9.0, 1.8 * len(cases) + 0.6)
    styles = {"frozen": ("tab:blue", "o"), "adapting": ("tab:red", "s"), "pinv": ("tab:gray", "^")}
    for row, (name, runs) in enumerate(cases.items()):
        left: Axes = fig.add_subplot(len(cases), 2, 2 * row + 1)
        right: Axes = fig.add_subplot(len(cases), 2, 2 * row + 2)
        for ctrl, (success, times) in runs.items():
            color, marker = styles.get(ctrl, ("black", "."))
            s = np.asarray(success, float)
            idx = np.arange(1, len(s) + 1)
            running = np.array([s[max(0, k - window + 1) : k + 1].mean() for k in range(len(s))])
            left.plot(idx, running, color=color, label=ctrl, linewidth=1.2)
            right.plot(idx, np.asarray(times, float), marker, color=color, markersize=3, linestyle="none", label=ctrl)
        left.set_ylim(-0.05, 1.05)
        left.set_ylabel(f"{name}\nsuccess")
        right.set_ylabel("time (s)")
        for ax in (left, right):
            ax.grid(True, alpha=0.3)
        if row == 0:
            left.legend(loc="lower right", fontsize="small")
            left.set_title(f"success, running mean of {window} targets", fontsize="small")
            right.set_title("time to target (reached only)", fontsize="small")
    left.set_xlabel("target")
    right.set_xlabel("target")
    fig.tight_layout()
    return save_figure(fig, out)

