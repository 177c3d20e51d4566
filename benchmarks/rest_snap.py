"""The rest snap's cost and gain: training iterations and control periods with ``network.drive.rest_snap_mv`` off
and on, on the same stimuli, taking turns.

    python benchmarks/rest_snap.py [--sizes 4dof-conjunctive,7dof-conjunctive] [--snaps false,0.001]
                                   [--iterations 800] [--rounds 3]

For each of ``dmsnn bench``'s sizes: ms per 80 ms training iteration (the snaps' simulators take turns in chunks
of the stimuli, as in the bench), the inputs still moving at the end, and the control period without and with
online learning after that training, each the least of ``--rounds`` rounds in which the snaps take turns (as the
bench does, with 200 periods a round).
"""

from __future__ import annotations

import argparse

import numpy as np

from dmsnn import bench
from dmsnn.config import load_config
from dmsnn.engine import make_simulator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="4dof-conjunctive,7dof-conjunctive", help=f"of {','.join(bench.SIZES)}")
    parser.add_argument("--snaps", default="false,0.001", help="network.drive.rest_snap_mv values (false: off)")
    parser.add_argument("--iterations", type=int, default=800)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    for size in args.sizes.split(","):
        m, n, preset, overrides = bench.SIZES[size]
        runs = []
        for snap in args.snaps.split(","):
            cfg = load_config(preset, (*overrides, f"network.drive.rest_snap_mv={snap}"))
            ranges, spec, ext = bench.network_and_stimuli(cfg, m, n, args.iterations)
            runs.append((snap, cfg, ranges, make_simulator(spec), ext))
        steps = spec.timing.steps_per_iteration
        trained = bench._interleaved_train_ms([(sim, ext) for _, _, _, sim, ext in runs], steps, chunks=16)
        pairs = [(cfg, sim) for _, cfg, _, sim, _ in runs]
        control = bench._interleaved_control_ms(pairs, runs[0][2], m, n, seed=1, rounds=args.rounds)
        for (snap, _, _, sim, ext), (ms, counts), (plain, learning) in zip(runs, trained, control):
            moving = int(np.isnan(sim._settled_at).sum())
            print(
                f"{size} rest_snap_mv={snap}: {ms:.3f} ms per iteration ({counts.sum() / len(ext):.0f} spikes, "
                f"{moving} inputs moving at the end); control {plain:.3f} ms, with online learning {learning:.3f} ms"
            )


if __name__ == "__main__":
    main()
