"""The commands of NIR: ``dmsnn export`` (a trained LIF map as a NIR graph), ``import`` (a NIR graph back into a
model) and ``deploycheck`` (the exported file run by Spyx beside dmsnn's own run)."""

from __future__ import annotations

import argparse

from .common import checked_flag, say


def cmd_export(args: argparse.Namespace) -> int:
    from ..export import export_nir, refuse_unexportable, sidecar_path
    from ..export.nir_export import approximations, nir_module
    from ..modelio import load_model
    from ..outputs import check_output_file

    nir_module()
    check_output_file(args.nir, "--nir")
    check_output_file(sidecar_path(args.nir), "--nir's sidecar")
    model = load_model(args.model)
    refuse_unexportable(model.spec)
    graph, side = export_nir(model, args.nir)
    say(f"NIR graph written to {graph}, its sidecar to {side}; not carried exactly (docs/export.md):")
    for line in approximations(model.spec):
        say(f"  - {line}")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    from ..export import read_nir_model
    from ..modelio import save_model
    from ..outputs import check_output_file

    check_output_file(args.out, "--out")
    model = read_nir_model(args.nir, args.sidecar)
    save_model(model, args.out)
    say(f"model written to {args.out} ({model.spec.n_neurons} neurons, layout {model.layout.name})")
    return 0


def cmd_deploycheck(args: argparse.Namespace) -> int:
    from ..export.spyx_runner import spyx_modules
    from ..outputs import check_output_file, write_json

    spyx_modules()
    from ..experiments.deployment import deployment_check, summary_lines

    if args.json:
        check_output_file(args.json, "--json")
    targets = None if args.targets is None else checked_flag("--targets", args.targets, "servo", "targets")
    seed = None if args.seed is None else checked_flag("--seed", args.seed, "servo", "seed")
    repeats = checked_flag("--repeats", args.repeats, "servo", "repeats")
    result = deployment_check(args.nir, args.sidecar, targets, repeats, seed, progress=True)
    say("\n".join(summary_lines(result)))
    if args.json:
        write_json(args.json, result)
    return 0
