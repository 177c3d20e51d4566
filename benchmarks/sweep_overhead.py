"""Per-task overhead of the executor, and whether batching seeds per task makes small sweeps faster.

    python benchmarks/sweep_overhead.py [--workers 2] [--runs 12] [--batch 4]

Measures, on an embedded cluster of ``--workers`` processes: its start (s); the round trip of a
task that does nothing (ms, 200 tasks); then ``--runs`` tiny planar2dof runs (300 training
iterations, 2 targets x 1: the smallest run a sweep makes) three ways: in this process one after
another, one task per run (what ``dmsnn sweep`` does), and ``--batch`` runs per task.
"""

from __future__ import annotations

import argparse
import time

from dmsnn.config import load_config
from dmsnn.executor import Executor
from dmsnn.experiments import sweep

TINY = ["training.iterations=300", "servo.targets=2", "servo.repeats=1"]


def nothing(x: int) -> int:
    return x


def run_batch(cfgs: list[dict]) -> list[dict]:
    return [sweep.run(c) for c in cfgs]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--batch", type=int, default=4)
    args = ap.parse_args()
    cfgs = [load_config("planar2dof", [*TINY, f"training.seed={s}"]) for s in range(args.runs)]
    sweep.run(cfgs[0])  # JIT cache loaded in this process too
    t0 = time.perf_counter()
    for c in cfgs:
        sweep.run(c)
    serial = time.perf_counter() - t0
    with Executor(workers=args.workers) as ex:
        t0 = time.perf_counter()
        ex.submit(nothing, 0).result()
        start = time.perf_counter() - t0
        t0 = time.perf_counter()
        list(ex.map(nothing, range(200)))
        per_task_ms = 1e3 * (time.perf_counter() - t0) / 200
        list(ex.map(sweep.run, cfgs[: args.workers * 2]))  # every worker warm (imports, JIT cache)
        t0 = time.perf_counter()
        list(ex.as_completed([ex.submit(sweep.run, c) for c in cfgs]))
        one_per_task = time.perf_counter() - t0
        batches = [cfgs[i : i + args.batch] for i in range(0, len(cfgs), args.batch)]
        t0 = time.perf_counter()
        list(ex.as_completed([ex.submit(run_batch, b) for b in batches]))
        batched = time.perf_counter() - t0
    print(f"embedded cluster of {args.workers} workers: started in {start:.2f} s")
    print(f"empty task round trip: {per_task_ms:.2f} ms per task (200 tasks, in order)")
    print(f"{args.runs} tiny planar runs: {serial:.2f} s in this process, one after another")
    print(f"  one run per task:       {one_per_task:.2f} s on {args.workers} workers")
    print(f"  {args.batch} runs per task:       {batched:.2f} s on {args.workers} workers")


if __name__ == "__main__":
    main()
