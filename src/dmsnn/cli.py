"""The ``dmsnn`` command line (train, babble, servo, reproduce, sweep, tune, bench, crosscheck, export, import,
deploycheck, demo)."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import sys
import threading
from dataclasses import replace
from pathlib import Path
from typing import Any

from . import __version__
from .config import CONTROLLERS, SHAPE_CONTROLLERS, load_config, preset_names
from .errors import DmsnnError
from .settings import TARGET_SETS

TARGET_SET_KEY = ("shape_servo", "target_set")  # --target-set is checked as this config key
LOOP_FLAGS = (  # dmsnn servo's flags of the loop's clock and sensor latency: flag, argparse dest, [servo] key
    ("--rate", "rate", "rate_hz"),
    ("--sensor-delay-ms", "sensor_delay_ms", "sensor_delay_ms"),
    ("--sensor-jitter-ms", "sensor_jitter_ms", "sensor_jitter_ms"),
)
DEFAULT_CONFIG = "planar2dof"  # of the commands whose CONFIG may be left out (None until resolved: given or not)


_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")  # C0, DEL and C1: what a terminal may act on instead of show


def _shown(text: str, keep: str = "") -> str:
    """``text`` for the terminal: each control character but those in ``keep`` as its Python escape (``\\x1b``),
    so that a path or value printed cannot move the cursor, recolour the screen or forge a line of output."""
    return _CONTROL.sub(lambda m: m[0] if m[0] in keep else m[0].encode("unicode_escape").decode(), text)


def _say(text: str) -> None:
    """Print a message (lines: newlines kept) with its other control characters escaped (:func:`_shown`)."""
    print(_shown(text, keep="\n"))


def _add_config_args(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument(
        "config",
        nargs=None if required else "?",
        help=f"TOML file or preset name ({', '.join(preset_names())})" + ("" if required else f"; {DEFAULT_CONFIG}"),
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override any config value, e.g. --set training.iterations=500 (repeatable)",
    )


def _add_device_args(p: argparse.ArgumentParser) -> None:
    """``--robot``, ``--camera`` and ``--dry-run`` of the UR3 commands that move an arm."""
    p.add_argument("--robot", metavar="sim|ur:HOST", help="UR3: the MuJoCo arm (default) or a UR at HOST")
    p.add_argument(
        "--camera", metavar="sim|realsense[:SERIAL]", help="UR3: the rendered camera (default) or a RealSense"
    )
    p.add_argument("--dry-run", action="store_true", help="read the sensors, print the commands, send none")


def _flag(name: str, value: object, section: str, key: str) -> Any:
    """A command-line value checked by the validator of config key ``section.key`` (section "cli": CLI_FLAGS[key])."""
    from .config import CLI_FLAGS, SCHEMA

    return (CLI_FLAGS if section == "cli" else SCHEMA[section])[key](name, value)


def _given(value: object, default: object) -> object:
    """A flag's value, or ``default`` where it was not given (flags default to None, so a command can tell)."""
    return default if value is None else value


def _add_executor_args(p: argparse.ArgumentParser, workers: int | None, runs: str) -> None:
    """--workers N (an embedded Dask cluster) or --scheduler ADDRESS (a running one) for the parallel ``runs``."""
    where = p.add_mutually_exclusive_group()
    default = "the number of cores" if workers is None else str(workers)
    where.add_argument(
        "--workers", type=int, default=workers, help=f"{runs} run in this many local processes (default {default})"
    )
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help=f"{runs} run on the Dask cluster of this scheduler ('dask scheduler' + 'dask worker') instead",
    )


def _add_view_args(p: argparse.ArgumentParser, what: str) -> None:
    """``--view`` and ``--record FILE.rrd``: watch ``what`` in the Rerun viewer, live or later (docs/viewer.md)."""
    p.add_argument(
        "--view",
        action="store_true",
        help=f'watch {what} live in the Rerun viewer (spawned; the optional extra: pip install -e ".[viewer]")',
    )
    p.add_argument(
        "--record",
        metavar="FILE.rrd",
        help=f"save a Rerun recording of {what} here, written whole at the end (open it with: rerun FILE.rrd)",
    )


