"""The argument parser of ``dmsnn``: every command, its arguments and its help (docs/cli.md is written from it,
:mod:`dmsnn.cli.reference`)."""

from __future__ import annotations

import argparse

from .. import __version__
from ..config import CONTROLLERS, SHAPE_CONTROLLERS
from ..settings import TARGET_SETS
from .common import add_config_args, add_device_args, add_executor_args, add_view_args
from .experiments import cmd_demo, cmd_reproduce, cmd_sweep, cmd_tune
from .nir import cmd_deploycheck, cmd_export, cmd_import
from .tools import cmd_bench, cmd_config, cmd_crosscheck
from .world import cmd_babble, cmd_servo, cmd_train


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dmsnn", description="Differential Mapping Spiking Neural Network for robot control"
    )
    parser.add_argument("--version", action="version", version=f"dmsnn {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train", help="train a DMSNN from a config and save the model")
    add_config_args(p)
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument(
        "--dataset", help="UR3 configs: train on a recorded babbling.npz instead of babbling (rendered) again"
    )
    p.add_argument("--quiet", action="store_true")
    add_view_args(p, "the weights at each training checkpoint")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("babble", help="UR3: record a babbling dataset (camera + encoders) on an arm and camera")
    add_config_args(p)
    p.add_argument("--out", help="dataset file to write (.npz), for 'dmsnn train CONFIG --dataset'")
    add_device_args(p)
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
    add_device_args(p)
    add_view_args(p, "every control period (the arm or the camera image or the cable, errors, commands, spikes)")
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
    add_executor_args(p, 2, "planar2dof's training runs and the tuning steps (all)")
    p.add_argument("--dataset", help="ur3-*, shape: reuse a recorded babbling run instead of babbling again")
    p.add_argument(
        "--protocol", help="adaptation: a protocol TOML in the format of the shipped experiments/adaptation.toml"
    )
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("tune", help="Algorithm 1: tune the output neurons, C_E and S; or analyse one neuron")
    add_config_args(p, required=False)
    p.add_argument("--out", help="output directory (tuned.toml, tune_log.json, report.md, figures)")
    p.add_argument("--max-steps", type=int, help="budget of Algorithm 1 steps (default: TuneSettings, 8)")
    p.add_argument("--e-th", type=float, help="stop when xi < e_th (default: TuneSettings, 0.5)")
    p.add_argument("--neuron", help="analyse one neuron instead: a,b,c,d")
    p.add_argument("--current", type=float, help="constant input current for --neuron (default I*)")
    p.add_argument("--json", action="store_true", help="print JSON")
    add_executor_args(p, 2, "the tuning steps")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser(
        "sweep", help="train and servo every grid point x training seed as Dask tasks; results.csv, summary.md"
    )
    add_config_args(p)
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
    add_executor_args(p, None, "the runs")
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
    add_config_args(p, required=False)
    p.add_argument("--json", action="store_true", help="print JSON: key, value, from")
    p.add_argument(
        "--reference", action="store_true", help="print every setting's default, range, unit and meaning (Markdown)"
    )
    p.set_defaults(func=cmd_config)

    p = sub.add_parser("crosscheck", help="the same network through the numba engine and Brian2, compared")
    add_config_args(p, required=False)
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
