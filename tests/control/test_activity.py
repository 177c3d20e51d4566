"""Activity as a cost (dmsnn.control.activity): the spikes and synaptic events a spiking controller counts per control
period and per reach are those of the rasters its network produced, and `dmsnn servo` reports them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmsnn.cli import main
from dmsnn.control.activity import Activity, activity_summary, synaptic_fanout
from dmsnn.control.controllers import DmsnnController
from dmsnn.control.servo import ServoSettings, servo_trial
from dmsnn.engine import Raster
from dmsnn.modelio import load_model


def test_fanout_counts_synapses_of_nonzero_weight() -> None:
    exc = np.array([[1.0, 0.0, 2.0], [0.0, 0.0, 0.0]])
    inh = np.array([[-1.0, 0.0, 0.0], [0.0, -3.0, 0.0]])
    lateral = np.array([[0.0, -1.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert synaptic_fanout(exc, inh, lateral).tolist() == [3, 1, 2, 1, 0]


def test_counts_are_the_rasters_and_their_fanout() -> None:
    act = Activity(n_inputs=2, fanout=np.array([3, 1, 2, 1, 0]), dt_ms=1.0)
    act.add(Raster(np.array([0, 0, 1, 4]), np.array([0, 2, 0, 4])), 5, warmup=True)
    act.add(Raster(np.array([2]), np.array([1])), 5)
    assert (act.input_spikes, act.output_spikes, act.synaptic_events) == (3, 2, 3 + 2 + 3 + 0 + 1)
    assert (act.periods, act.steps, act.warmup_steps) == (1, 10, 5)
    other = Activity(2, act.fanout, 1.0)
    other.add(Raster(np.array([0]), np.array([3])), 5)
    summary = activity_summary([act.snapshot(), other])
    assert summary["per_reach"] == {"input_spikes": 1.5, "output_spikes": 1.5, "spikes": 3.0, "synaptic_events": 5.0}
    assert summary["per_control_period"]["spikes"] == 3.0 and summary["simulated_ms_per_reach"] == 7.5
    act.clear()
    assert act.spikes == act.synaptic_events == act.periods == 0


def test_a_trial_keeps_its_controllers_counts(model_file) -> None:
    """The counts of a trial equal the spikes of its network counted from the rasters, and reset between trials."""
    model = load_model(model_file)
    controller = DmsnnController(model)
    spec, robot = model.spec, model.robot
    rasters: list[Raster] = []
    run = controller.sim.run
    controller.sim.run = lambda ext, n: rasters.append(run(ext, n)) or rasters[-1]
    rng = np.random.default_rng(0)
    q0, goal = robot.sample_joints(rng, 2)
    settings = ServoSettings(max_steps=12)
    for _ in range(2):
        rasters.clear()
        trial = servo_trial(robot, controller, q0, robot.fk(goal), settings)
        neurons = np.concatenate([r.neurons for r in rasters])
        assert trial.activity.input_spikes == int(np.count_nonzero(neurons < spec.n_inputs)) > 0
        assert trial.activity.output_spikes == int(np.count_nonzero(neurons >= spec.n_inputs))
        assert trial.activity.periods == trial.steps == 12
        assert trial.activity.warmup_steps == controller.warmup_steps
        assert trial.activity.synaptic_events == int(controller.activity.fanout[neurons].sum())


def test_servo_json_reports_activity_per_period_and_reach(model_file, tmp_path) -> None:
    out = tmp_path / "s.json"
    assert main(["servo", str(model_file), "--targets", "2", "--repeats", "1", "--json", str(out)]) == 0
    act = json.loads(out.read_text())["activity"]
    assert act["per_control_period"]["synaptic_events"] > act["per_control_period"]["spikes"] > 0
    assert act["per_reach"]["spikes"] == pytest.approx(
        act["per_control_period"]["spikes"] * act["control_periods_per_reach"]
    )
    assert act["warmup_ms_per_reach"] == 100.0
    pinv = tmp_path / "p.json"
    assert main(["servo", str(model_file), "--targets", "1", "--controller", "pinv", "--json", str(pinv)]) == 0
    assert "activity" not in json.loads(pinv.read_text())