def _recording(args: argparse.Namespace, name: str) -> contextlib.AbstractContextManager[Any]:
    """The Rerun :class:`~dmsnn.viewer.Recording` of ``--view`` / ``--record`` (None without either), opened before
    any work so that a missing extra or an unwritable file is refused first."""
    if not args.view and args.record is None:
        return contextlib.nullcontext()
    from .modelio import check_output_file
    from .viewer import Recording

    if args.record is not None:
        check_output_file(args.record, "--record")
    return Recording(name, view=args.view, record_to=args.record)


def _executor(args: argparse.Namespace) -> Any:
    """The :class:`~dmsnn.execution.Executor` of --workers / --scheduler (connected on first use)."""
    from .execution import Executor, default_workers

    if args.scheduler is not None:
        return Executor(scheduler=args.scheduler)
    workers = min(default_workers(), 64) if args.workers is None else args.workers
    return Executor(workers=_flag("--workers", workers, "cli", "workers"))


def cmd_train(args: argparse.Namespace) -> int:
    from .modelio import check_output_file, save_model
    from .worlds import make_world

    cfg = load_config(args.config, args.overrides)
    check_output_file(args.out, "--out")
    out = Path(args.out)
    record_to = out.with_name(f"{out.stem}.babbling.npz")  # where a world that records its babbling saves it
    with _recording(args, f"train {out.name}") as recording:
        on_checkpoint = None
        if recording is not None:
            from .viewer import TrainingLog

            on_checkpoint = TrainingLog(recording)
        run = make_world(cfg).train(args.dataset, record_to, not args.quiet, _say, on_checkpoint)
    save_model(run.model, args.out)
    _say(
        f"trained {run.model.iterations} iterations in {run.wall_s:.1f} s "
        f"({run.ms_per_iteration:.3f} ms per iteration); model written to {args.out}"
    )
    return 0


def cmd_babble(args: argparse.Namespace) -> int:
    from .modelio import check_output_file
    from .worlds import make_world

    cfg = load_config(args.config, args.overrides)
    if args.out is None and not args.dry_run:
        raise DmsnnError("dmsnn babble needs --out DATA.npz (or --dry-run, which writes nothing)")
    if args.out is not None:
        check_output_file(args.out, "--out")
    make_world(cfg).babble(args.out, args.robot, args.camera, args.dry_run, log=_say)
    return 0


