"""The commands of the tools: ``dmsnn bench`` (the engine's speed, or each servo preset's step on the clock),
``crosscheck`` (the engine against Brian2) and ``config`` (every setting a run gets, and where it came from)."""

from __future__ import annotations

import argparse
import json

from ..config import load_config
from ..errors import DmsnnError
from .common import DEFAULT_CONFIG, checked_flag, shown


def cmd_bench(args: argparse.Namespace) -> int:
    from ..outputs import check_output_file, write_json
    from ..tools.engine_bench import bench_lines, run_bench

    if args.json:
        check_output_file(args.json, "--json")
    if args.loop:
        return _bench_loop(args)
    if args.presets is not None:
        raise DmsnnError("--presets names the presets of bench --loop; the engine bench takes --sizes")
    sizes = tuple(s.strip() for s in args.sizes.split(",")) if args.sizes else None
    res = run_bench(checked_flag("--iterations", args.iterations, "cli", "bench_iterations"), args.peers, sizes)
    for line in bench_lines(res, args.peers):
        print(line)
    if args.json:
        write_json(args.json, {k: dict(v) for k, v in res.items()})
    return 0


def _bench_loop(args: argparse.Namespace) -> int:
    """``dmsnn bench --loop``: every servo preset's step on the clock (:mod:`dmsnn.tools.loop_bench`)."""
    from ..outputs import write_json
    from ..tools.loop_bench import loop_lines, run_loop_bench

    if args.peers or args.sizes:
        raise DmsnnError("bench --loop times the servo presets' steps; --peers and --sizes are the engine bench's")
    presets = None if args.presets is None else [p.strip() for p in args.presets.split(",")]
    results = run_loop_bench(presets)
    print("\n".join(loop_lines(results)))
    if args.json:
        write_json(args.json, results)
    return 0


def cmd_crosscheck(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..experiments.crosscheck import crosscheck, summary_lines
    from ..modelio import load_model
    from ..outputs import check_output_file, write_json

    check_output_file(args.json, "--json")
    if args.model and args.config is not None:
        raise DmsnnError("give a CONFIG or --model MODEL, not both: a model is checked with its own config")
    model = load_model(args.model) if args.model else None
    cfg = load_config(model.settings.to_dict() if model else args.config or DEFAULT_CONFIG, args.overrides)
    iterations = checked_flag("--iterations", args.iterations, "cli", "crosscheck_iterations")
    if iterations > cfg["training"]["iterations"]:
        raise ConfigError(
            f"--iterations ({iterations}) must be at most training.iterations ({cfg['training']['iterations']}): "
            "the check replays the training stream"
        )
    result = crosscheck(
        cfg,
        checked_flag("--seconds", args.seconds, "cli", "crosscheck_seconds"),
        iterations,
        checked_flag("--targets", args.targets, "cli", "crosscheck_targets"),
        checked_flag("--target", args.target, "engine.brian2", "target"),
        model,
    )
    print("\n".join(summary_lines(result)))
    write_json(args.json, result)
    return 0


def cmd_config(args: argparse.Namespace) -> int:
    from ..config import effective_settings
    from ..params import toml_value

    if args.reference:
        if args.config is not None or args.overrides or args.json:
            raise DmsnnError("config --reference prints every setting's declaration: give no CONFIG, --set or --json")
        from ..settings_reference import reference

        print(reference(), end="")
        return 0
    rows = effective_settings(args.config or DEFAULT_CONFIG, args.overrides)
    if args.json:
        print(json.dumps([{"key": k, "value": v, "from": w} for k, v, w in rows], indent=2))
        return 0
    lines = [(shown(f"{k} = {toml_value(v)}"), shown(where)) for k, v, where in rows]
    width = max(len(setting) for setting, _ in lines)
    for setting, where in lines:
        print(f"{setting:<{width}}  # {where}")
    return 0
