"""Redraw every figure in docs/figures from the command that draws it, so the docs can follow a change of the code.

    python scripts/redraw_figures.py [--quick] [--only demo,adaptation,shape] [--work DIR]

Each source runs one dmsnn command into ``--work`` (a temporary folder by default) and copies the figures it
drew into docs/figures under the names the pages use. Without ``--quick`` the runs are the ones the pages'
tables were measured with (``dmsnn demo``: about 2 min on 2 cores; ``reproduce adaptation``: about 30 min;
``reproduce shape``: 14-27 min); with ``--quick`` every reproduction runs its ``--quick`` variant (minutes, for a
look at a change, not for the pages: the tables beside the figures come from the full runs). ``FIGURES`` is the one
list of what draws each figure; ``tests/test_docs_site.py`` checks that every figure a page shows is in it.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from dmsnn.cli import main as dmsnn

DOCS_FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"

SOURCES: dict[str, list[str]] = {
    "demo": ["demo"],
    "adaptation": ["reproduce", "adaptation"],
    "shape": ["reproduce", "shape"],
}
"""The dmsnn command of each source (``--out`` and ``--quick`` are added)."""

FIGURES: dict[str, tuple[str, str]] = {
    "demo_paths.png": ("demo", "servo_2d.png"),
    "adaptation.png": ("adaptation", "adaptation.png"),
    "shape_contours.png": ("shape", "contours.png"),
    "shape_rms_vs_step.png": ("shape", "rms_vs_step.png"),
    "shape_camera.gif": ("shape", "camera.gif"),
}
"""docs/figures name -> (source, the file its command writes in its --out folder)."""


def redraw(sources: list[str], quick: bool, work: Path) -> list[Path]:
    """Run each of ``sources`` into ``work``/<source> and copy its figures into docs/figures; the copied paths."""
    copied = []
    for source in sources:
        out = work / source
        quick_flag = ["--quick"] if quick and source != "demo" else []  # the demo has no quick variant
        code = dmsnn([*SOURCES[source], "--out", str(out), *quick_flag])
        if code != 0:
            raise SystemExit(f"dmsnn {' '.join(SOURCES[source])} exited with {code}: no figure of it was copied")
        for name, (of, drawn) in FIGURES.items():
            if of == source:
                shutil.copyfile(out / drawn, DOCS_FIGURES / name)
                copied.append(DOCS_FIGURES / name)
    return copied


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the reproductions' --quick variants")
    parser.add_argument("--only", default=",".join(SOURCES), help=f"comma-separated sources of {list(SOURCES)}")
    parser.add_argument("--work", type=Path, help="where the runs write (default: a temporary folder)")
    args = parser.parse_args(argv)
    sources = args.only.split(",")
    unknown = [s for s in sources if s not in SOURCES]
    if unknown:
        parser.error(f"--only: unknown source(s) {unknown}; choose from {list(SOURCES)}")
    with tempfile.TemporaryDirectory() as tmp:
        for path in redraw(sources, args.quick, args.work or Path(tmp)):
            print(f"redrawn: {path.relative_to(DOCS_FIGURES.parents[1])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