def cmd_servo(args: argparse.Namespace) -> int:
    from .modelio import check_output_file, load_model, write_json
    from .worlds import ServoRequest, make_world, with_cable

    watched = _recording(args, f"servo {Path(args.model).name}")
    model = load_model(args.model)
    if args.json:
        check_output_file(args.json, "--json")
    config = model.settings.to_dict()
    world = make_world(config if args.cable is None else with_cable(config, args.cable))
    section = world.protocol_section  # defaults: the model's own protocol

    def protocol(key: str, value: object) -> Any:
        """``--key`` checked by the schema, or the model's own ``[section].key`` when not given."""
        return config[section][key] if value is None else _flag(f"--{key}", value, section, key)

    request = ServoRequest(
        targets=protocol("targets", args.targets),
        seed=protocol("seed", args.seed),
        repeats=protocol("repeats", args.repeats) if "repeats" in config[section] else None,
        controller=args.controller,
        robot=args.robot,
        camera=args.camera,
        target_px=args.target_px,
        dataset=args.dataset,
        dry_run=args.dry_run,
        target_set=None if args.target_set is None else _flag("--target-set", args.target_set, *TARGET_SET_KEY),
        loop={
            key: _flag(flag, getattr(args, dest), "servo", key)
            for flag, dest, key in LOOP_FLAGS
            if getattr(args, dest) is not None
        },
    )
    with watched as recording:
        if recording is not None:
            from .viewer import ServoLog

            request = replace(request, observer=ServoLog(recording, model))
        summary = world.servo(model, args.model, request, log=_say)
    summary = {**summary, "layout": model.layout.name, "n_neurons": model.spec.n_neurons}  # the trained model's
    if args.cable is not None:
        summary["cable"] = args.cable
    if args.json:
        write_json(args.json, summary)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments.paper import reproduce_all, run_experiment
    from .modelio import check_output_dir

    check_output_dir(args.out, "--out")
    with _executor(args) as executor:
        if args.experiment == "adaptation":
            from .experiments.adaptation import read_protocol
            from .experiments.adaptation import reproduce as reproduce_adaptation

            if args.config:
                raise DmsnnError("reproduce adaptation trains its cases' presets; --set applies to both models")
            protocol = read_protocol(args.protocol) if args.protocol else None
            reproduce_adaptation(args.out, args.overrides, args.quick, args.dataset, protocol=protocol)
        elif args.protocol:
            raise DmsnnError("--protocol is the adaptation experiment's (reproduce adaptation --protocol FILE)")
        elif args.experiment == "shape":
            from .experiments.shape import reproduce as reproduce_shape

            cfg = load_config(args.config or "cable-shape", args.overrides)
            reproduce_shape(cfg, args.out, args.quick, args.dataset)
        elif args.experiment == "all":
            if args.config or args.overrides or args.dataset:
                raise DmsnnError(
                    "reproduce all runs every experiment with its own preset; --config, --set and --dataset "
                    "apply to one experiment"
                )
            reproduce_all(args.out, quick=args.quick, executor=executor)
        else:
            cfg = load_config(args.config or args.experiment, args.overrides)
            run_experiment(args.experiment, cfg, args.out, args.quick, executor, args.dataset)
    _say((Path(args.out) / "report.md").read_text())
    _say(f"results written to {args.out}/results.json")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .experiments.sweep import Sweep, parse_grid, parse_seeds, run_sweep
    from .modelio import check_output_dir

    base = load_config(args.config, args.overrides)
    seeds = [base["training"]["seed"]] if args.seeds is None else parse_seeds(args.seeds)
    sweep = Sweep.plan(base, parse_grid(args.grid), seeds, args.dataset)
    check_output_dir(args.out, "--out")
    with _executor(args) as executor:
        rows = run_sweep(sweep, args.out, executor)
    _say((Path(args.out) / "summary.md").read_text())
    failed = sum(r["status"] != "ok" for r in rows)
    _say(
        f"results written to {args.out}/results.csv"
        + (f" ({failed} failed runs: see the error column)" if failed else "")
    )
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench
    from .modelio import check_output_file, write_json

    if args.json:
        check_output_file(args.json, "--json")
    if args.loop:
        return _bench_loop(args)
    if args.presets is not None:
        raise DmsnnError("--presets names the presets of bench --loop; the engine bench takes --sizes")
    sizes = tuple(s.strip() for s in args.sizes.split(",")) if args.sizes else None
    res = run_bench(_flag("--iterations", args.iterations, "cli", "bench_iterations"), args.peers, sizes)
    for name, r in res.items():
        print(
            f"{name} ({r['layout']} layout): {r['n_neurons']} neurons, {r['ms_per_iteration']:.4f} ms per 80 "
            f"ms iteration "
            f"(target {r['target_ms']} ms, ratio {r['ratio_to_target']:.2f}; {r['speedup_vs_paper']:.0f}x "
            f"the paper's 10 ms; "
            f"{r['realtime_factor']:.0f}x real time); control: {r['control_ms_per_period']:.3f} ms per "
            f"{r['control_period_ms']:g} ms period ({r['control_realtime_factor']:.0f}x real time); with online "
            f"learning {r['control_learning_ms_per_period']:.3f} ms per period (budget "
            f"{r['control_learning_budget_ms']:g} ms); {r['control_spikes_per_period']:.0f} spikes and "
            f"{r['control_synaptic_events_per_period']:.0f} synaptic events per period"
        )
        print(
            f"  dense loop {r['dense_ms_per_iteration']:.4f} ms ({r['speedup_vs_dense']:.1f}x); input floor "
            f"{r['input_floor']:g}: {r['inputs_with_current_per_iteration']:.0f} inputs with current, "
            f"{r['spiking_inputs_per_iteration']:.0f} spiking, {r['spikes_per_iteration']:.0f} spikes per iteration; "
            f"with every input silent {r['output_layer_ms_per_iteration']:.4f} ms (the outputs and fixed work)"
        )
        if "threads_ms_per_iteration" in r:
            print(
                f"  on {r['threads']} threads (engine.numba.threads, exact): {r['threads_ms_per_iteration']:.4f} ms "
                f"per iteration ({r['threads_speedup']:.2f}x one thread); control "
                f"{r['threads_control_ms_per_period']:.3f} ms, with online learning "
                f"{r['threads_control_learning_ms_per_period']:.3f} ms per period"
            )
        if "previous_defaults" in r:
            print(
                f"  with the defaults of 0.18.0 (no rest snap, the network's output size: {r['previous_n_neurons']} "
                f"neurons; docs/engine.md): {r['previous_ms_per_iteration']:.4f} ms per iteration (today's "
                f"{r['ms_per_iteration'] / r['previous_ms_per_iteration']:.2f}x); control "
                f"{r['previous_control_ms_per_period']:.3f} ms, with online learning "
                f"{r['previous_control_learning_ms_per_period']:.3f} ms per period"
            )
        for peer, ms in r.get("peers", {}).items():
            figure = f"{ms:.3f} ms, dmsnn {ms / r['ms_per_iteration']:.0f}x faster" if isinstance(ms, float) else ms
            print(f"  {peer}: {figure}")
        if "best_peer" in r:
            print(f"  fastest peer: {r['best_peer']}, dmsnn {r['speedup_vs_best_peer']:.0f}x faster")
    if args.peers:
        print(
            "  (NEST runs an approximation of the network: its izhikevich neuron and stdp_nn_symm_synapse; "
            "Brian2 runs the same network as dmsnn: dmsnn crosscheck)"
        )
    if args.json:
        write_json(args.json, {k: dict(v) for k, v in res.items()})
    return 0


