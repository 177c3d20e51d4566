"""Summation (paper §III-A), separate 1-D layout: the error under one changed setting at a time.

    python benchmarks/summation_settings.py

Held-out training seeds 3 and 4 (the reported runs use 0-2); about 30 s. The paper reports 7.5 %
for this layout; dmsnn measures about 10 % (README).
"""

import numpy as np

from dmsnn.config import load_config
from dmsnn.experiments.summation import run_layout

CHANGES = [
    [],
    ["summation.readout_ms=300.0"],
    ["summation.settle_ms=300.0"],
    ["summation.iterations=9000"],
    ["network.tuning_width_steps=1.0"],
    ["network.tuning_width_steps=2.5"],
    ["network.drive.output_bias=0.6"],
    ["network.drive.output_bias=0.9"],
    ["network.inhibition.gain=6.0"],
    ["network.inhibition.gain=1.0"],
    ["network.stdp.s=0.0025"],
    ["network.synapses.incoming_budget=false"],
]


def main() -> None:
    for over in CHANGES:
        cfg = load_config("summation", over)
        errs = [run_layout(cfg, "1d", s)["mean_error_pct_of_range"] for s in (3, 4)]
        label = over or "defaults"
        print(label, f"1d error {np.mean(errs):.2f} % (seeds 3, 4: {errs[0]:.2f}, {errs[1]:.2f})", flush=True)


if __name__ == "__main__":
    main()
