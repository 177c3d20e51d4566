"""A/B timing of ``Simulator.train`` between an older revision of dmsnn and this checkout, on the same stimuli.

    python benchmarks/engine_ab.py 221e31b [--reps 3] [--iterations 2000] [--sizes 2dof,4dof]

Extracts ``src/`` of the revision with ``git archive`` into a temporary directory, then runs each
version in its own process, alternately, ``--reps`` times, on the bench's networks (``--sizes``, of
``dmsnn bench``'s; the conjunctive ones need a revision with their presets, 0.7.0 or later) under the
same stimuli, saved once by this checkout. Prints min and median ms per 80 ms
iteration (process CPU time, so another job on the other core matters less). Works back to 0.2.0,
whose ``Simulator`` is a class rather than ``make_simulator``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = {  # joints, task dims, preset (None: the defaults), overrides: as dmsnn.tools.engine_bench.SIZES
    "2dof": (2, 2, None, []),
    "4dof": (4, 3, None, ["network.neurons_per_bundle=136"]),
    "2dof-conjunctive": (2, 2, "planar2dof", ["network.layout=conjunctive"]),
    "4dof-conjunctive": (4, 3, "ur3-spatial", ["network.layout=conjunctive"]),
    "6dof-conjunctive": (6, 3, "ur5e-kinematic", []),
    "7dof-conjunctive": (7, 3, "panda-kinematic", []),
}

CHILD = r"""
import json, sys, time
import numpy as np
src, ext_path, m, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
preset, overrides = json.loads(sys.argv[5]), json.loads(sys.argv[6])
sys.path.insert(0, src)
from dmsnn.config import load_config
try:
    from dmsnn.engine import make_simulator
except ImportError:  # 0.2.0
    from dmsnn.engine import Simulator as make_simulator
try:
    from dmsnn.model.from_config import build_spec
except ImportError:  # 0.2.0
    from dmsnn.model.from_config import build_spec
names = [f"theta{i + 1}" for i in range(m)] + [f"xdot{i + 1}" for i in range(n)]
names += [f"thetadot{i + 1}" for i in range(m)]
spec = build_spec(load_config(preset, overrides), {k: [-1.0, 1.0] for k in names}, m, n)
ext = np.load(ext_path)
make_simulator(spec).train(ext[:2], 80)
sim = make_simulator(spec)
t0 = time.process_time()
sim.train(ext, 80)
print(json.dumps(1e3 * (time.process_time() - t0) / len(ext)))
"""


def stimuli(tmp: Path, iterations: int, sizes: list[str]) -> dict[str, Path]:
    """The bench's random stimuli for each size, written by this checkout (both versions read the same file)."""
    sys.path.insert(0, str(ROOT / "src"))
    from dmsnn.config import load_config
    from dmsnn.model.from_config import build_spec, differential_map_layout

    paths = {}
    for size in sizes:
        m, n, preset, overrides = SIZES[size]
        cfg = load_config(preset, overrides)
        layout = differential_map_layout(cfg, m, n)
        names = layout.task.scalars + layout.task.velocity_names + layout.task.outputs
        spec = build_spec(cfg, {k: [-1.0, 1.0] for k in names}, m, n)
        rng = np.random.default_rng(0)
        draw = [rng.uniform(-1, 1, (iterations, k)) for k in (m, n, m)]
        values = layout.values(*draw)
        paths[size] = tmp / f"ext_{size}.npy"
        np.save(paths[size], np.concatenate([spec.input_currents(values), spec.teacher_currents(values)], axis=1))
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", help="the older revision (a commit or tag), e.g. 221e31b for 0.2.0")
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=2000)
    parser.add_argument("--sizes", default="2dof,4dof", help=f"comma-separated, of {','.join(SIZES)}")
    args = parser.parse_args()
    sizes = args.sizes.split(",")
    unknown = sorted(set(sizes) - set(SIZES))
    if unknown:
        parser.error(f"--sizes: unknown size {unknown[0]}; allowed: {', '.join(SIZES)}")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.rev, "src"], capture_output=True, check=True)
        tarfile.open(fileobj=BytesIO(archive.stdout)).extractall(tmp / "old", filter="data")
        ext = stimuli(tmp, args.iterations, sizes)
        versions = {args.rev: tmp / "old" / "src", "this checkout": ROOT / "src"}
        times: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.reps):
            for tag, src in versions.items():
                for size in sizes:
                    m, n, preset, overrides = SIZES[size]
                    argv = [str(src), str(ext[size]), str(m), str(n), json.dumps(preset), json.dumps(overrides)]
                    cmd = [sys.executable, "-c", CHILD, *argv]
                    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
                    times.setdefault((tag, size), []).append(json.loads(out.stdout.strip().splitlines()[-1]))
    for (tag, size), values in times.items():
        print(f"{tag:>14} {size}: min {min(values):.4f} ms, median {float(np.median(values)):.4f} ms per iteration")


if __name__ == "__main__":
    main()
