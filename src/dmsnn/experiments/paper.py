"""Every experiment of the paper by name, and ``dmsnn reproduce all``: all of them, each with its own preset."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import DmsnnError
from ..executor import Executor, using
from ..outputs import write_json, write_text
from ..tuning import run as tuning
from ..tuning.algorithm1 import TuneSettings
from ..worlds import make_world
from . import camera, planar2dof, summation

EXPERIMENTS: dict[str, Callable[..., dict[str, Any]]] = {
    "planar2dof": planar2dof.reproduce,  # §III-B, Figs. err_trials, err_std, firing, weights_update, stdp, servo_2d
    "summation": summation.reproduce,  # §III-A
    "ur3-planar": camera.reproduce,  # §IV-B
    "ur3-spatial": camera.reproduce,  # §IV-C
}
TUNE_PRESET = "planar2dof"  # §II-F, Algorithm 1 and Figs. phase_portrait, four_pre
QUICK_TUNE = (["training.iterations=1500", "servo.targets=3", "servo.repeats=1"], TuneSettings(max_steps=2))


def run_experiment(
    name: str,
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    quick: bool = False,
    executor: Executor | None = None,
    dataset: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """One experiment of :data:`EXPERIMENTS` on a validated config; writes results.json, report.md and figures.

    ``executor`` runs planar2dof's training runs (default: an embedded cluster of 2 workers)."""
    if name not in EXPERIMENTS:
        raise DmsnnError(f"unknown experiment {name!r}; available: {sorted(EXPERIMENTS)} or 'all'")
    kwargs: dict[str, Any] = {"progress": progress}
    if name == "planar2dof":
        kwargs["executor"] = executor
    if make_world(cfg).takes_dataset:
        kwargs["dataset"] = dataset
    elif dataset is not None:
        raise DmsnnError(f"--dataset (a recorded camera babbling run) does not apply to {name}")
    return EXPERIMENTS[name](cfg, out_dir, quick=quick, **kwargs)


def reproduce_all(
    out_dir: str | Path, quick: bool = False, progress: bool = True, executor: Executor | None = None
) -> dict[str, Any]:
    """Each experiment with its preset into ``out_dir/NAME``, Algorithm 1 into ``out_dir/tune``, and an index.

    planar2dof's training runs and Algorithm 1's steps share ``executor`` (default: an embedded
    cluster of 2 workers, started once).

    ``out_dir/report.md`` gathers the experiments' reports; ``out_dir/results.json`` lists each
    one's folder and wall time (their own results.json hold the numbers).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    index: dict[str, Any] = {"quick": quick, "experiments": {}}
    sections = []
    with using(executor, workers=2) as ex:
        for name in [*EXPERIMENTS, "tune"]:
            if progress:
                print(f"== {name} ==")
            t0 = time.perf_counter()
            if name == "tune":
                overrides, settings = QUICK_TUNE if quick else ([], TuneSettings())
                tuning.run_tune(load_config(TUNE_PRESET, overrides), out / name, settings, progress, ex)
            else:
                run_experiment(name, load_config(name), out / name, quick, ex, progress=progress)
            index["experiments"][name] = {"dir": name, "wall_s": time.perf_counter() - t0}
            sections.append((out / name / "report.md").read_text())
            write_json(out / "results.json", index)  # after each experiment: a stopped run keeps what it finished
    write_text(out / "report.md", "\n\n".join(sections))
    return index