def _bench_loop(args: argparse.Namespace) -> int:
    """``dmsnn bench --loop``: every servo preset's step on the clock (:mod:`dmsnn.loop_bench`)."""
    from .loop_bench import loop_lines, run_loop_bench
    from .modelio import write_json

    if args.peers or args.sizes:
        raise DmsnnError("bench --loop times the servo presets' steps; --peers and --sizes are the engine bench's")
    presets = None if args.presets is None else [p.strip() for p in args.presets.split(",")]
    results = run_loop_bench(presets)
    print("\n".join(loop_lines(results)))
    if args.json:
        write_json(args.json, results)
    return 0


def cmd_crosscheck(args: argparse.Namespace) -> int:
    from .errors import ConfigError
    from .experiments.crosscheck import crosscheck, summary_lines
    from .modelio import check_output_file, load_model, write_json

    check_output_file(args.json, "--json")
    if args.model and args.config is not None:
        raise DmsnnError("give a CONFIG or --model MODEL, not both: a model is checked with its own config")
    model = load_model(args.model) if args.model else None
    cfg = load_config(model.settings.to_dict() if model else args.config or DEFAULT_CONFIG, args.overrides)
    iterations = _flag("--iterations", args.iterations, "cli", "crosscheck_iterations")
    if iterations > cfg["training"]["iterations"]:
        raise ConfigError(
            f"--iterations ({iterations}) must be at most training.iterations ({cfg['training']['iterations']}): "
            "the check replays the training stream"
        )
    result = crosscheck(
        cfg,
        _flag("--seconds", args.seconds, "cli", "crosscheck_seconds"),
        iterations,
        _flag("--targets", args.targets, "cli", "crosscheck_targets"),
        _flag("--target", args.target, "engine.brian2", "target"),
        model,
    )
    print("\n".join(summary_lines(result)))
    write_json(args.json, result)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from .export import export_nir, refuse_unexportable, sidecar_path
    from .export.nir_export import approximations, nir_module
    from .modelio import check_output_file, load_model

    nir_module()
    check_output_file(args.nir, "--nir")
    check_output_file(sidecar_path(args.nir), "--nir's sidecar")
    model = load_model(args.model)
    refuse_unexportable(model.spec)
    graph, side = export_nir(model, args.nir)
    _say(f"NIR graph written to {graph}, its sidecar to {side}; not carried exactly (docs/export.md):")
    for line in approximations(model.spec):
        _say(f"  - {line}")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    from .export import read_nir_model
    from .modelio import check_output_file, save_model

    check_output_file(args.out, "--out")
    model = read_nir_model(args.nir, args.sidecar)
    save_model(model, args.out)
    _say(f"model written to {args.out} ({model.spec.n_neurons} neurons, layout {model.layout.name})")
    return 0


def cmd_deploycheck(args: argparse.Namespace) -> int:
    from .export.spyx_runner import spyx_modules
    from .modelio import check_output_file, write_json

    spyx_modules()
    from .experiments.deployment import deployment_check, summary_lines

    if args.json:
        check_output_file(args.json, "--json")
    targets = None if args.targets is None else _flag("--targets", args.targets, "servo", "targets")
    seed = None if args.seed is None else _flag("--seed", args.seed, "servo", "seed")
    repeats = _flag("--repeats", args.repeats, "servo", "repeats")
    result = deployment_check(args.nir, args.sidecar, targets, repeats, seed, progress=True)
    _say("\n".join(summary_lines(result)))
    if args.json:
        write_json(args.json, result)
    return 0


