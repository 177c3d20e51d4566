"""`dmsnn babble`, `train --dataset` and `servo` on the simulator, through the hardware path's flags (small runs)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.worlds import camera
from dmsnn.worlds.camera.rendered_arm import MujocoCameraArm

SIM = ["--robot", "sim", "--camera", "sim"]


@pytest.fixture
def sent(monkeypatch):
    """Every velocity command that reached a MuJoCo arm (what a dry run must not send)."""
    calls: list[np.ndarray] = []
    original = MujocoCameraArm.send_velocity

    def record(self, qdot):
        calls.append(np.array(qdot))
        original(self, qdot)

    monkeypatch.setattr(MujocoCameraArm, "send_velocity", record)
    return calls


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 60-sample babbling run and a model trained on it (trials capped at 3 s)."""
    tmp = tmp_path_factory.mktemp("ur3cli")
    data, model = tmp / "b.npz", tmp / "m.npz"
    small = ["--set", "training.iterations=60", "--set", "visual_servo.max_time_s=3"]
    assert main(["babble", "ur3-planar", *small, *SIM, "--out", str(data)]) == 0
    assert main(["train", "ur3-planar", *small, "--dataset", str(data), "--out", str(model), "--quiet"]) == 0
    return data, model


@pytest.mark.render
def test_babble_records_a_dataset_that_trains(recorded, capsys):
    data, model = recorded
    back = camera.load_dataset(data, load_config("ur3-planar"))
    assert back["theta"].shape == (60, 3) and back["marker_m"].shape == (60, 3)
    assert model.stat().st_size > 0


@pytest.mark.render
def test_babble_dry_run_on_the_simulator_reads_the_sensors_and_sends_nothing(sent, tmp_path, capsys):
    out = tmp_path / "never.npz"
    assert main(["babble", "ur3-spatial", *SIM, "--dry-run", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert sent == [] and not out.exists()
    assert text.count("dry run: would send [") == 11 and "recorded 10 samples (0 frames without the marker)" in text
    assert "nothing was sent and no dataset was written" in text


@pytest.mark.render
def test_servo_draws_targets_from_the_babbling_run(recorded, tmp_path, capsys):
    data, model = recorded
    out = tmp_path / "servo.json"
    assert main(["servo", str(model), "--targets", "1", *SIM, "--json", str(out)]) == 2
    assert "--targets (the babbled workspace) needs the babbling run: give --dataset" in capsys.readouterr().err
    args = ["servo", str(model), "--targets", "1", "--controller", "pinv", "--dataset", str(data)]
    assert main([*args, *SIM, "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["controller"] == "pinv" and res["n_targets"] == 1 and res["dry_run"] is False
    assert "start posture" not in capsys.readouterr().out  # the commanded motion reached it


@pytest.mark.render
def test_servo_dry_run_on_the_simulator(recorded, sent, capsys):
    data, model = recorded
    assert main(["servo", str(model), "--target-px", "300,200", *SIM, "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert sent == [] and text.count("dry run: would send [") == 10 and "dmsnn target 0: not reached" in text
    assert main(["servo", str(model), "--targets", "1", "--dataset", str(data), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert sent == [] and "start posture not reached" in text  # nothing moves in a dry run


@pytest.mark.render
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "ur:"], "--robot must be sim or ur:HOST"),
        (["--robot", "ur:10.0.0.1"], "--robot ur:10.0.0.1 with --camera sim"),
        (["--camera", "kinect"], "--camera must be sim, realsense or realsense:SERIAL"),
        (["--target-px", "300"], "--target-px must be U,V or U,V,DEPTH_MM"),
        (["--target-px", "900,10"], "--target-px 900,10 lies outside the 640 x 480 image"),
    ],
)
def test_bad_servo_flags_exit_2_naming_the_flag(recorded, capsys, argv, message):
    assert main(["servo", str(recorded[1]), *argv]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.render
def test_a_target_outside_the_image_is_refused_before_the_arm_is_connected(recorded, capsys, monkeypatch):
    from dmsnn.worlds.camera import commands as pipeline

    def never(*args, **kwargs):
        raise AssertionError("the devices were opened for a target that cannot be servoed")

    monkeypatch.setattr(pipeline, "open_devices", never)
    argv = ["servo", str(recorded[1]), "--robot", "ur:10.0.0.99", "--camera", "realsense", "--target-px", "900,10"]
    assert main(argv) == 2
    assert "--target-px 900,10 lies outside the 640 x 480 image" in capsys.readouterr().err


def test_bad_babble_input_exits_2(tmp_path, capsys):
    out = str(tmp_path / "b.npz")
    assert main(["babble", "ur3-planar", "--set", "hardware.max_joint_speed_rad_s=4", "--out", out]) == 2
    assert "hardware.max_joint_speed_rad_s must be a number in (0.0, 3.14" in capsys.readouterr().err
    assert main(["babble", "ur3-planar"]) == 2
    assert "needs --out DATA.npz (or --dry-run" in capsys.readouterr().err
    assert main(["babble", "planar2dof", "--out", out]) == 2
    assert "dmsnn babble needs a UR3 config of the camera world" in capsys.readouterr().err
    assert main(["babble", "ur3-planar", "--robot", "ur:bad host", "--camera", "realsense", "--out", out]) == 2
    assert "--robot must be sim or ur:HOST" in capsys.readouterr().err


def test_hardware_flags_apply_to_ur3_models_only(tmp_path, capsys):
    model = tmp_path / "p.npz"
    assert main(["train", "planar2dof", "--set", "training.iterations=20", "--out", str(model), "--quiet"]) == 0
    assert main(["servo", str(model), "--robot", "sim"]) == 2
    assert "apply to camera-world models only" in capsys.readouterr().err
