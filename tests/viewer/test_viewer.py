"""Watching a run (dmsnn.viewer, docs/viewer.md): the servo loops' observer, and the Rerun recordings of
``--record`` read back with Rerun's own reader and checked against what the loop did (the same trials rerun
without an observer), ``rerun rrd verify`` (the viewer's loader) on each file, ``--view`` spawning the viewer,
the atomic write, and the refusal without the optional extra."""

from __future__ import annotations

import io
import json
import re
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from paths import ROOT

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.control import PinvController, ServoSettings, servo_trial
from dmsnn.control.observer import KinematicStep, StepRecord
from dmsnn.modelio import load_model
from dmsnn.robots import PlanarArm, link_points, make_robot
from dmsnn.worlds import servo_report

SIM = ["--robot", "sim", "--camera", "sim"]
PAGE = ROOT / "docs" / "viewer.md"


class Seen:
    """A ServoObserver that keeps what it is shown."""

    def __init__(self) -> None:
        self.started: list[tuple[str, int]] = []
        self.steps: list[StepRecord] = []
        self.ended: list[Any] = []

    def trial_started(self, controller: Any, index: int) -> None:
        self.started.append((controller.name, index))

    def step(self, record: StepRecord) -> None:
        self.steps.append(record)

    def trial_ended(self, result: Any) -> None:
        self.ended.append(result)


