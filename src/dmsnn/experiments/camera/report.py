"""The reproduction's figures (train, filter, weights, servoing, GIF) and report.md."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from matplotlib.axes import Axes
from PIL import Image

from ...config import CONTROLLERS
from ...outputs import atomic_write
from ...plotting import new_figure, save_figure
from ..network_figures import plot_weights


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
    plot_babbling(data["filtered"], out / f"train_{tag}.png")
    plot_velocity_comparison(data["time"], data["xdot"], enc_xdot, out / f"filter_{tag}.png")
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
    plot_weights(
        [(early, snaps[early].exc), (n, snaps[n].exc)],
        ins,
        outs,
        out / "weights_update.png",
        vmax=cfg["network"]["synapses"]["c_e"],
    )
    plot_error_traces(
        {k: [(t.times_s, np.linalg.norm(t.pixel_error, axis=1)) for t in v] for k, v in trials.items()},
        cfg["visual_servo"]["success_px"],
        out / f"{tag}_servoing.png",
    )
    first = trials["dmsnn"][0]
    frames = [mark_target(f, first.target_px) for f in first.frames]
    if frames:
        write_gif(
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


def plot_babbling(positions: np.ndarray, out: Path) -> Path:
    """Fig. train_3dof/4dof: the marker's filtered camera-frame path during babbling (m)."""
    p = np.asarray(positions, dtype=float)
    fig = new_figure(6.0, 5.0)
    if p.shape[1] == 3:
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        ax.plot(p[:, 0], p[:, 1], p[:, 2], linewidth=0.6)
        ax.set_zlabel("x3 (depth, m)")
    else:
        ax = fig.add_subplot(1, 1, 1)
        ax.plot(p[:, 0], p[:, 1], linewidth=0.6)
        ax.invert_yaxis()
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x1 (m, camera frame)")
    ax.set_ylabel("x2 (m, camera frame)")
    ax.set_title(f"motor babbling seen by the camera ({len(p)} samples)")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_velocity_comparison(
    times_s: np.ndarray, camera: np.ndarray, encoder: np.ndarray, out: Path, window_s: float = 12.0
) -> Path:
    """Fig. filter_3dof/4dof: camera velocity (filtered) against the velocity implied by the encoders (m/s)."""
    t = np.asarray(times_s, float)
    sel = t <= t[0] + window_s
    dims = camera.shape[1]
    fig = new_figure(7.0, 1.9 * dims + 0.6)
    for k in range(dims):
        ax: Axes = fig.add_subplot(dims, 1, k + 1)
        ax.plot(t[sel], camera[sel, k], label="camera (filtered)", linewidth=1.0)
        ax.plot(t[sel], encoder[sel, k], "--", label="encoders x J", linewidth=1.0)
        ax.set_ylabel(f"dx{k + 1}/dt (m/s)")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(loc="upper right", fontsize="small")
    ax.set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_error_traces(
    traces: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]], success_px: float, out: Path
) -> Path:
    """Figs. 3dof/4dof_servoing: image error norm (px) against time for every servo run, one panel per controller."""
    fig = new_figure(5.0 * len(traces), 3.8)
    for k, (name, runs) in enumerate(traces.items(), start=1):
        ax: Axes = fig.add_subplot(1, len(traces), k)
        for t, e in runs:
            ax.plot(t, e, linewidth=0.8)
        ax.axhline(success_px, color="gray", linestyle=":", label=f"{success_px:g} px")
        ax.set_yscale("log")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(r"$\|e_x\|$ (px)")
        ax.set_title(f"{name}: {len(runs)} runs")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    return save_figure(fig, out)


def mark_target(
    rgb: np.ndarray, target_px: tuple[float, float], colour: tuple[int, int, int] = (230, 30, 30)
) -> np.ndarray:
    """A copy of an RGB frame with a cross at the target pixel (for the servo GIF)."""
    out = np.ascontiguousarray(rgb).copy()
    cv2.drawMarker(out, (int(round(target_px[0])), int(round(target_px[1]))), colour, cv2.MARKER_CROSS, 18, 2)
    return out


def write_gif(frames: Sequence[np.ndarray], out: Path, fps: int = 15, scale: float = 0.5) -> Path:
    """An animated GIF of RGB frames (uint8, H x W x 3), downscaled by ``scale``, written atomically."""
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if scale != 1.0:
        images = [im.resize((max(1, int(im.width * scale)), max(1, int(im.height * scale)))) for im in images]
    duration_ms = int(1000 / max(fps, 1))
    return atomic_write(
        out,
        lambda fh: images[0].save(
            fh, format="GIF", save_all=True, append_images=images[1:], duration=duration_ms, loop=0
        ),
    )

