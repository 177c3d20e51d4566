"""Training iterations and control periods of one of ``dmsnn bench``'s networks under several sets of overrides, on the
same stimuli, taking turns: what a change to the model (fewer outputs, the rest snap, ...) would buy.

    python benchmarks/variants.py 4dof-conjunctive "" "network.neurons_per_bundle=68" \
        "network.neurons_per_bundle=68,network.drive.rest_snap_mv=0.001" [--iterations 800] [--rounds 3]

Each variant is a comma-separated list of ``--set`` overrides on top of the size's own ("": none). For each: ms per
80 ms training iteration (the variants' simulators take turns in chunks of the stimuli, as in the bench), spikes per
iteration, the inputs still moving at the end, and the control period without and with online learning after that
training, each the least of ``--rounds`` rounds in which the variants take turns (as the bench does, with 200 periods
a round). The stimuli are drawn for each variant's network from the same seed.
"""

from __future__ import annotations

import argparse

import numpy as np

from dmsnn.config import load_config
from dmsnn.engine import make_simulator
from dmsnn.tools import engine_bench


def compare(size: str, variants: list[tuple[str, tuple[str, ...]]], iterations: int = 800, rounds: int = 3) -> None:
    """Print one line per (label, overrides) of ``variants`` for the bench network ``size``."""
    m, n, preset, base = engine_bench.SIZES[size]
    runs = []
    for label, overrides in variants:
        cfg = load_config(preset, (*base, *overrides))
        ranges, spec, ext = engine_bench.network_and_stimuli(cfg, m, n, iterations)
        runs.append((label, cfg, ranges, make_simulator(spec), ext))
    steps = runs[0][3].spec.timing.steps_per_iteration
    trained = engine_bench._interleaved_train_ms([(sim, ext) for _, _, _, sim, ext in runs], steps, chunks=16)
    pairs = [(cfg, sim) for _, cfg, _, sim, _ in runs]
    control = engine_bench._interleaved_control_ms(pairs, runs[0][2], m, n, seed=1, rounds=rounds)
    for (label, _, _, sim, ext), (ms, counts), (plain, learning) in zip(runs, trained, control):
        moving = int(np.isnan(sim._settled_at).sum())
        print(
            f"{size} {label}: {sim.spec.n_neurons} neurons, {ms:.3f} ms per iteration ({counts.sum() / len(ext):.0f} "
            f"spikes, {moving} inputs moving at the end); control {plain:.3f} ms, "
            f"with online learning {learning:.3f} ms"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("size", choices=list(engine_bench.SIZES))
    parser.add_argument("variants", nargs="+", help='comma-separated KEY=VALUE overrides each ("": none)')
    parser.add_argument("--iterations", type=int, default=800)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    variants = [(v or "defaults", tuple(o for o in v.split(",") if o)) for v in args.variants]
    compare(args.size, variants, args.iterations, args.rounds)


if __name__ == "__main__":
    main()