def cmd_config(args: argparse.Namespace) -> int:
    from .config import effective_settings
    from .params import toml_value

    if args.reference:
        if args.config is not None or args.overrides or args.json:
            raise DmsnnError("config --reference prints every setting's declaration: give no CONFIG, --set or --json")
        from .settings import reference

        print(reference(), end="")
        return 0
    rows = effective_settings(args.config or DEFAULT_CONFIG, args.overrides)
    if args.json:
        print(json.dumps([{"key": k, "value": v, "from": w} for k, v, w in rows], indent=2))
        return 0
    lines = [(_shown(f"{k} = {toml_value(v)}"), _shown(where)) for k, v, where in rows]
    width = max(len(setting) for setting, _ in lines)
    for setting, where in lines:
        print(f"{setting:<{width}}  # {where}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .experiments.demo import run_demo
    from .modelio import check_output_dir
    from .worlds import servo_table

    cfg = load_config("planar2dof", args.overrides)
    out = check_output_dir(args.out, "--out")
    print(servo_table(run_demo(cfg, out)))
    _say(f"models, results.json, weights.png and servo_2d.png written to {out}/")
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    if args.neuron is not None:
        ignored = [flag for flag, value in (("--out", args.out), ("--max-steps", args.max_steps)) if value is not None]
        ignored += [flag for flag, value in (("CONFIG", args.config), ("--e-th", args.e_th)) if value is not None]
        if ignored or args.overrides:
            what = ", ".join(ignored + (["--set"] if args.overrides else []))
            raise DmsnnError(f"--neuron analyses one neuron and writes nothing; it takes none of: {what}")
        from .model.neurons import IzhikevichParams
        from .tuning.analysis import describe

        try:
            a, b, c, d = (float(x) for x in args.neuron.split(","))
        except ValueError as exc:
            raise DmsnnError(f"--neuron must be four numbers a,b,c,d, got {args.neuron!r}") from exc
        p = IzhikevichParams(**_flag("--neuron", {"a": a, "b": b, "c": c, "d": d}, "network", "input_neuron"))
        current = p.bifurcation_current if args.current is None else _flag("--current", args.current, "cli", "current")
        info = describe(p, current)
        print(json.dumps(info, indent=2) if args.json else info["note"])
        return 0
    if args.out is None:
        raise DmsnnError("dmsnn tune CONFIG needs --out DIR (or use --neuron a,b,c,d for one neuron)")
    from .experiments.algorithm1 import TuneSettings
    from .experiments.tuning import run_tune
    from .modelio import check_output_dir
    from .tuning.analysis import izhikevich_neuron

    cfg = load_config(args.config or DEFAULT_CONFIG, args.overrides)
    izhikevich_neuron(cfg["network"]["output_neuron"], "network.output_neuron")  # before the executor starts
    check_output_dir(args.out, "--out")
    settings = TuneSettings(
        max_steps=_flag("--max-steps", _given(args.max_steps, TuneSettings.max_steps), "cli", "tune_max_steps"),
        e_th=_flag("--e-th", _given(args.e_th, TuneSettings.e_th), "cli", "tune_e_th"),
    )
    with _executor(args) as executor:
        result = run_tune(cfg, args.out, settings, executor=executor)
    _say((Path(args.out) / "report.md").read_text())
    if args.json:
        print(json.dumps({"best": result["log"][result["best_step"]], "comparison": result["comparison"]}, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dmsnn", description="Differential Mapping Spiking Neural Network for robot control"
    )
    parser.add_argument("--version", action="version", version=f"dmsnn {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train", help="train a DMSNN from a config and save the model")
    _add_config_args(p)
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument(
        "--dataset", help="UR3 configs: train on a recorded babbling.npz instead of babbling (rendered) again"
    )
    p.add_argument("--quiet", action="store_true")
    _add_view_args(p, "the weights at each training checkpoint")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("babble", help="UR3: record a babbling dataset (camera + encoders) on an arm and camera")
    _add_config_args(p)
    p.add_argument("--out", help="dataset file to write (.npz), for 'dmsnn train CONFIG --dataset'")
    _add_device_args(p)
    p.set_defaults(func=cmd_babble)

    p = sub.add_parser("servo", help="run the servo protocol with a trained model")
    p.add_argument("model", help="model file written by 'dmsnn train'")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--targets", type=int, help="number of targets (default: the model's servo protocol)")
    which.add_argument(
        "--target-px", metavar="U,V[,DEPTH_MM]", help="UR3: one target given in the image, from where the arm stands"
    )
    p.add_argument("--repeats", type=int, help="runs per target, planar models (default: the model's servo protocol)")
    p.add_argument("--seed", type=int, help="seed of the targets (default: the model's servo protocol)")
    p.add_argument(
        "--target-set",
        metavar="|".join(TARGET_SETS),
        help="cable: random start / target pairs, or only those that start far from the target (default: the "
        "model's shape_servo.target_set)",
    )
    p.add_argument("--controller", default="dmsnn", choices=list(dict.fromkeys(CONTROLLERS + SHAPE_CONTROLLERS)))
    p.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="run the loop at this many steps per second on the wall clock, 0: as fast as computed (default: the "
        "model's servo.rate_hz; docs/rate.md)",
    )
    p.add_argument(
        "--sensor-delay-ms",
        type=float,
        metavar="MS",
        help="the controller senses the task space this late (default: the model's servo.sensor_delay_ms)",
    )
    p.add_argument(
        "--sensor-jitter-ms",
        type=float,
        metavar="MS",
        help="each step's delay drawn within +-this (default: the model's servo.sensor_jitter_ms)",
    )
    p.add_argument("--json", help="write the metrics as JSON here")
    p.add_argument(
        "--cable",
        metavar="PRESET_OR_TOML",
        help="cable models: servo the [cable] table (object and camera) of this config, e.g. cable-shape-rolled",
    )
    p.add_argument(
        "--dataset", help="UR3: the babbling run (targets, camera rotation; default: the one saved beside MODEL)"
    )
    _add_device_args(p)
    _add_view_args(p, "every control period (the arm or the camera image or the cable, errors, commands, spikes)")
    p.set_defaults(func=cmd_servo)

    p = sub.add_parser("reproduce", help="reproduce a paper experiment (figures, results.json, report.md)")
    p.add_argument(
        "experiment",
        help="planar2dof, summation, ur3-planar, ur3-spatial, all (each with its preset, and tune), adaptation "
        "(online learning after the camera or the tool changes; not in the paper), or shape (servoing a cable's "
        "shape, preset cable-shape; not in the paper)",
    )
    p.add_argument("--config", help="config file or preset (default: the experiment's preset)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--quick", action="store_true", help="reduced run (minutes → seconds)")
    _add_executor_args(p, 2, "planar2dof's training runs and the tuning steps (all)")
    p.add_argument("--dataset", help="ur3-*, shape: reuse a recorded babbling run instead of babbling again")
    p.add_argument(
        "--protocol", help="adaptation: a protocol TOML in the format of the shipped experiments/adaptation.toml"
    )
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("tune", help="Algorithm 1: tune the output neurons, C_E and S; or analyse one neuron")
    _add_config_args(p, required=False)
    p.add_argument("--out", help="output directory (tuned.toml, tune_log.json, report.md, figures)")
    p.add_argument("--max-steps", type=int, help="budget of Algorithm 1 steps (default: TuneSettings, 8)")
    p.add_argument("--e-th", type=float, help="stop when xi < e_th (default: TuneSettings, 0.5)")
    p.add_argument("--neuron", help="analyse one neuron instead: a,b,c,d")
    p.add_argument("--current", type=float, help="constant input current for --neuron (default I*)")
    p.add_argument("--json", action="store_true", help="print JSON")
    _add_executor_args(p, 2, "the tuning steps")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser(
        "sweep", help="train and servo every grid point x training seed as Dask tasks; results.csv, summary.md"
    )
    _add_config_args(p)
    p.add_argument(
        "--grid",
        action="append",
        required=True,
        metavar="SECTION.KEY=V1,V2,...",
        help="a config key and its values, read as --set reads one (repeatable: the grid is their product)",
    )
    p.add_argument("--seeds", help="training seeds, e.g. 0,1,2 (default: the config's training.seed)")
    p.add_argument("--out", required=True, help="output directory; a rerun into it skips the finished runs")
    p.add_argument("--dataset", help="UR3 configs: the recorded babbling.npz every run trains on")
    _add_executor_args(p, None, "the runs")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("bench", help="engine speed: ms per training iteration for 2-DOF and 4-DOF networks")
    p.add_argument("--iterations", type=int, default=2000)
    p.add_argument(
        "--peers", action="store_true", help="also time Brian2 (cython) and NEST on the 2-DOF and 4-DOF sizes"
    )
    p.add_argument("--sizes", help="comma-separated networks to time (default: all): 2dof,4dof,2dof-conjunctive,...")
    p.add_argument(
        "--loop",
        action="store_true",
        help="time each servo preset's control step on the clock at 30, 60, 125 and 500 Hz, with and without online "
        "learning: compute p50, p99, max, missed deadlines, achieved rate (docs/rate.md)",
    )
    p.add_argument("--presets", help="with --loop: comma-separated presets to time (default: every servo preset)")
    p.add_argument("--json", help="write the figures as JSON here")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("config", help="print every setting the engine gets, and where each came from")
    _add_config_args(p, required=False)
    p.add_argument("--json", action="store_true", help="print JSON: key, value, from")
    p.add_argument(
        "--reference", action="store_true", help="print every setting's default, range, unit and meaning (Markdown)"
    )
    p.set_defaults(func=cmd_config)

    p = sub.add_parser("crosscheck", help="the same network through the numba engine and Brian2, compared")
    _add_config_args(p, required=False)
    p.add_argument("--json", required=True, help="write the comparison as JSON here")
    p.add_argument("--model", help="a trained model whose weights and config to use (default: train CONFIG)")
    p.add_argument("--seconds", type=float, default=10.0, help="simulated control-like input (s)")
    p.add_argument("--iterations", type=int, default=200, help="training iterations compared")
    p.add_argument("--targets", type=int, default=3, help="servo targets with each backend's weights")
    p.add_argument("--target", default="numpy", help="Brian2 code generation target: numpy or cython")
    p.set_defaults(func=cmd_crosscheck)

    p = sub.add_parser("export", help="write a trained LIF model as a NIR graph and its sidecar (docs/export.md)")
    p.add_argument("model", help="model file written by 'dmsnn train' (LIF neurons: planar2dof-lif, ur3-kinematic-lif)")
    p.add_argument("--nir", required=True, help="NIR file to write (.nir); the sidecar goes beside it (.nir.json)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("import", help="read a NIR file and its sidecar back into a model file dmsnn servos")
    p.add_argument("nir", help="NIR file (dmsnn export's, or another tool's graph of the same shape)")
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument("--sidecar", help="the sidecar to use (default: NIR + .json, which must be written for it)")
    p.set_defaults(func=cmd_import)

    p = sub.add_parser(
        "deploycheck", help="servo with a NIR file run by Spyx beside dmsnn's own run of it, spikes compared"
    )
    p.add_argument("nir", help="NIR file written by 'dmsnn export'")
    p.add_argument("--sidecar", help="the sidecar to use (default: NIR + .json)")
    p.add_argument("--targets", type=int, help="number of targets (default: the model's servo protocol)")
    p.add_argument("--repeats", type=int, default=1, help="runs per target (each a copy: the network is reset)")
    p.add_argument("--seed", type=int, help="seed of the targets (default: the model's servo protocol)")
    p.add_argument("--json", help="write the comparison as JSON here")
    p.set_defaults(func=cmd_deploycheck)

    p = sub.add_parser("demo", help="train the 2-DOF map, servo, print the table, write figures (about a minute)")
    p.add_argument("--out", default="dmsnn-demo", help="output directory (default ./dmsnn-demo)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.set_defaults(func=cmd_demo)
    return parser


_MARKDOWN = re.compile(r"([\\`*_\[\]])")  # what Markdown would read as markup in a help text
_TAG = re.compile(r"<(?=[A-Za-z/!?])")  # a "<" that would open an HTML tag


def _md(text: str) -> str:
    return _TAG.sub("&lt;", _MARKDOWN.sub(r"\\\1", text))


def _option_line(parser: argparse.ArgumentParser, action: argparse.Action, exclusive: dict[int, list[str]]) -> str:
    """One Markdown bullet of docs/cli.md: the option as typed, its help, and its default, choices, repetition."""
    formatter = parser._get_formatter()
    if action.option_strings:
        metavar = "" if action.nargs == 0 else " " + formatter._format_args(action, action.dest.upper())
        name = ", ".join(f"{s}{metavar}" for s in action.option_strings)
    else:
        name = formatter._format_args(action, action.dest)
    notes = []
    if action.required and action.option_strings:
        notes.append("required")
    if action.choices is not None and not isinstance(action.choices, dict):
        notes.append("one of " + ", ".join(f"`{c}`" for c in action.choices))
    if isinstance(action, argparse._AppendAction) and "repeatable" not in (action.help or ""):
        notes.append("repeatable")
    if action.default not in (None, False, [], argparse.SUPPRESS) and "default" not in (action.help or ""):
        notes.append(f"default `{action.default}`")
    if exclusive.get(id(action)):
        notes.append("not with " + " or ".join(f"`{o}`" for o in exclusive[id(action)]))
    help_text = _md(formatter._expand_help(action)) if action.help else ""
    tail = f" ({'; '.join(notes)})" if notes else ""
    return f"- `{name}`" + (f": {help_text}" if help_text else "") + tail


def cli_reference() -> str:
    """docs/cli.md: every command of :func:`build_parser` with its usage and options, as Markdown.

    Written from the parser itself, so the page cannot drift from it: tests/docs/test_docs_site.py compares the
    page with this text. Rewrite the page after changing an option:
    ``python -c "from dmsnn.cli import cli_reference; print(cli_reference(), end='')" > docs/cli.md``."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {choice.dest: choice.help for choice in sub._choices_actions}
    lines = [
        "# Command line",
        "",
        "<!-- Written by dmsnn.cli.cli_reference() from the argparse parser; do not edit by hand:",
        "     python -c \"from dmsnn.cli import cli_reference; print(cli_reference(), end='')\" > docs/cli.md -->",
        "",
        f"`{parser.prog}`: {_md(parser.description or '')}. Every command exits with 2 and one line naming the field "
        "on bad input, 130 on Ctrl-C and 143 on SIGTERM (files already written stay whole).",
        "",
        "Options before the command:",
        "",
    ]
    lines += [_option_line(parser, a, {}) for a in parser._actions if a.option_strings and a.help != argparse.SUPPRESS]
    lines += ["", "Commands: " + ", ".join(f"[`{name}`](#{name})" for name in sub.choices) + "."]
    for name, p in sub.choices.items():
        usage = argparse.HelpFormatter(p.prog, width=10_000)
        usage.add_usage(p.usage, p._actions, p._mutually_exclusive_groups, prefix="")
        exclusive = {
            id(a): [b.option_strings[0] for b in g._group_actions if b is not a]
            for g in p._mutually_exclusive_groups
            for a in g._group_actions
        }
        positionals = [a for a in p._actions if not a.option_strings]
        options = [a for a in p._actions if a.option_strings and not isinstance(a, argparse._HelpAction)]
        lines += ["", f"## {name}", "", f"{_md(helps[name])}.", "", "```text", usage.format_help().strip(), "```"]
        if positionals:
            lines += ["", "Arguments:", ""] + [_option_line(p, a, exclusive) for a in positionals]
        if options:
            lines += ["", "Options:", ""] + [_option_line(p, a, exclusive) for a in options]
    return "\n".join(lines) + "\n"


class Terminated(BaseException):
    """SIGTERM, raised in the main thread as Ctrl-C raises KeyboardInterrupt, so that the same cleanups run (a
    temporary file of an atomic write is removed)."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    """Run one command; exit 2 on bad input, 130 on Ctrl-C, 143 on SIGTERM, 1 on an unexpected error
    (``--debug``: traceback)."""
    args = build_parser().parse_args(argv)
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    try:
        return args.func(args)
    except DmsnnError as exc:
        print(f"dmsnn: error: {_shown(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dmsnn: interrupted; files already written are complete (writes are atomic)", file=sys.stderr)
        return 130
    except Terminated:
        print("dmsnn: terminated (SIGTERM); files already written are complete (writes are atomic)", file=sys.stderr)
        return 143
    except BrokenPipeError:  # the reader of stdout has gone (``dmsnn config | head``): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that the exit's flush does not fail too
        return 141
    except Exception as exc:
        if args.debug:
            raise
        print(
            f"dmsnn: unexpected error: {type(exc).__name__}: {_shown(str(exc))} (rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


if __name__ == "__main__":
    sys.exit(main())
