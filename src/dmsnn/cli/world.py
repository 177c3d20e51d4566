"""The commands of a world: ``dmsnn train``, ``babble`` and ``servo`` (a model trained, a babbling run recorded, a
model servoed in the world it was trained for)."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import DmsnnError
from .common import LOOP_FLAGS, TARGET_SET_KEY, checked_flag, open_recording, say


def cmd_train(args: argparse.Namespace) -> int:
    from ..modelio import save_model
    from ..outputs import check_output_file
    from ..worlds import make_world

    cfg = load_config(args.config, args.overrides)
    check_output_file(args.out, "--out")
    out = Path(args.out)
    record_to = out.with_name(f"{out.stem}.babbling.npz")  # where a world that records its babbling saves it
    with open_recording(args, f"train {out.name}") as recording:
        on_checkpoint = None
        if recording is not None:
            from ..viewer import TrainingLog

            on_checkpoint = TrainingLog(recording)
        run = make_world(cfg).train(args.dataset, record_to, not args.quiet, say, on_checkpoint)
    save_model(run.model, args.out)
    say(
        f"trained {run.model.iterations} iterations in {run.wall_s:.1f} s "
        f"({run.ms_per_iteration:.3f} ms per iteration); model written to {args.out}"
    )
    return 0


def cmd_babble(args: argparse.Namespace) -> int:
    from ..outputs import check_output_file
    from ..worlds import make_world

    cfg = load_config(args.config, args.overrides)
    if args.out is None and not args.dry_run:
        raise DmsnnError("dmsnn babble needs --out DATA.npz (or --dry-run, which writes nothing)")
    if args.out is not None:
        check_output_file(args.out, "--out")
    make_world(cfg).babble(args.out, args.robot, args.camera, args.dry_run, log=say)
    return 0


def cmd_servo(args: argparse.Namespace) -> int:
    from ..modelio import load_model
    from ..outputs import check_output_file, write_json
    from ..worlds import ServoRequest, make_world, with_cable

    watched = open_recording(args, f"servo {Path(args.model).name}")
    model = load_model(args.model)
    if args.json:
        check_output_file(args.json, "--json")
    config = model.settings.to_dict()
    world = make_world(config if args.cable is None else with_cable(config, args.cable))
    section = world.protocol_section  # defaults: the model's own protocol

    def protocol(key: str, value: object) -> Any:
        """``--key`` checked by the schema, or the model's own ``[section].key`` when not given."""
        return config[section][key] if value is None else checked_flag(f"--{key}", value, section, key)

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
        target_set=None if args.target_set is None else checked_flag("--target-set", args.target_set, *TARGET_SET_KEY),
        loop={
            key: checked_flag(flag, getattr(args, dest), "servo", key)
            for flag, dest, key in LOOP_FLAGS
            if getattr(args, dest) is not None
        },
    )
    with watched as recording:
        if recording is not None:
            from ..viewer import ServoLog

            request = replace(request, observer=ServoLog(recording, model))
        summary = world.servo(model, args.model, request, log=say)
    summary = {**summary, "layout": model.layout.name, "n_neurons": model.spec.n_neurons}  # the trained model's
    if args.cable is not None:
        summary["cable"] = args.cable
    if args.json:
        write_json(args.json, summary)
    return 0
