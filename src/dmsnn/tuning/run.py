"""``dmsnn tune``: Algorithm 1 on a config, with the tuning figures and a tuned-vs-preset comparison."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..config import dumps_toml
from ..executor import Executor, using
from ..model.layouts import LAYOUTS
from ..model.neurons import IzhikevichParams
from ..outputs import write_json, write_text
from ..settings_tree import load_settings
from ..training.trainer import train
from ..worlds import servo_report, train_and_servo
from .algorithm1 import TuneSettings, tune
from .phase_plane import izhikevich_neuron
from .plots import plot_fi_curves, plot_four_pre, plot_phase_portrait, plot_stdp_windows, plot_tuning_trace

COMPARED = ("success_rate", "e_mean_mm", "sigma_servoing_mm", "direction_error_deg", "xi")


def neuron_figures(cfg: Mapping[str, Any], out: Path) -> list[Path]:
    """Figs. phase_portrait, four_pre, f–I curves and stdp for the neurons and rule of ``cfg``."""
    net = cfg["network"]
    inp = izhikevich_neuron(net["input_neuron"], "network.input_neuron")
    outp = izhikevich_neuron(net["output_neuron"], "network.output_neuron")
    bias = net["drive"]["output_bias"] * outp.bifurcation_current
    return [
        plot_phase_portrait(outp, bias, out / "phase_portrait.png"),
        plot_four_pre(IzhikevichParams(0.02, -0.1, -55.0, 6.0), None, out / "four_pre.png"),
        plot_fi_curves(
            [
                ("input (fast spiking)", inp),
                ("output", outp),
                ("integrator (b = -0.1)", IzhikevichParams(0.02, -0.1, -55.0, 6.0)),
            ],
            out / "fi_curves.png",
        ),
        plot_stdp_windows(LAYOUTS[net["layout"]].resolve(net)["stdp"], out / "stdp.png"),
    ]


def run_tune(
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    settings: TuneSettings | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Tune (default :class:`TuneSettings`), then servo the tuned and the given config on the config's own (unseen)
    servo targets. The given config trains on ``executor`` (default: one embedded worker) beside the tuning steps."""
    settings = TuneSettings() if settings is None else settings
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with using(executor) as ex:
        preset = ex.submit(train_and_servo, dict(cfg))
        res = tune(cfg, settings, progress, ex)
        write_text(out / "tuned.toml", dumps_toml(res.config))
        # no finite xi: the start config
        tuned = res.model if res.model is not None else train(load_settings(res.config)).model
        compare = {"tuned": servo_report(tuned).summary(), "preset": preset.result()}
    compare = {name: {k: s[k] for k in COMPARED} for name, s in compare.items()}
    plot_tuning_trace(res.log, out / "tuning_trace.png")
    neuron_figures(res.config, out)
    result = {
        "log": res.log,
        "best_step": res.best_step,
        "wall_s": res.wall_s,
        "settings": vars(settings),
        "comparison": compare,
        "tuned_config": res.config,
    }
    write_json(out / "tune_log.json", result)
    write_text(out / "report.md", report_markdown(result))
    return result


def report_markdown(result: Mapping[str, Any]) -> str:
    lines = [
        "# Algorithm 1 (paper §II-F), automated",
        "",
        "| step | b | I* | rheobase (sim.) | C_E | S | xi | success | e_mean (mm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for e in result["log"]:
        mark = " **best**" if e["step"] == result["best_step"] else ""
        lines.append(
            f"| {e['step']}{mark} | {e['b']:+.2f} | {e['I_star']:.2f} | {e['rheobase_simulated']:.2f} | "
            f"{e['c_e']:.2f} | "
            f"{e['s']:.4f} | {e['xi']:.3f} | {e['success_rate']:.0%} | {e['e_mean_mm']:.1f} |"
        )
    lines += [
        "",
        "xi measured on held-out servo targets (servo seed + 1000). Comparison on the config's own servo targets:",
        "",
        "| config | success | e_mean (mm) | sigma (mm) | direction error (deg) | xi |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in result["comparison"].items():
        lines.append(
            f"| {name} | {s['success_rate']:.0%} | {s['e_mean_mm']:.1f} | {s['sigma_servoing_mm']:.1f} | "
            f"{s['direction_error_deg']:.1f} | {s['xi']:.3f} |"
        )
    lines += [
        "",
        f"Tuning wall time {result['wall_s']:.0f} s. Figures: tuning_trace.png, phase_portrait.png, four_pre.png, "
        "fi_curves.png, stdp.png.",
        "",
    ]
    return "\n".join(lines)
