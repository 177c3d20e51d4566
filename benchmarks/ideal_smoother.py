"""What a conjunctive code can learn at best: its noise-free, rate-based counterpart, with no spiking network.

    python benchmarks/ideal_smoother.py panda-kinematic [--samples 6000] [--set key=value ...]

Each input neuron's weights settle on the mean of the taught joint velocities over the samples that drive it,
weighted by its activation; at control time the outputs read the activation-weighted mixture of those means.
This script computes that double-kernel smoother exactly, with the preset's own input code (posture centres
or grid × directions, its widths, margins, joint scales and floor) and exact targets theta_dot = pinv(J) xdot:
for ``--samples`` training pairs drawn as training draws them (joints as the layout asks,
``network.conjunctive.edge_margin``; unit directions uniform on the sphere),
est_i = sum_s a_i(s) theta_dot_s / sum_s a_i(s) and theta_dot(q, d) = sum_i a_i(q, d) est_i / sum_i a_i(q, d).
It prints the angle between J(q) theta_dot and d over 2000 random (q, d) (q uniform in the ranges), and the
gain |J theta_dot| / |d|. The network cannot do better than its code: if this bound is above a goal, no STDP or
control setting will reach the goal (docs/layouts.md).
"""

from __future__ import annotations

import argparse

import numpy as np

from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.training.datasets import draw_postures, random_directions


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("preset")
    ap.add_argument("--samples", type=int, default=6000)
    ap.add_argument("--tests", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    # a short training run builds the model exactly as the preset does (ranges, joint scales from the data)
    model = train(load_settings(args.preset, ["training.iterations=200", *args.overrides])).model
    spec, layout, robot = model.spec, model.layout, model.robot
    rng = np.random.default_rng(args.seed)

    def draw(n: int, edge_margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        return draw_postures(robot, rng, n, edge_margin), random_directions(rng, n, robot.task_dim)

    def activations(q: np.ndarray, d: np.ndarray) -> np.ndarray:
        a = spec.input_currents(layout.input_values(q, d * model.reference_speed_m_s))
        return (a / a.max()).astype(np.float32)

    q, d = draw(args.samples, layout.training_edge_margin())
    taught = np.stack([np.linalg.pinv(robot.jacobian(qk)) @ dk for qk, dk in zip(q, d)])
    a = activations(q, d)
    est = (a.T @ taught) / np.maximum(a.sum(axis=0), 1e-30)[:, None]
    qt, dt = draw(args.tests)
    b = activations(qt, dt)
    drive = b.sum(axis=1)
    if np.any(drive == 0):
        print(f"{np.count_nonzero(drive == 0)} of {args.tests} test points drive no input: the code has gaps")
        qt, dt, b, drive = qt[drive > 0], dt[drive > 0], b[drive > 0], drive[drive > 0]
    commanded = (b @ est) / drive[:, None]
    v = np.einsum("kij,kj->ki", np.stack([robot.jacobian(qk) for qk in qt]), commanded)
    speed = np.linalg.norm(v, axis=1)
    cos = np.sum(v * dt, axis=1) / speed
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    print(
        f"{args.preset} {' '.join(args.overrides)}: {spec.n_inputs} inputs, {args.samples} samples "
        f"(mean activation-weighted samples per input {a.sum(axis=0).mean():.2f}); ideal direction error "
        f"mean {angle.mean():.2f} deg, median {np.median(angle):.2f} deg; gain {np.median(speed):.2f}"
    )


if __name__ == "__main__":
    main()
