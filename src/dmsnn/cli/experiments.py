"""The commands of the experiments: ``dmsnn reproduce``, ``sweep``, ``tune`` (Algorithm 1, or one neuron analysed)
and ``demo``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..config import load_config
from ..errors import DmsnnError
from .common import DEFAULT_CONFIG, checked_flag, given_or, make_executor, say


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ..experiments.paper import reproduce_all, run_experiment
    from ..outputs import check_output_dir

    check_output_dir(args.out, "--out")
    with make_executor(args) as executor:
        if args.experiment == "adaptation":
            from ..experiments.adaptation import read_protocol
            from ..experiments.adaptation import reproduce as reproduce_adaptation

            if args.config:
                raise DmsnnError("reproduce adaptation trains its cases' presets; --set applies to both models")
            protocol = read_protocol(args.protocol) if args.protocol else None
            reproduce_adaptation(args.out, args.overrides, args.quick, args.dataset, protocol=protocol)
        elif args.protocol:
            raise DmsnnError("--protocol is the adaptation experiment's (reproduce adaptation --protocol FILE)")
        elif args.experiment == "shape":
            from ..experiments.shape import reproduce as reproduce_shape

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
    say((Path(args.out) / "report.md").read_text())
    say(f"results written to {args.out}/results.json")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..experiments.sweep import Sweep, parse_grid, parse_seeds, run_sweep
    from ..outputs import check_output_dir

    base = load_config(args.config, args.overrides)
    seeds = [base["training"]["seed"]] if args.seeds is None else parse_seeds(args.seeds)
    sweep = Sweep.plan(base, parse_grid(args.grid), seeds, args.dataset)
    check_output_dir(args.out, "--out")
    with make_executor(args) as executor:
        rows = run_sweep(sweep, args.out, executor)
    say((Path(args.out) / "summary.md").read_text())
    failed = sum(r["status"] != "ok" for r in rows)
    say(
        f"results written to {args.out}/results.csv"
        + (f" ({failed} failed runs: see the error column)" if failed else "")
    )
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    if args.neuron is not None:
        ignored = [flag for flag, value in (("--out", args.out), ("--max-steps", args.max_steps)) if value is not None]
        ignored += [flag for flag, value in (("CONFIG", args.config), ("--e-th", args.e_th)) if value is not None]
        if ignored or args.overrides:
            what = ", ".join(ignored + (["--set"] if args.overrides else []))
            raise DmsnnError(f"--neuron analyses one neuron and writes nothing; it takes none of: {what}")
        from ..model.neurons import IzhikevichParams
        from ..tuning.responses import describe

        try:
            a, b, c, d = (float(x) for x in args.neuron.split(","))
        except ValueError as exc:
            raise DmsnnError(f"--neuron must be four numbers a,b,c,d, got {args.neuron!r}") from exc
        p = IzhikevichParams(**checked_flag("--neuron", {"a": a, "b": b, "c": c, "d": d}, "network", "input_neuron"))
        current = (
            p.bifurcation_current if args.current is None else checked_flag("--current", args.current, "cli", "current")
        )
        info = describe(p, current)
        print(json.dumps(info, indent=2) if args.json else info["note"])
        return 0
    if args.out is None:
        raise DmsnnError("dmsnn tune CONFIG needs --out DIR (or use --neuron a,b,c,d for one neuron)")
    from ..outputs import check_output_dir
    from ..tuning.algorithm1 import TuneSettings
    from ..tuning.phase_plane import izhikevich_neuron
    from ..tuning.run import run_tune

    cfg = load_config(args.config or DEFAULT_CONFIG, args.overrides)
    izhikevich_neuron(cfg["network"]["output_neuron"], "network.output_neuron")  # before the executor starts
    check_output_dir(args.out, "--out")
    settings = TuneSettings(
        max_steps=checked_flag(
            "--max-steps", given_or(args.max_steps, TuneSettings.max_steps), "cli", "tune_max_steps"
        ),
        e_th=checked_flag("--e-th", given_or(args.e_th, TuneSettings.e_th), "cli", "tune_e_th"),
    )
    with make_executor(args) as executor:
        result = run_tune(cfg, args.out, settings, executor=executor)
    say((Path(args.out) / "report.md").read_text())
    if args.json:
        print(json.dumps({"best": result["log"][result["best_step"]], "comparison": result["comparison"]}, indent=2))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from ..experiments.demo import run_demo
    from ..outputs import check_output_dir
    from ..worlds import servo_table

    cfg = load_config("planar2dof", args.overrides)
    out = check_output_dir(args.out, "--out")
    print(servo_table(run_demo(cfg, out)))
    say(f"models, results.json, weights.png and servo_2d.png written to {out}/")
    return 0
