"""Fig. servo_2d: trained models servoed in the kinematic world to one target (the protocol itself is
:mod:`dmsnn.worlds.kinematic`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes

from ..control import ServoSettings, servo_trial, trial_pairs
from ..plotting import new_figure, save_figure
from ..trained import TrainedModel
from ..worlds.kinematic import make_controller


def servo_2d_figure(models: Sequence[tuple[str, TrainedModel]], out: Path) -> Path:
    """Fig. servo_2d: each labelled model driven to the first target of its servo seed (the first with arrows)."""
    (label, first), *rest = models
    robot = first.robot
    q0, xd = trial_pairs(robot, 1, first.settings.servo.seed)[0]
    settings = ServoSettings.from_config(first.settings.to_dict())
    trial = servo_trial(robot, make_controller(first), q0, xd, settings)
    others = [(name, servo_trial(robot, make_controller(m), q0, xd, settings).path) for name, m in rest]
    arm = robot.joint_positions(q0) if hasattr(robot, "joint_positions") else None
    return plot_servo_2d(
        trial.path, trial.target_x, trial.v_desired, trial.v_achieved, out, arm_points=arm, label=label, others=others
    )


def plot_servo_2d(
    path: np.ndarray,
    target: np.ndarray,
    v_desired: np.ndarray,
    v_achieved: np.ndarray,
    out: Path,
    arm_points: np.ndarray | None = None,
    label: str = "end-effector path",
    others: Sequence[tuple[str, np.ndarray]] = (),
) -> Path:
    """Planar servoing: end-effector path (input m, drawn in mm) from x_i to target x_d.

    ``path`` (k, 2) m, ``target`` (2,) m, ``v_desired``/``v_achieved`` (k-1, 2) velocities
    (any unit; only directions are drawn, as fixed-length arrows every ~15th step).
    ``arm_points`` (j, 2) m: joint positions base..end-effector, drawn as links at the start.
    ``others``: (label, path (k, 2) m) of further runs to the same target, drawn without arrows.
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2) * 1e3
    xd = np.asarray(target, dtype=float).reshape(2) * 1e3
    vd = np.asarray(v_desired, dtype=float).reshape(-1, 2)
    va = np.asarray(v_achieved, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("path must hold at least one point")
    fig = new_figure(6.0, 6.0)
    ax: Axes = fig.add_subplot(1, 1, 1)
    if arm_points is not None:
        arm = np.asarray(arm_points, dtype=float).reshape(-1, 2) * 1e3
        ax.plot(
            arm[:, 0],
            arm[:, 1],
            "-o",
            color="0.45",
            linewidth=3.0,
            markersize=5,
            markerfacecolor="white",
            label="arm at start",
            zorder=1,
        )
    xi = p[0]
    ax.plot([xi[0], xd[0]], [xi[1], xd[1]], "--", color="gray", linewidth=1.0, label=r"straight line $x_i \to x_d$")
    ax.plot(p[:, 0], p[:, 1], "-", color="black", linewidth=1.5, label=label, zorder=3)
    extra = [np.asarray(q, dtype=float).reshape(-1, 2) * 1e3 for _, q in others]
    for (name, _), q, colour in zip(others, extra, ("tab:purple", "tab:brown", "tab:olive")):
        ax.plot(q[:, 0], q[:, 1], "-", color=colour, linewidth=1.5, label=name, zorder=3)
    ax.plot(*xi, "o", color="tab:green", markersize=8, label=r"start $x_i$", zorder=4)
    ax.plot(*xd, "*", color="tab:red", markersize=13, label=r"target $x_d$", zorder=6)  # above the arrows
    ax.annotate(r"$x_i$", xi, textcoords="offset points", xytext=(6, -12))
    ax.annotate(r"$x_d$", xd, textcoords="offset points", xytext=(6, 6))

    pts = np.vstack([p, xd[None, :]] + extra + ([arm] if arm_points is not None else []))
    span = float(np.ptp(pts, axis=0).max()) if len(pts) > 1 else 1.0
    arrow_len = 0.06 * (span if span > 0 else 1.0)  # mm
    k = min(len(vd), len(va), max(len(p) - 1, 0))
    if k > 0:
        stride = 15 if k > 15 else max(1, k // 4 or 1)
        idx = np.arange(0, k, stride)

        def unit(v: np.ndarray) -> np.ndarray:
            nrm = np.linalg.norm(v, axis=1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.where(nrm > 0, v / nrm, 0.0)
            return np.nan_to_num(u) * arrow_len

        for v, colour, lab in (
            (vd, "tab:blue", r"$\vec v_d$ desired (direction only)"),
            (va, "tab:orange", r"$\vec v_{est}$ achieved (direction only)"),
        ):
            u = unit(v[idx])
            ax.quiver(
                p[idx, 0],
                p[idx, 1],
                u[:, 0],
                u[:, 1],
                color=colour,
                angles="xy",
                scale_units="xy",
                scale=1.0,
                width=0.005,
                label=lab,
                zorder=5,
            )
    pad = 0.08 * (span if span > 0 else 1.0) + arrow_len  # keep markers and arrows inside the frame
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small", framealpha=0.85)
    err = float(np.linalg.norm(p[-1] - xd))
    ax.set_title(f"planar servoing, {label}: final error {err:.2f} mm")
    fig.tight_layout()
    return save_figure(fig, out)

