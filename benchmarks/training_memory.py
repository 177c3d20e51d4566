"""Peak memory of training: measured in a fresh process against the size guard's prediction.

For each config and iteration count, a child process trains as ``dmsnn train`` does
(``train(settings)``: no spike counts, no kept checkpoints) and reports its peak resident set
(VmHWM from /proc/self/status, ru_maxrss where /proc is missing) and what
``check_training_size`` predicted before drawing a sample. The table shows both and their
ratio, and for each config the change of the peak from the fewest to the most iterations
(the goal: within 10 %; the prediction within 20 % of the measurement). A first child trains
one iteration of planar2dof: the base the guard assumes (``BASE_RSS_BYTES``).

    python benchmarks/training_memory.py                       # the three configs, 3000 and 30000 iterations
    python benchmarks/training_memory.py --iterations 3000,6000 --configs planar2dof
    python benchmarks/training_memory.py --keep-checkpoints    # TrainingRun.checkpoints kept (grows)
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

CONFIGS = {
    "planar2dof": ("planar2dof", []),
    "planar2dof-conjunctive": ("planar2dof", ["network.layout=conjunctive"]),
    "ur3-kinematic-conjunctive": ("ur3-kinematic", ["network.layout=conjunctive"]),
}
MIB = 2**20


def peak_rss_bytes() -> int:
    """This process's peak resident set (bytes)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux


def child(preset: str, iterations: int, overrides: list[str], keep_checkpoints: bool) -> None:
    from dmsnn.robots import make_robot
    from dmsnn.settings_tree import load_settings
    from dmsnn.training import train
    from dmsnn.training.memory import check_training_size

    settings = load_settings(preset, [*overrides, f"training.iterations={iterations}"])
    robot = make_robot(settings.robot)
    est = check_training_size(settings, robot.n_joints, robot.task_dim, keep_checkpoints=keep_checkpoints)
    t0 = time.perf_counter()
    run = train(settings, keep_checkpoints=keep_checkpoints)
    wall = time.perf_counter() - t0
    parts = ("base", "network", "currents", "samples", "drawing", "checkpoints", "spike_counts")
    print(
        json.dumps(
            {
                "n_neurons": run.model.spec.n_neurons,
                "batch_iterations": est.batch_iterations,
                "measured": peak_rss_bytes(),
                "predicted": est.total,
                "parts": {k: getattr(est, k) for k in parts},
                "wall_s": wall,
            }
        )
    )


def measure(preset: str, iterations: int, overrides: list[str], keep_checkpoints: bool) -> dict:
    cmd = [sys.executable, __file__, "--child", preset, str(iterations), *overrides]
    if keep_checkpoints:
        cmd.append("--keep-checkpoints")
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        args = sys.argv[2:]
        keep = "--keep-checkpoints" in args
        args = [a for a in args if a != "--keep-checkpoints"]
        child(args[0], int(args[1]), args[2:], keep)
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", default=",".join(CONFIGS), help=f"comma-separated, of {', '.join(CONFIGS)}")
    ap.add_argument("--iterations", default="3000,30000", help="comma-separated iteration counts")
    ap.add_argument("--keep-checkpoints", action="store_true", help="train(..., keep_checkpoints=True)")
    ap.add_argument("--json", help="also write the rows here")
    args = ap.parse_args()
    counts = [int(x) for x in args.iterations.split(",")]

    from dmsnn.training.memory import BASE_RSS_BYTES

    base = measure("planar2dof", 1, [], False)
    print(
        f"base: 1 iteration of planar2dof peaks at {base['measured'] / MIB:.0f} MiB "
        f"(BASE_RSS_BYTES = {BASE_RSS_BYTES / MIB:.0f} MiB; prediction {base['predicted'] / MIB:.0f} MiB)\n"
    )
    rows = []
    print(f"{'config':28s} {'iterations':>10s} {'neurons':>7s} {'batch':>6s} {'measured MiB':>12s} "
          f"{'predicted MiB':>13s} {'pred/meas':>9s} {'wall s':>7s}")  # fmt: skip
    for name in args.configs.split(","):
        preset, overrides = CONFIGS[name]
        for n in counts:
            r = {"config": name, "iterations": n, **measure(preset, n, overrides, args.keep_checkpoints)}
            rows.append(r)
            print(
                f"{name:28s} {n:>10d} {r['n_neurons']:>7d} {r['batch_iterations']:>6d} {r['measured'] / MIB:>12.1f} "
                f"{r['predicted'] / MIB:>13.1f} {r['predicted'] / r['measured']:>9.2f} {r['wall_s']:>7.1f}",
                flush=True,
            )
    print(f"\n{'config':28s} {'peak change, ' + str(counts[0]) + ' -> ' + str(counts[-1]) + ' iterations':>40s}")
    for name in args.configs.split(","):
        first, last = (
            next(r for r in rows if r["config"] == name and r["iterations"] == n) for n in (counts[0], counts[-1])
        )
        change = last["measured"] / first["measured"] - 1
        print(f"{name:28s} {(last['measured'] - first['measured']) / MIB:>+30.1f} MiB ({100 * change:+.1f} %)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"base": base, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
