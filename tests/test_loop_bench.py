"""``dmsnn bench --loop`` (dmsnn.tools.loop_bench): every servo preset's step on the clock, its figures and refusals. No
figure is asserted against a speed: the machine decides those (docs/rate.md)."""

from __future__ import annotations

import pytest

from dmsnn.cli import main
from dmsnn.errors import ConfigError
from dmsnn.tools.loop_bench import RATES_HZ, loop_lines, loop_presets, run_loop_bench


def test_the_presets_timed_are_the_servo_presets_of_the_kinematic_and_camera_worlds():
    presets = loop_presets()
    assert {"planar2dof", "ur3-kinematic", "ur5e-camera", "ur3-planar"} <= set(presets)
    assert not [p for p in presets if p.startswith("cable") or p == "summation"]


def test_a_preset_is_timed_at_every_rate_without_and_with_learning():
    res = run_loop_bench(["planar2dof"], seconds=0.05)
    runs = res["planar2dof"]["runs"]
    assert [(r["learning"], r["rate_hz"]) for r in runs] == [(lf, r) for lf in (False, True) for r in RATES_HZ]
    for r in runs:
        assert r["steps"] == max(1, round(0.05 * r["rate_hz"])) and r["deadline_stops"] == 0
        assert r["compute_ms_p50"] <= r["compute_ms_p99"] <= r["compute_ms_max"]
        assert 0 <= r["missed_deadlines"] <= r["steps"]
    lines = loop_lines(res)
    assert len(lines) == 1 + len(runs) and lines[1].startswith("planar2dof") and "separate" in lines[1]


def test_an_unknown_preset_is_refused_naming_the_allowed_ones():
    with pytest.raises(ConfigError, match=r"--presets must name some of .*planar2dof.*, got cable-shape"):
        run_loop_bench(["cable-shape"])


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["bench", "--loop", "--peers"], "--peers and --sizes are the engine bench's"),
        (["bench", "--presets", "planar2dof"], "--presets names the presets of bench --loop"),
    ],
)
def test_flags_of_the_other_bench_are_refused(argv, match, capsys):
    assert main(argv) == 2
    assert match in capsys.readouterr().err
