"""The reproduction's figures (train, filter, weights, servoing, GIF) and report.md."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...config import CONTROLLERS
from .. import figures


def write_figures(
    cfg: Mapping[str, Any],
    out: Path,
    tag: str,
    data: Mapping[str, np.ndarray],
    enc_xdot: np.ndarray,
    run: Any,
    trials: Mapping[str, list],
    spatial: bool,
) -> None:
    """Figs. train/filter/weights/servoing and the GIF of the first DMSNN trial; ``enc_xdot`` (m/s): the
    encoder-derived camera velocity that Fig. filter compares with the camera's."""
    figures.plot_babbling(data["filtered"], out / f"train_{tag}.png")
    figures.plot_velocity_comparison(data["time"], data["xdot"], enc_xdot, out / f"filter_{tag}.png")
    spec = run.model.spec
    whitened = cfg["network"]["xdot_whitening"]

    def label(name: str) -> str:
        return f"{name} (whitened)" if whitened and name.startswith("xdot") else name

    ins = [(label(b.name), spec.slices[b.name].start, spec.slices[b.name].stop) for b in spec.inputs]
    outs = [
        (b.name, spec.slices[b.name].start - spec.n_inputs, spec.slices[b.name].stop - spec.n_inputs)
        for b in spec.outputs
    ]
    snaps = dict(run.checkpoints)
    n = cfg["training"]["iterations"]
    early = min(snaps, key=lambda it: abs(it - (n // 2 if not spatial else 4 * n // 9)))
    figures.plot_weights(
        [(early, snaps[early].exc), (n, snaps[n].exc)],
        ins,
        outs,
        out / "weights_update.png",
        vmax=cfg["network"]["synapses"]["c_e"],
    )
    figures.plot_error_traces(
        {k: [(t.times_s, np.linalg.norm(t.pixel_error, axis=1)) for t in v] for k, v in trials.items()},
        cfg["visual_servo"]["success_px"],
        out / f"{tag}_servoing.png",
    )
    first = trials["dmsnn"][0]
    frames = [figures.mark_target(f, first.target_px) for f in first.frames]
    if frames:
        figures.write_gif(
            frames,
            out / f"{tag}_servo.gif",
            fps=int(round(1.0 / (cfg["control"]["period_ms"] / 1e3 * cfg["visual_servo"]["gif_stride"]))),
        )


def report_markdown(results: Mapping[str, Any], spatial: bool) -> str:
    """report.md of ``dmsnn reproduce ur3-*`` from its results.json."""
    cfg = results["config"]
    crit = f"within {cfg['visual_servo']['success_px']:g} px in each image coordinate" + (
        f" and {cfg['visual_servo']['success_depth_mm']:g} mm in depth" if spatial else ""
    )
    lines = [
        f"# {results['experiment']}: the protocol of paper §IV, in MuJoCo with a rendered RGB-D camera",
        "",
        f"{cfg['visual_servo']['targets']} targets drawn from the babbling observations (seed "
        f"{cfg['visual_servo']['seed']}), each from a random start posture reached by a commanded joint motion; "
        f"success = {crit} "
        f"within {cfg['visual_servo']['max_time_s']:g} s; {cfg['network']['neurons_per_bundle']} neurons per bundle, "
        f"{cfg['training']['iterations']} iterations.",
        "",
        "| controller | success | median time to reach (s) | median final error (px) | lost |",
        "|---|---|---|---|---|",
    ]
    for name in CONTROLLERS:
        s = results[name]
        lines.append(
            f"| {name} | {s['success_rate']:.0%} | {s['median_time_to_reach_s']:.2f} | "
            f"{np.median(s['final_error_px']):.2f} | {s['n_lost']} |"
        )
    b, cal = results["babbling"], results["camera_calibration"]
    lines += [
        "",
        f"Babbling: {b['samples']} samples, {b['lost_frames']} frames without the marker; rms difference "
        f"camera vs encoder-derived velocity {1e3 * b['camera_vs_encoder_velocity_rms_m_s']:.1f} mm/s.",
        f"Camera rotation estimated from the babbling (the analytic baseline's camera model): "
        f"{cal['error_deg']:.2f}° from MuJoCo's, fit residual {1e3 * cal['residual_rms_m_s']:.1f} mm/s "
        f"({cal['relative_residual']:.1%} of the rms speed) over {cal['n_pairs']} frame pairs.",
        f"Wall time {results['timing']['wall_s']:.0f} s (babbling {results['timing']['babbling_s']:.0f} s).",
        "",
    ]
    return "\n".join(lines)
