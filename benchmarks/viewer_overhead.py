"""What ``--record`` costs a servo run: the same model, targets and seed servoed without and with a Rerun
recording (file only), taking turns, in ms per control period; and the recording's size per period.

``python benchmarks/viewer_overhead.py [--config planar2dof] [--targets 2] [--seed 7] [--rounds 2]`` (needs the
``viewer`` extra). The model is trained here from the preset (its own training seed). Prints one line per round and
whether the trials with a recording were bit for bit the trials without.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.viewer import Recording, ServoLog
from dmsnn.worlds import servo_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="planar2dof", help="a kinematic-world preset or TOML file")
    ap.add_argument("--targets", type=int, default=2)
    ap.add_argument("--seed", type=int, default=7, help="servo target seed (not 100 or 200, the reported ones)")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    model = train(load_settings(args.config)).model
    servo = {"targets": args.targets, "repeats": 1, "seed": args.seed}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.rrd"
        for k in range(args.rounds):
            start = time.perf_counter()
            plain = servo_report(model, servo=servo)
            plain_s = time.perf_counter() - start
            with Recording("overhead", record_to=out) as recording:
                start = time.perf_counter()
                seen = servo_report(model, servo=servo, observer=ServoLog(recording, model))
                seen_s = time.perf_counter() - start
            periods = sum(t.steps + 1 for t in plain.trials)
            same = all((a.path == b.path).all() for a, b in zip(plain.trials, seen.trials))
            print(
                f"round {k + 1}: {args.config}, {args.targets} targets (seed {args.seed}), {periods} periods: "
                f"{1e3 * plain_s / periods:.3f} ms per period without, {1e3 * seen_s / periods:.3f} ms with "
                f"--record (+{1e3 * (seen_s - plain_s) / periods:.3f} ms); {out.stat().st_size / 1e3:.0f} kB, "
                f"{out.stat().st_size / periods / 1e3:.2f} kB per period; same trials: {same}"
            )


if __name__ == "__main__":
    main()
