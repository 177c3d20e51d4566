"""The cable world through the commands (make_world, dmsnn train / babble / servo): its settings, its babbling run on
disk, its four controllers, the refusals, and the network learning the shape map end to end on a small case."""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from dmsnn.cli import main  # noqa: E402
from dmsnn.config import SHAPE_CONTROLLERS, load_config  # noqa: E402
from dmsnn.control import AdaptiveDmsnnController  # noqa: E402
from dmsnn.errors import ConfigError, ModelFileError  # noqa: E402
from dmsnn.modelio import load_model  # noqa: E402
from dmsnn.settings import section  # noqa: E402
from dmsnn.worlds import CableWorld, make_world  # noqa: E402
from dmsnn.worlds.cable import (  # noqa: E402
    SHIPPED,
    SOFT,
    CableSpec,
    shape_servo_trial,  # noqa: E402
)
from dmsnn.worlds.cable.dataset import load_babbling, save_babbling  # noqa: E402
from dmsnn.worlds.cable.shape_servo import TrialResult, start_rms_m  # noqa: E402
from dmsnn.worlds.cable.world import (  # noqa: E402
    babbling_samples,
    servo_settings,
    shape_features,
    summarize,
    with_cable,
)

SMALL = ["shape_servo.babble_samples=120", "training.iterations=300", 'shape_servo.sensor="truth"']


def test_the_presets_are_the_shipped_object_and_its_soft_variant():
    assert CableSpec.from_mapping(load_config("cable-shape")["cable"]) == SHIPPED
    assert CableSpec.from_mapping(load_config("cable-shape-soft")["cable"]) == SOFT
    world = make_world(load_config("cable-shape"))
    assert isinstance(world, CableWorld) and world.protocol_section == "shape_servo" and world.takes_dataset


def test_a_bad_cable_value_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match=r"cable.mass_kg must be a number in \[0.0001, 5.0\], got -1"):
        load_config("cable-shape", ["cable.mass_kg=-1"])
    cfg = load_config("cable-shape", ["cable.x_range_m=[0.17, 0.299]"])
    with pytest.raises(ConfigError, match="gripper box reaches"):
        CableSpec.from_mapping(cfg["cable"])


def test_more_harmonics_than_points_are_refused():
    cfg = load_config("cable-shape", ["shape_servo.harmonics=12", "shape_servo.points=10"])
    with pytest.raises(ConfigError, match=r"harmonics = 12 needs at least 13 centre-line points; .*points = 10"):
        shape_features(section(cfg, "shape_servo"))


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cable") / "m.npz"
    assert main(["train", "cable-shape", "--out", str(out), "--quiet", *[a for s in SMALL for a in ("--set", s)]]) == 0
    return out


def test_train_records_the_babbling_run_beside_the_model(trained: Path):
    cfg = load_config("cable-shape", SMALL)
    data = load_babbling(trained.with_name("m.babbling.npz"), cfg, 6)
    assert data.pose.shape == (120, 3) and data.dfeatures.shape == (120, 6)
    model = load_model(trained)
    assert (model.n_joints, model.task_dim) == (3, 6) and model.xdot_transform.shape == (3, 6)
    samples = babbling_samples(data, 0.1)
    np.testing.assert_allclose(samples.xdot, data.dfeatures / 0.1)


