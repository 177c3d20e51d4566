"""Bad input and interruptions: one clear refusal naming the field, exit code 2 (130 on Ctrl-C), nothing written."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmsnn.cli import main
from dmsnn.config import SCHEMA, load_config
from dmsnn.control.controllers import LinearMapController, PinvController
from dmsnn.errors import ConfigError, SensorError
from dmsnn.robots import PlanarArm, make_robot
from dmsnn.settings_tree import load_settings
from dmsnn.training import trainer

# ---------------------------------------------------------------- config files and values


def test_config_that_is_a_directory_or_not_utf8(tmp_path):
    with pytest.raises(ConfigError, match="is a directory, not a TOML file"):
        load_config(tmp_path)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('[experiment]\nname = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match="is not UTF-8 text"):
        load_config(bad)


def test_robot_table_without_kind_says_kind_is_required(tmp_path):
    cfg = tmp_path / "r.toml"
    cfg.write_text("[robot]\nlink_lengths_m = [0.3, 0.3]\njoint_ranges_deg = [[0, 90], [30, 120]]\n")
    with pytest.raises(ConfigError, match=r"robot.kind is required: one of \['dh', 'mjcf', 'planar', 'ur3'\]"):
        load_config(cfg)


@pytest.mark.parametrize("value", ["[true, 0.25]", '["a", 0.25]', "[[0.3], 0.25]"])
def test_robot_numbers_are_not_cast_from_booleans_or_strings(value):
    with pytest.raises(ConfigError, match="robot.link_lengths_m must be a list of numbers"):
        load_config("planar2dof", [f"robot.link_lengths_m={value}"])


def test_experiment_section_is_validated():
    with pytest.raises(ConfigError, match="experiment.name must be a non-empty string"):
        load_config("planar2dof", ["experiment.name=3"])
    with pytest.raises(ConfigError, match="unknown key experiment.title"):
        load_config("planar2dof", ["experiment.title=x"])


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            ["network.timing.dt_ms=10", "network.timing.iteration_ms=1"],
            r"network.timing.iteration_ms \(1\) must be at least network.timing.dt_ms \(10\)",
        ),
        (["network.timing.dt_ms=10", "control.period_ms=5"], r"control.period_ms \(5\) must be at least"),
        (["control.readout_ms=10"], r"control.readout_ms \(10\) must be at least control.period_ms \(20\)"),
    ],
)
def test_timing_that_leaves_no_step_is_refused(overrides, message):
    with pytest.raises(ConfigError, match=message):
        load_config("planar2dof", overrides)


def _scalar_keys():
    return [(section, key) for section, fields in SCHEMA.items() for key in fields]


@settings(max_examples=300, deadline=None)
@given(
    key=st.sampled_from(_scalar_keys()),
    value=st.one_of(
        st.integers(-(10**12), 10**12),
        st.floats(allow_nan=True, allow_infinity=True),
        st.booleans(),
        st.text(max_size=8),
        st.lists(st.one_of(st.integers(-5, 5), st.floats(-10, 10), st.booleans()), max_size=3),
    ),
)
def test_config_loader_fuzz_accepts_or_refuses_cleanly(key, value):
    section, name = key
    cfg: dict = {}
    parts = section.split(".")
    node = cfg
    for part in parts:
        node = node.setdefault(part, {})
    node[name] = value
    try:
        out = load_config(cfg)
    except ConfigError as exc:
        assert f"{section}.{name}" in str(exc) or "must be at least" in str(exc) or "layout" in str(exc)
        return
    got = out
    for part in parts:
        got = got[part]
    v = got[name]
    if isinstance(v, float):
        assert math.isfinite(v)


# ---------------------------------------------------------------- command line


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "m.npz"
    assert main(["train", "planar2dof", "--set", "training.iterations=30", "--out", str(path), "--quiet"]) == 0
    return path


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--targets", "0"], "--targets must be an integer in [1, 100000], got 0"),
        (["--repeats", "-1"], "--repeats must be an integer in [1, 100000], got -1"),
        (["--seed", "-5"], "--seed must be an integer in [0, 4294967295], got -5"),
        (["--targets", "100000", "--repeats", "100000"], "GiB (limit 4 GiB)"),
    ],
)
def test_servo_flags_go_through_the_schema(model_file, capsys, argv, message):
    assert main(["servo", str(model_file), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_servo_defaults_come_from_the_model_config(model_file, tmp_path, capsys):
    out = tmp_path / "s.json"
    assert (
        main(
            [
                "train",
                "planar2dof",
                "--set",
                "training.iterations=30",
                "--set",
                "servo.targets=2",
                "--set",
                "servo.repeats=1",
                "--out",
                str(tmp_path / "m2.npz"),
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["servo", str(tmp_path / "m2.npz"), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["n_trials"] == 2


@pytest.mark.parametrize(
    "argv, message",
    [
        (["tune", "--neuron", "0.02,0.2,-65,100"], "--neuron.d must be a number in [-50.0, 50.0], got 100.0"),
        (["tune", "--neuron", "0.02,0.2,-65,8", "--current", "1e9"], "--current must be a number in [-1000.0, 1000.0]"),
        (["bench", "--iterations", "0"], "--iterations must be an integer in [1, 20000], got 0"),
        (["bench", "--sizes", "2dof,9dof"], "--sizes must name some of 2dof, 4dof, 2dof-conjunctive"),
        (
            ["reproduce", "summation", "--out", "OUT", "--workers", "0"],
            "--workers must be an integer in [1, 64], got 0",
        ),
    ],
)
def test_other_numeric_flags_are_checked(tmp_path, capsys, argv, message):
    argv = [str(tmp_path / "o") if a == "OUT" else a for a in argv]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_output_paths_are_checked_before_the_work(model_file, tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    cases = [
        (["train", "planar2dof", "--out", str(tmp_path)], "--out"),  # a directory where a file goes
        (["train", "planar2dof", "--out", str(tmp_path / "afile" / "m.npz")], "which is a file"),
        (["servo", str(model_file), "--json", str(tmp_path)], "is a directory; give a file name"),
        (["reproduce", "summation", "--out", str(tmp_path / "afile")], "is a file, not a directory"),
        (["demo", "--out", str(tmp_path / "afile")], "is a file, not a directory"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # nothing written


def test_ctrl_c_exits_130_and_keeps_the_previous_model(model_file, monkeypatch, capsys):
    before = model_file.read_bytes()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(trainer, "learn", interrupted)
    assert main(["train", "planar2dof", "--out", str(model_file), "--quiet"]) == 130
    err = capsys.readouterr().err
    assert err.startswith("dmsnn: interrupted") and err.count("\n") == 1 and "Traceback" not in err
    assert model_file.read_bytes() == before


def test_unexpected_error_is_one_line_with_a_debug_hint(tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(trainer, "learn", broken)
    assert main(["train", "planar2dof", "--out", str(tmp_path / "m.npz"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err == "dmsnn: unexpected error: RuntimeError: boom (rerun with --debug for the traceback)\n"
    with pytest.raises(RuntimeError, match="boom"):
        main(["--debug", "train", "planar2dof", "--out", str(tmp_path / "m.npz"), "--quiet"])


# ---------------------------------------------------------------- controllers


@pytest.mark.parametrize("q", [np.array([np.nan, 0.5]), np.array([0.1, 0.2, 0.3])])
def test_every_controller_validates_q_at_reset(q):
    robot = make_robot(load_config("planar2dof")["robot"])
    for ctrl in (PinvController(robot), LinearMapController(np.eye(2))):
        with pytest.raises(SensorError, match="q "):
            ctrl.reset(q)


# ---------------------------------------------------------------- a custom robot from Python


class LongArm(PlanarArm):
    """A robot class the config cannot name."""


def test_train_takes_a_robot_object_and_a_saved_model_refuses_to_guess_it(tmp_path, capsys):
    from dmsnn.modelio import load_model, save_model
    from dmsnn.training import train
    from dmsnn.worlds import servo_report

    robot = LongArm([0.4, 0.3], [[0.0, 90.0], [30.0, 120.0]])
    model = train(load_settings("planar2dof", ["training.iterations=200"]), robot=robot).model
    assert model.robot is robot and model.meta["custom_robot"] == "LongArm"
    assert servo_report(model, "pinv", {"targets": 2, "repeats": 1}).summary()["success_rate"] == 1.0
    path = save_model(model, tmp_path / "m.npz")
    loaded = load_model(path)
    with pytest.raises(ConfigError, match=r"custom robot \(LongArm\) .* model.attach_robot\(robot\)"):
        loaded.robot  # noqa: B018
    assert main(["servo", str(path)]) == 2
    assert "custom robot (LongArm)" in capsys.readouterr().err
    assert loaded.attach_robot(robot).robot is robot
    with pytest.raises(ConfigError, match="3 joints"):
        loaded.attach_robot(PlanarArm([0.2, 0.2, 0.2], [[0, 60], [20, 80], [20, 80]]))


def test_training_too_large_for_memory_is_refused_before_sampling(tmp_path, capsys):
    argv = ["train", "planar2dof", "--set", "training.iterations=10000000", "--out", str(tmp_path / "m.npz")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "training.iterations = 10000000 (checkpoint_every 300) with 216 neurons would need" in err
    assert not (tmp_path / "m.npz").exists()