def read_back(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    """Every row of a recording, by entity: (step, {column: value}), in step order (Rerun's RrdReader)."""
    rr = pytest.importorskip("rerun")
    rows: dict[str, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    for chunk in rr.chunk.RrdReader(path).store().stream():
        batch = chunk.to_record_batch()
        if "step" not in batch.schema.names:
            continue
        columns = [c for c in batch.schema.names if ":" in c]
        table = batch.select(["step", *columns]).to_pydict()
        for k, step in enumerate(table["step"]):
            rows[chunk.entity_path].append((step, {c: table[c][k] for c in columns}))
    return {entity: sorted(r, key=lambda row: row[0]) for entity, r in rows.items()}


def read_static(path: Path) -> dict[str, dict[str, Any]]:
    """The static rows of a recording (an entity's colour and size), by entity: {column: value}."""
    rr = pytest.importorskip("rerun")
    rows: dict[str, dict[str, Any]] = {}
    for chunk in rr.chunk.RrdReader(path).store().stream():
        batch = chunk.to_record_batch()
        if chunk.is_static and not chunk.entity_path.startswith("/__"):
            table = batch.select([c for c in batch.schema.names if ":" in c]).to_pydict()
            rows.setdefault(chunk.entity_path, {}).update({c: v[0] for c, v in table.items()})
    return rows


def documented(rows: dict[str, Any], model: Any = None) -> None:
    """Every entity of a recording is in docs/viewer.md's tables (an output bundle's weights as the placeholder)."""
    page = PAGE.read_text()
    bundles = {f"weights/{b.name}" for b in model.spec.outputs} if model is not None else set()
    for entity in rows:
        name = "weights/<output bundle>" if entity.lstrip("/") in bundles else entity.lstrip("/")
        assert f"`{name}`" in page, f"{entity} is logged but not in docs/viewer.md"


def verified_by_rerun(path: Path) -> None:
    """``rerun rrd verify``: the viewer's own loader reads the file without error."""
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    done = subprocess.run([exe, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_the_loop_shows_every_period_and_runs_the_same_trial_as_without_an_observer():
    arm = PlanarArm([0.3, 0.3], [[0, 90], [30, 120]])
    q0, target = np.array([0.3, 1.2]), arm.fk(np.array([1.0, 0.6]))
    settings = ServoSettings(max_steps=200)
    seen = Seen()
    trial = servo_trial(arm, PinvController(arm), q0, target, settings, target_index=3, observer=seen)
    alone = servo_trial(arm, PinvController(arm), q0, target, settings, target_index=3)
    np.testing.assert_array_equal(trial.path, alone.path)
    assert trial.success and seen.started == [("pinv", 3)] and seen.ended == [trial]
    assert len(seen.steps) == trial.steps + 1 and all(isinstance(s, KinematicStep) for s in seen.steps)
    assert [s.index for s in seen.steps] == list(range(trial.steps + 1))
    np.testing.assert_array_equal(np.array([s.position_m for s in seen.steps]), trial.path)
    np.testing.assert_array_equal(np.array([s.v_desired for s in seen.steps[:-1]]), trial.v_desired)
    last = seen.steps[-1]
    assert last.commanded is None and last.applied is None and last.v_desired is None
    np.testing.assert_allclose(last.time_s, trial.steps * settings.period_s)


@pytest.mark.parametrize("preset, n_points", [("planar3link", 4), ("ur3-kinematic", 8), ("panda-kinematic", 9)])
def test_the_arm_is_drawn_from_its_base_through_its_joints_to_the_end_effector(preset, n_points):
    robot = make_robot(load_config(preset)["robot"])
    q = robot.sample_joints(np.random.default_rng(1), 1)[0]
    points = link_points(robot, q)
    assert points.shape == (n_points, robot.task_dim)
    np.testing.assert_array_equal(points[0], 0.0)
    np.testing.assert_allclose(points[-1], robot.fk(q), atol=1e-12)


@pytest.fixture(scope="module")
def planar(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A planar2dof model (1000 iterations: its output layer spikes; trials capped at 40 periods) trained with
    --record, and its recording."""
    pytest.importorskip("rerun")
    tmp = tmp_path_factory.mktemp("viewer")
    model, recording = tmp / "m.npz", tmp / "train.rrd"
    small = ["--set", "training.iterations=1000", "--set", "servo.max_steps=40"]
    assert main(["train", "planar2dof", *small, "--out", str(model), "--quiet", "--record", str(recording)]) == 0
    return model, recording


def test_train_records_the_weights_of_each_checkpoint(planar):
    model_path, recording = planar
    verified_by_rerun(recording)
    rows = read_back(recording)
    model = load_model(model_path)
    documented(rows, model)
    start = 0
    for bundle in model.spec.outputs:
        logged = rows[f"/weights/{bundle.name}"]
        assert [step for step, _ in logged] == [300, 600, 900, 1000]  # training.checkpoint_every = 300, and the end
        tensor = logged[-1][1]["Tensor:data"][0]
        block = np.array(tensor["buffer"]).reshape(tensor["shape"])
        np.testing.assert_array_equal(block, model.weights.net[:, start : start + bundle.size])
        start += bundle.size
    assert start == model.spec.n_outputs
    means = [row["Scalars:scalars"][0] for _, row in rows["/weights/mean_abs"]]
    assert len(means) == 4 and means[-1] == pytest.approx(np.mean(np.abs(model.weights.net)))


def test_a_recorded_planar_servo_run_reads_back_as_the_trials_it_ran(planar, tmp_path):
    model_path, _ = planar
    out, js = tmp_path / "servo.rrd", tmp_path / "s.json"
    args = ["servo", str(model_path), "--targets", "2", "--repeats", "1", "--seed", "5", "--record", str(out)]
    assert main([*args, "--json", str(js)]) == 0
    verified_by_rerun(out)
    rows = read_back(out)
    documented(rows)
    model = load_model(model_path)
    trials = servo_report(model, servo={"targets": 2, "repeats": 1, "seed": 5}).trials
    assert json.loads(js.read_text())["n_trials"] == 2
    path = np.concatenate([t.path for t in trials])
    n_commands = sum(t.steps for t in trials)
    assert len(rows["/world/end_effector"]) == len(path) == n_commands + 2
    effector = np.array([r["Points3D:positions"][0] for _, r in rows["/world/end_effector"]])
    np.testing.assert_allclose(effector[:, :2], path, atol=1e-6)  # Rerun stores positions as float32
    np.testing.assert_array_equal(effector[:, 2], 0.0)  # a planar arm in the z = 0 plane
    targets = np.concatenate([np.repeat(t.target_x[None], t.steps + 1, axis=0) for t in trials])
    errors = np.array([r["Scalars:scalars"][0] for _, r in rows["/error/task_mm"]])
    np.testing.assert_allclose(errors, 1e3 * np.linalg.norm(targets - path, axis=1), rtol=1e-12)
    steps = [s for s, _ in rows["/world/end_effector"]]
    assert steps == list(range(len(path)))  # one step per period, counted over the run
    desired = np.array([r["Scalars:scalars"] for _, r in rows["/command/v_desired"]])
    np.testing.assert_array_equal(desired, np.concatenate([t.v_desired for t in trials]))
    arm = rows["/world/arm"][0][1]["LineStrips3D:strips"][0]
    np.testing.assert_allclose(np.array(arm)[:, :2], model.robot.joint_positions(trials[0].start_q), atol=1e-6)
    assert len(rows["/network/output_spikes"]) == len(rows["/network/bundles"]) == n_commands
    bundles = np.array([r["Scalars:scalars"] for _, r in rows["/network/bundles"]])
    assert bundles.shape == (n_commands, model.n_joints)
    spikes = np.concatenate(
        [np.array(r["Points2D:positions"]).reshape(-1, 2) for _, r in rows["/network/output_spikes"]]
    )
    assert len(spikes) > 0 and np.any(bundles != 0)  # the output layer spoke
    period_ms = model.settings.get("control.period_ms")
    assert np.all((spikes[:, 0] >= 0) & (spikes[:, 0] < period_ms))  # ms since the period started
    assert np.all((spikes[:, 1] >= 0) & (spikes[:, 1] < model.spec.n_outputs))  # output neuron index
    np.testing.assert_array_equal(spikes[:, 1], np.round(spikes[:, 1]))
    static = read_static(out)
    assert static["/world/end_effector"]["Points3D:colors"] and static["/world/end_effector"]["Points3D:radii"]
    paths = [np.array(r["LineStrips3D:strips"][0]) for _, r in rows["/world/path"] if r.get("LineStrips3D:strips")]
    assert len(paths) == 2 and np.allclose(paths[1][:, :2], trials[1].path, atol=1e-6)
    lines = [r["TextLog:text"][0] for _, r in rows["/trial"]]
    outcome = ["reached" if t.success else "not reached" for t in trials]
    assert lines == [f"trial {k + 1}: {text}" for k in range(2) for text in (f"dmsnn to target {k}", outcome[k])]


def test_view_spawns_the_viewer_and_still_writes_the_recording(planar, tmp_path, monkeypatch):
    rr = pytest.importorskip("rerun")
    spawned: list[dict[str, Any]] = []
    monkeypatch.setattr(rr.RecordingStream, "spawn", lambda self, **kw: spawned.append(kw))
    out = tmp_path / "v.rrd"
    args = ["servo", str(planar[0]), "--targets", "1", "--repeats", "1", "--view", "--record", str(out)]
    assert main(args) == 0
    assert len(spawned) == 1
    assert Path(spawned[0]["executable_path"]).name == "rerun"
    assert len(read_back(out)["/world/end_effector"]) >= 2


@pytest.mark.parametrize("flag", [["--view"], ["--record", "x.rrd"]])
def test_without_the_extra_the_flags_say_how_to_install_it(model_file, tmp_path, monkeypatch, capsys, flag):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    monkeypatch.chdir(tmp_path)
    assert main(["servo", str(model_file), "--targets", "1", *flag]) == 2
    err = capsys.readouterr().err
    assert f"{flag[0]} needs the Rerun SDK (rerun-sdk), the optional extra 'viewer'" in err
    assert 'pip install -e ".[viewer]"' in err
    assert main(["train", "planar2dof", "--out", "m.npz", *flag]) == 2
    assert "optional extra 'viewer'" in capsys.readouterr().err and list(tmp_path.iterdir()) == []


def test_a_run_that_fails_leaves_no_recording_and_an_older_one_as_it_was(tmp_path):
    pytest.importorskip("rerun")
    from dmsnn.viewer import Recording

    out = tmp_path / "run.rrd"
    out.write_bytes(b"older")
    with pytest.raises(RuntimeError, match="the run failed"):
        with Recording("test", record_to=out) as rec:
            rec.at(0)
            rec.log("error/task_mm", rec.rr.Scalars(1.0))
            raise RuntimeError("the run failed")
    assert out.read_bytes() == b"older" and sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]


def test_an_unwritable_record_path_is_refused_before_any_work(model_file, tmp_path, capsys):
    pytest.importorskip("rerun")
    assert main(["servo", str(model_file), "--record", str(tmp_path)]) == 2
    assert f"--record {tmp_path} is a directory" in capsys.readouterr().err


def test_a_recorded_camera_world_run_holds_the_images_the_marker_and_the_errors(tmp_path):
    pytest.importorskip("rerun")
    from PIL import Image
    data, model, out, js = tmp_path / "b.npz", tmp_path / "m.npz", tmp_path / "c.rrd", tmp_path / "c.json"
    small = ["--set", "training.iterations=60", "--set", "visual_servo.max_time_s=1"]
    assert main(["babble", "ur3-planar", *small, *SIM, "--out", str(data)]) == 0
    assert main(["train", "ur3-planar", *small, "--dataset", str(data), "--out", str(model), "--quiet"]) == 0
    servo = ["servo", str(model), "--targets", "1", "--seed", "0", "--dataset", str(data), *SIM]
    assert main([*servo, "--controller", "pinv", "--record", str(out), "--json", str(js)]) == 0
    verified_by_rerun(out)
    rows = read_back(out)
    documented(rows)
    summary = json.loads(js.read_text())
    images, markers, errors = rows["/camera/image"], rows["/camera/image/marker"], rows["/error/pixel"]
    assert len(images) == len(markers) == len(errors) >= 2
    frame = Image.open(io.BytesIO(bytes(images[0][1]["EncodedImage:blob"][0])))
    cfg = load_model(model).settings.get("camera")
    assert frame.format == "JPEG" and frame.size == (cfg["width"], cfg["height"])
    last = np.array(errors[-1][1]["Scalars:scalars"])
    assert np.abs(last).max() == pytest.approx(summary["final_error_px"][0])
    target = np.array(rows["/camera/image/target"][-1][1]["Points2D:positions"][0])
    marker = np.array(markers[-1][1]["Points2D:positions"][0])
    np.testing.assert_allclose(marker - target, last, atol=1e-3)  # float32 pixels


def test_a_recorded_cable_run_holds_the_contours_and_their_rms(tmp_path):
    pytest.importorskip("rerun")
    model, out, js = tmp_path / "m.npz", tmp_path / "k.rrd", tmp_path / "k.json"
    small = ["shape_servo.babble_samples=120", "training.iterations=300", 'shape_servo.sensor="truth"']
    sets = [a for s in [*small, "shape_servo.max_steps=8"] for a in ("--set", s)]
    assert main(["train", "cable-shape", "--out", str(model), "--quiet", *sets]) == 0
    servo = ["servo", str(model), "--targets", "1", "--seed", "7", "--controller", "linear"]
    assert main([*servo, "--record", str(out), "--json", str(js)]) == 0
    verified_by_rerun(out)
    rows = read_back(out)
    documented(rows)
    trial = json.loads(js.read_text())["trials"][0]
    contours, rms = rows["/cable/contour"], rows["/error/contour_rms_mm"]
    assert len(contours) == len(rms) == trial["steps"] + 1
    assert rms[-1][1]["Scalars:scalars"][0] == pytest.approx(trial["final_contour_rms_mm"])
    ((_, target),) = rows["/cable/target"]
    target_points = np.array(target["LineStrips3D:strips"][0])
    assert target_points.shape[1] == 3 and np.all(target_points[:, 1] == 0.0)  # the x-z plane
    assert len(rows["/command/applied"]) == trial["steps"]


def test_the_observer_example_of_the_docs_page_runs(capsys):
    example = re.search(r"```python\n(.*?)```", PAGE.read_text(), re.S)[1]
    exec(compile(example, str(PAGE), "exec"), {})
    periods, closest_m = capsys.readouterr().out.split()
    assert int(periods) > 1 and 0.0 <= float(closest_m) < 1.0