@pytest.mark.parametrize("controller", SHAPE_CONTROLLERS)
def test_servo_writes_the_json_of_each_controller(trained: Path, tmp_path: Path, controller: str, capsys):
    out = tmp_path / "s.json"
    assert (
        main(["servo", str(trained), "--targets", "2", "--seed", "7", "--controller", controller, "--json", str(out)])
        == 0
    )
    summary = json.loads(out.read_text())
    assert summary["controller"] == controller and summary["n_targets"] == 2 and len(summary["trials"]) == 2
    assert 0.0 <= summary["success_rate"] <= 1.0 and summary["final_contour_rms_mm"] > 0
    assert {"layout", "n_neurons", "median_steps", "stops"} <= set(summary) and summary["target_set"] == "random"
    assert f"{controller} shape servoing: success" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--controller", "pinv"], r"must be one of \['dmsnn', 'dmsnn-adapting', 'broyden', 'fd-jacobian', 'linear'\]"),
        (["--robot", "ur:10.0.0.1"], "--robot: the cable world is simulated"),
        (["--dry-run"], "--dry-run: the cable world is simulated"),
    ],
)
def test_servo_refuses_what_the_cable_world_does_not_take(trained: Path, args, match, capsys):
    assert main(["servo", str(trained), "--targets", "1", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(match, err)


def test_the_target_set_settings_are_refused_out_of_range_naming_the_field():
    with pytest.raises(ConfigError, match=r"shape_servo.target_set must be one of \['random', 'far'\], got 'near'"):
        load_config("cable-shape", ['shape_servo.target_set="near"'])
    with pytest.raises(ConfigError, match=r"shape_servo.far_min_rms_mm must be a number in \(0.0, 300.0\], got 0"):
        load_config("cable-shape", ["shape_servo.far_min_rms_mm=0"])


def test_the_far_target_set_starts_each_trial_far_from_its_target():
    world = make_world(load_config("cable-shape", [*SMALL, 'shape_servo.target_set="far"']))
    with world.opened() as (plant, sensor):
        tasks = world.tasks(plant, sensor, 2, seed=2)
        assert all(start_rms_m(plant, sensor, t) >= 0.065 for t in tasks)


def test_servo_takes_the_target_set_and_refuses_a_bad_one(trained: Path, tmp_path: Path, capsys):
    out = tmp_path / "far.json"
    args = ["--targets", "1", "--seed", "7", "--target-set", "far", "--json", str(out)]
    assert main(["servo", str(trained), *args]) == 0
    assert json.loads(out.read_text())["target_set"] == "far"
    assert "of 1 far targets" in capsys.readouterr().out
    assert main(["servo", str(trained), "--targets", "1", "--target-set", "near"]) == 2
    assert "--target-set must be one of ['random', 'far'], got 'near'" in capsys.readouterr().err


def test_servo_refuses_the_target_set_for_a_model_of_another_world(tmp_path: Path, capsys):
    model = tmp_path / "arm.npz"
    assert main(["train", "planar2dof", "--set", "training.iterations=20", "--out", str(model), "--quiet"]) == 0
    assert main(["servo", str(model), "--targets", "1", "--target-set", "far"]) == 2
    err = capsys.readouterr().err
    assert "--target-set applies to cable-world models only" in err and "'kinematic'" in err


def test_a_babbling_run_of_another_object_is_refused(trained: Path, tmp_path: Path, capsys):
    args = ["train", "cable-shape-soft", "--out", str(tmp_path / "soft.npz"), "--dataset"]
    assert main([*args, str(trained.with_name("m.babbling.npz")), *[a for s in SMALL for a in ("--set", s)]]) == 2
    err = capsys.readouterr().err
    assert "was recorded with other [cable] settings" in err and "length_m" in err and "mass_kg" in err
    assert not (tmp_path / "soft.npz").exists()


def test_a_corrupt_babbling_run_is_refused(tmp_path: Path):
    bad = tmp_path / "b.npz"
    bad.write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(ModelFileError, match="is corrupt"):
        load_babbling(bad, load_config("cable-shape"), 6)


def test_a_babbling_run_round_trips_and_a_misshapen_one_is_refused(trained: Path, tmp_path: Path):
    cfg = load_config("cable-shape", SMALL)
    data = load_babbling(trained.with_name("m.babbling.npz"), cfg, 6)
    again = load_babbling(save_babbling(tmp_path / "again.npz", data, cfg), cfg, 6)
    np.testing.assert_array_equal(again.dfeatures, data.dfeatures)
    with pytest.raises(ModelFileError, match=r"features must be a finite array of shape \(120, 8\)"):
        load_babbling(tmp_path / "again.npz", cfg, 8)


def test_babble_command_writes_a_run_and_refuses_devices(tmp_path: Path, capsys):
    out = tmp_path / "b.npz"
    sets = [a for s in SMALL for a in ("--set", s)]
    assert main(["babble", "cable-shape", "--out", str(out), *sets]) == 0
    assert load_babbling(out, load_config("cable-shape", SMALL), 6).pose.shape == (120, 3)
    assert main(["babble", "cable-shape", "--out", str(tmp_path / "c.npz"), "--robot", "ur:10.0.0.1", *sets]) == 2
    assert "the cable world is simulated" in capsys.readouterr().err


@pytest.mark.slow
def test_the_network_learns_to_shape_the_cable():
    """End to end on a small but real case (ground-truth centre line, 3000 babbling moves, the preset's network):
    the network reaches most shapes of a development target seed within the step budget. Measured: 14 and 17 of
    these 20 with training seeds 0 and 1; the threshold sits two standard errors below."""
    cfg = load_config(
        "cable-shape", ["shape_servo.babble_samples=3000", 'shape_servo.sensor="truth"', "training.seed=0"]
    )
    world = make_world(cfg)
    model = world._train_on(world._babbling(None, None, lambda line: None)).model
    trials = world.run(model, ["dmsnn"], targets=20, seed=3)["dmsnn"]
    assert sum(t.success for t in trials) >= 10


@pytest.mark.render
@pytest.mark.slow
def test_reproduce_shape_quick_writes_its_table_and_figures(tmp_path: Path):
    """The reproduction's contract on a quick run: a row per object x controller x target seed, the figures drawn
    from the trials (the RMS curves start at each trial's start error), and the report."""
    from dmsnn.experiments.shape import BASELINES, FAR_OBJECT, TARGET_SEEDS, reproduce

    cfg = load_config("cable-shape", ['shape_servo.sensor="truth"'])
    res = reproduce(cfg, tmp_path, quick=True, progress=False)
    shipped = [(r["controller"], r["target_seed"]) for r in res["rows"] if r["object"] == "shipped"]
    assert shipped == [(c, t) for t in TARGET_SEEDS for c in ("dmsnn", *BASELINES)]
    far = [(r["controller"], r["target_seed"]) for r in res["rows"] if r["object"] == FAR_OBJECT]
    assert far == shipped
    for variant in ("soft", "rolled camera"):
        rows = {r["controller"] for r in res["rows"] if r["object"] == f"{variant} (trained on shipped)"}
        assert rows == {"dmsnn", "dmsnn-adapting", "broyden", "linear"}
    assert all(r["n_targets"] == 3 and 0 <= r["success_rate"] <= 1 for r in res["rows"])
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["rows"] == json.loads(json.dumps(res["rows"]).replace("NaN", "null"))  # no success: no median
    assert (tmp_path / "report.md").read_text().count("| shipped |") == len(shipped)
    assert (tmp_path / "report.md").read_text().count(f"| {FAR_OBJECT} |") == len(far)
    for name in ("rms_vs_step.png", "contours.png", "camera.gif", "model_seed0.npz", "babbling_seed0.npz"):
        assert (tmp_path / name).stat().st_size > 1000
    with Image.open(tmp_path / "camera.gif") as gif:
        assert gif.n_frames > 1 and gif.size == (200, 160)


def test_the_adapting_network_learns_in_the_shape_loop(trained: Path):
    """dmsnn-adapting is the AdaptiveDmsnnController at the loop's period (plain dmsnn stays frozen: the preset
    leaves control.online_learning off); with the preset's settings it refits its coding from the moves of a short
    run (no STDP: iterations_per_period 0), and the coding it learned carries over to the next trial."""
    model = load_model(trained)
    world = make_world(model.settings.to_dict())
    settings = replace(servo_settings(world.settings), max_steps=15)
    with world.opened() as (plant, sensor):
        assert not isinstance(world.controller(model, "dmsnn", plant, sensor), AdaptiveDmsnnController)
        ctl = world.controller(model, "dmsnn-adapting", plant, sensor)
        assert isinstance(ctl, AdaptiveDmsnnController) and ctl.pairs.period_s == world.settings.period_s
        learned = []
        for task in world.tasks(plant, sensor, 3, seed=7):
            shape_servo_trial(plant, sensor, ctl, task.target_points, settings, start=task.start)
            learned.append(ctl.coding_refits)
    assert learned == sorted(learned) and learned[-1] > 0, learned
    adapted = ctl.adapted_model()
    assert ctl.iterations_learned == 0 and adapted.meta["online_coding_refits"] == learned[-1]
    assert not np.allclose(adapted.xdot_transform, model.xdot_transform)
    np.testing.assert_array_equal(adapted.weights.exc, model.weights.exc)


def test_servo_takes_another_cable_table(trained: Path, tmp_path: Path):
    """--cable PRESET_OR_TOML: the model servoes that [cable] (object and camera); the rest stays the model's."""
    out = tmp_path / "s.json"
    args = ["servo", str(trained), "--targets", "1", "--seed", "7", "--cable", "cable-shape-rolled", "--json", str(out)]
    assert main(args) == 0
    assert json.loads(out.read_text())["cable"] == "cable-shape-rolled"
    cfg = load_model(trained).settings.to_dict()
    rolled = with_cable(cfg, "cable-shape-rolled")
    assert rolled["cable"]["camera_roll_deg"] == 90.0 and rolled["shape_servo"] == cfg["shape_servo"]
    assert CableSpec.from_mapping(with_cable(cfg, "cable-shape-soft")["cable"]) == SOFT


def test_another_cable_table_is_refused_naming_why(trained: Path, tmp_path: Path, capsys):
    cfg = load_model(trained).settings.to_dict()
    with pytest.raises(ConfigError, match=r"--cable applies to cable models .* this model's is 'kinematic'"):
        with_cable(load_config("planar2dof"), "cable-shape-soft")
    with pytest.raises(ConfigError, match=r"--cable planar2dof: its world.kind is 'kinematic'; it must be \"cable\""):
        with_cable(cfg, "planar2dof")
    wider = tmp_path / "wider.toml"
    wider.write_text('[world]\nkind = "cable"\n[cable]\nz_range_m = [-0.12, 0.06]\n')
    with pytest.raises(ConfigError, match=r"cable.z_range_m = \[-0.12, 0.06\] must equal the model's \[-0.1, 0.06\]"):
        with_cable(cfg, wider)
    assert main(["servo", str(trained), "--targets", "1", "--cable", str(wider)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "cable.z_range_m" in err


def test_a_babbling_run_recorded_before_the_camera_roll_reads_it_as_zero(trained: Path, tmp_path: Path):
    cfg = load_config("cable-shape", SMALL)
    data = load_babbling(trained.with_name("m.babbling.npz"), cfg, 6)
    older = {**cfg, "cable": {k: v for k, v in cfg["cable"].items() if k != "camera_roll_deg"}}
    path = save_babbling(tmp_path / "older.npz", data, older)
    assert load_babbling(path, cfg, 6).pose.shape == (120, 3)
    with pytest.raises(ModelFileError, match="camera_roll_deg differ"):
        load_babbling(path, load_config("cable-shape", [*SMALL, "cable.camera_roll_deg=90"]), 6)


def test_the_summary_takes_the_median_final_rms_over_the_trials_that_saw_their_shape():
    trials = [
        TrialResult("success", 3, [0.01, 0.001]),
        TrialResult("max_steps", 150, [0.02, 0.004]),
        TrialResult("lost_contour", 0, []),  # the start never seen whole: no final RMS
    ]
    s = summarize("dmsnn", trials)
    assert s["final_contour_rms_mm"] == pytest.approx(2.5) and s["success_rate"] == pytest.approx(1 / 3)
    assert s["median_steps"] == 3 and s["stops"] == {"lost_contour": 1, "max_steps": 1, "success": 1}
    assert math.isnan(s["trials"][2]["final_contour_rms_mm"])
