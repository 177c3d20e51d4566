"""``dmsnn demo``: the paper's 2-DOF map trained with the paper's layout and the conjunctive one, servoed with
both and with the two reference controllers; models, ``results.json`` and two figures written to a directory."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..modelio import save_model
from ..outputs import write_json
from ..settings_tree import load_settings
from ..training import train
from ..worlds import servo_report
from .evaluate import servo_2d_figure
from .network_figures import plot_weights


def run_demo(cfg: Mapping[str, Any], out: Path, log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Train ``cfg``'s layout and the conjunctive one, servo with each, pinv(J) and the linear map; write
    ``model.npz`` (``cfg``'s layout), ``model-conjunctive.npz``, ``results.json``, ``weights.png`` and
    ``servo_2d.png`` into ``out`` (an existing, checked directory). Returns the servo summaries, one per
    controller."""
    settings = load_settings(cfg)
    main_layout = settings.network.layout
    runs = {}
    for layout in [main_layout] + [name for name in ("conjunctive",) if name != main_layout]:
        log(f"training the 2-DOF map, {layout} layout: {settings.training.iterations} iterations ...")
        run = train(settings.replace("network.layout", layout), progress=True, keep_checkpoints=True)
        per = f"{run.ms_per_iteration:.3f} ms per 80 ms iteration"
        log(f"  {run.model.spec.n_neurons} neurons, {run.wall_s:.1f} s ({per})")
        runs[layout] = run
        save_model(run.model, out / ("model.npz" if layout == main_layout else f"model-{layout}.npz"))
    model = runs[main_layout].model
    log(f"servoing to {cfg['servo']['targets']} targets x {cfg['servo']['repeats']} repeats ...")
    rows = [
        {**servo_report(r.model, progress=True).summary(), "controller": f"dmsnn {layout}"}
        for layout, r in runs.items()
    ]
    rows += [servo_report(model, k, progress=True).summary() for k in ("pinv", "linear")]
    write_json(out / "results.json", {r["controller"]: r for r in rows})
    spec = model.spec
    ins = [(b.name, spec.slices[b.name].start, spec.slices[b.name].stop) for b in spec.inputs]
    outs = [
        (b.name, spec.slices[b.name].start - spec.n_inputs, spec.slices[b.name].stop - spec.n_inputs)
        for b in spec.outputs
    ]
    first = runs[main_layout].checkpoints[0]
    plot_weights(
        [(first[0], first[1].exc), (model.iterations, model.weights.exc)],
        ins,
        outs,
        out / "weights.png",
        vmax=spec.synapses.c_e,
    )
    servo_2d_figure([(f"{layout} layout", r.model) for layout, r in runs.items()], out / "servo_2d.png")
    return rows
