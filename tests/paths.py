"""Where the checkout's files are, for a test in any folder (``from paths import ROOT, DATA``): ``ROOT`` the
repository, ``DATA`` tests/data (the robot files the tests load)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
