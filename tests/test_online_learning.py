"""Online adaptation: sample pairing, the replay buffer, the gates, and learning end to end in a rotated world."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control import (
    AdaptiveDmsnnController,
    DmsnnController,
    OnlineLearningSettings,
    ServoSettings,
    dmsnn_controller,
    servo_trial,
    trial_pairs,
)
from dmsnn.control.online_learning import ReplayBuffer, VelocityPairs, refit_coding_inverse
from dmsnn.errors import ConfigError
from dmsnn.robots import make_robot
from dmsnn.training.trainer import train


def test_settings_defaults_match_the_default_config() -> None:
    assert OnlineLearningSettings.from_config(load_config()) == OnlineLearningSettings()
    assert OnlineLearningSettings.from_config(load_config(None, ["control.online_learning.seed=3"])).seed == 3
    assert not OnlineLearningSettings().enabled  # off by default


@pytest.mark.parametrize(
    "override",
    [
        "control.online_learning.buffer_size=0",
        "control.online_learning.min_speed_ratio=-1",
        "control.online_learning.min_error_deg=200",
        "control.online_learning.coding_rate=1.5",
    ],
)
def test_bad_online_learning_settings_name_the_key(override: str) -> None:
    key = override.split("=")[0]
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(None, [override])


@pytest.mark.parametrize("lam", [1.0, 0.5])
def test_pairs_of_a_linear_motion_satisfy_the_linear_map_exactly(lam: float) -> None:
    """x = A q: whatever the joint velocity does from period to period, the filtered pair keeps xdot = A thetadot,
    and the command filtered alike equals xdot when every command was carried out (xdot_cmd = A thetadot)."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=(2, 3))
    pairs = VelocityPairs(0.02, lam)
    q, out, cmd = np.zeros(3), [], None
    for k in range(30):
        got = pairs(q, a @ q, 0.02 * k, cmd)
        if got is not None:
            out.append(got)
        qdot = rng.normal(size=3)  # a new velocity every period
        cmd = a @ qdot
        q = q + 0.02 * qdot
    assert len(out) == 29
    for _theta, xdot, thetadot, commanded in out:
        np.testing.assert_allclose(xdot, a @ thetadot, atol=1e-12)
        np.testing.assert_allclose(commanded, xdot, atol=1e-12)
    np.testing.assert_allclose(out[0][0], np.zeros(3))


def test_a_gap_or_a_missing_command_restarts_the_pairing() -> None:
    pairs = VelocityPairs(0.02)
    v = np.ones(2)
    assert pairs(np.zeros(2), np.zeros(2), 0.0, None) is None
    assert pairs(np.ones(2), np.ones(2), 0.02, v) is not None
    assert pairs(np.ones(2), np.ones(2), 0.10, v) is None  # a lost frame: 4 periods later
    np.testing.assert_allclose(pairs(2 * np.ones(2), np.ones(2), 0.12, v)[2], [50.0, 50.0])
    assert pairs(np.ones(2), np.ones(2), 0.14, None) is None  # no command was sent over that period


def test_replay_buffer_keeps_the_most_recent_and_flips_signs_together() -> None:
    buf = ReplayBuffer(3, 1, 1)
    for k in range(5):
        buf.add(np.array([k]), np.array([k + 1.0]), np.array([2.0 * (k + 1)]))
    assert len(buf) == 3 and sorted(buf.theta[:, 0]) == [2, 3, 4]
    theta, xdot, thetadot = buf.draw(np.random.default_rng(0), 200)
    assert set(theta[:, 0]) <= {2, 3, 4}
    np.testing.assert_allclose(thetadot, 2 * xdot)  # the pair keeps its relation under the flip
    assert 0.3 < np.mean(xdot < 0) < 0.7


@pytest.fixture(scope="module")
def planar_model():
    cfg = load_config("planar2dof", ["training.iterations=600", "training.checkpoint_every=600"])
    return train(cfg).model


def _moving(
    ctrl: AdaptiveDmsnnController, q: np.ndarray, step: np.ndarray, periods: int = 6, done: np.ndarray | None = None
) -> None:
    """Observe + command 0.1 m/s along x for ``periods``, the sensor moving by ``step`` (m) per period; ``done``:
    the loop carried out that part of each returned joint velocity (per joint; default: all of it, untold)."""
    x = np.zeros(2)
    v = np.array([0.1, 0.0])
    for k in range(periods):
        ctrl.observe(q, x, 0.02 * k)
        qdot = ctrl.command(q, v)
        if done is not None:
            ctrl.carried_out(done * qdot)
        x = x + step


def _turned(deg: float, length_m: float = 0.002) -> np.ndarray:
    a = np.deg2rad(deg)
    return length_m * np.array([np.cos(a), np.sin(a)])


def test_gates_skip_still_slow_obeyed_and_out_of_range_samples(planar_model) -> None:
    q_in = np.deg2rad([45.0, 75.0])
    cases = {
        "still": (q_in, np.zeros(2)),  # the arm does not move (0 m/s)
        "slow": (q_in, _turned(30.0, 0.0006)),  # 0.03 m/s: above the floor, below half the commanded 0.1
        "obeyed": (q_in, _turned(10.0)),  # within min_error_deg (15) of the command: nothing to correct
        "outside": (np.deg2rad([120.0, 75.0]), _turned(30.0)),  # joint 1 beyond its 90 deg
        "wrong": (q_in, _turned(30.0)),  # 30 deg off the command: learned
    }
    learned = {}
    for name, (q, step) in cases.items():
        ctrl = AdaptiveDmsnnController(planar_model)
        _moving(ctrl, q, step)
        learned[name] = ctrl.iterations_learned
    assert learned == {"still": 0, "slow": 0, "obeyed": 0, "outside": 0, "wrong": 5}


def test_the_gates_compare_with_the_command_carried_out(planar_model) -> None:
    """A loop that shrinks the command to a quarter: 0.03 m/s seen is slow against the 0.1 m/s asked for, not
    against the 0.025 m/s carried out (learned)."""
    q = np.deg2rad([45.0, 75.0])
    learned = {}
    for name, done in {"untold": None, "quarter": np.full(2, 0.25)}.items():
        ctrl = AdaptiveDmsnnController(planar_model)
        _moving(ctrl, q, _turned(30.0, 0.0006), done=done)
        learned[name] = ctrl.iterations_learned
    assert learned == {"untold": 0, "quarter": 5}


def test_learning_changes_the_control_weights_and_survives_reset(planar_model) -> None:
    frozen_weights = planar_model.weights.exc.copy()
    ctrl = AdaptiveDmsnnController(planar_model)
    q = np.deg2rad([45.0, 75.0])
    ctrl.reset(q)
    _moving(ctrl, q, _turned(90.0), periods=40)
    adapted = ctrl.adapted_model()
    assert not np.array_equal(adapted.weights.exc, frozen_weights)
    np.testing.assert_array_equal(planar_model.weights.exc, frozen_weights)  # the given model is left as it was
    np.testing.assert_array_equal(ctrl.sim.weights.exc, adapted.weights.exc)  # separate layout: scale 1
    ctrl.reset(q)
    np.testing.assert_array_equal(ctrl.learner.weights.exc, adapted.weights.exc)
    assert adapted.meta["online_iterations"] == ctrl.iterations_learned > 0
    w = adapted.weights
    assert np.all((w.exc >= 0) & (w.exc <= adapted.spec.synapses.c_e))  # STDP's bounds hold online too


def test_the_config_switch_chooses_the_controller(planar_model) -> None:
    assert type(dmsnn_controller(planar_model)) is DmsnnController
    on = dict(planar_model.config)
    on["control"] = {**on["control"], "online_learning": {**on["control"]["online_learning"], "enabled": True}}
    from dataclasses import replace

    assert isinstance(dmsnn_controller(replace(planar_model, config=on)), AdaptiveDmsnnController)


def _rotation(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def test_the_coding_refit_moves_the_inverse_toward_what_the_code_did() -> None:
    rng = np.random.default_rng(0)
    inverse, z, xdot = rng.normal(size=(6, 3)), rng.normal(size=3), rng.normal(size=6)
    new = refit_coding_inverse(inverse, z, xdot, 1.0)
    np.testing.assert_allclose(new @ z, xdot, atol=1e-12)
    across = rng.normal(size=3)
    across -= (across @ z) / (z @ z) * z
    np.testing.assert_allclose(new @ across, inverse @ across, atol=1e-12)  # codes orthogonal to z: as they were
    half = refit_coding_inverse(inverse, z, xdot, 0.5)
    np.testing.assert_allclose(half @ z, 0.5 * (inverse @ z + xdot), atol=1e-12)


@pytest.mark.parametrize("deg", [30.0, 90.0, 170.0])
def test_the_coding_refit_in_a_closed_loop_finds_the_coding_of_a_turned_sensor(deg: float) -> None:
    """Ground truth in closed form: a network that inverts the trained coding T0 (the code z moves the task by
    pinv(T0) z) and a sensor turned by M after training. The network is asked z = T v and the sensor sees
    M pinv(T0) z; the refit converges to T0 M^T, with which the turned sensor's velocities code as the trained ones
    did. In the plane (T0 2 x 2, any angle) and for 6 features coded on 3 axes (M a rotation of the 6)."""
    rng = np.random.default_rng(1)
    cases = [(np.array([[2.0, 0.3], [0.1, 0.7]]), _rotation(deg))]  # a whitening-like coding, not the identity
    q6, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    cases.append((rng.normal(size=(3, 6)), q6))
    for t0, turn in cases:
        inverse = np.linalg.pinv(t0)
        for _ in range(400):
            z = np.linalg.pinv(inverse) @ rng.normal(size=t0.shape[1])
            inverse = refit_coding_inverse(inverse, z, turn @ np.linalg.pinv(t0) @ z, 0.5)
        np.testing.assert_allclose(np.linalg.pinv(inverse), t0 @ turn.T, atol=1e-9)


def test_the_adapting_controller_refits_its_coding_from_the_moves_it_sees(planar_model) -> None:
    """The controller applies the rule to every period past the speed gate, at its coding_rate, weights untouched
    when no STDP iterations are set; the adapted model carries the refitted coding; the given model is left alone."""
    on = load_config(
        planar_model.config,
        ["control.online_learning.coding_rate=0.5", "control.online_learning.iterations_per_period=0"],
    )
    from dataclasses import replace

    trained = planar_model.xdot_transform.copy()
    ctrl = AdaptiveDmsnnController(replace(planar_model, config=on))
    rng, turn = np.random.default_rng(2), _rotation(80.0)
    q, x, inverse = np.deg2rad([45.0, 75.0]), np.zeros(2), np.linalg.pinv(trained)
    ctrl.reset(q)
    asked = None
    for k in range(13):
        ctrl.observe(q, x, 0.02 * k)
        if asked is not None and np.linalg.norm(turn @ asked) >= 0.02:  # the period that ended here, past the gate
            inverse = refit_coding_inverse(inverse, np.linalg.pinv(inverse) @ asked, turn @ asked, 0.5)
        asked = 0.1 * rng.normal(size=2) / np.sqrt(2)
        ctrl.command(q, asked)
        x = x + 0.02 * turn @ asked
    np.testing.assert_allclose(ctrl.presentation.xdot_transform, np.linalg.pinv(inverse), atol=1e-12)
    assert not np.allclose(ctrl.presentation.xdot_transform, trained) and ctrl.iterations_learned == 0
    np.testing.assert_array_equal(planar_model.xdot_transform, trained)
    np.testing.assert_array_equal(ctrl.adapted_model().xdot_transform, ctrl.presentation.xdot_transform)


def test_without_a_coding_rate_the_coding_stays_the_trained_one(planar_model) -> None:
    ctrl = AdaptiveDmsnnController(planar_model)
    assert ctrl.settings.coding_rate == 0.0  # off by default
    q = np.deg2rad([45.0, 75.0])
    ctrl.reset(q)
    _moving(ctrl, q, _turned(90.0), periods=20)
    assert ctrl.iterations_learned > 0
    np.testing.assert_array_equal(ctrl.presentation.xdot_transform, planar_model.xdot_transform)


class RotatedTask:
    """The planar arm seen by a sensor rotated by ``angle_deg``: a camera bumped after training."""

    def __init__(self, robot, angle_deg: float) -> None:
        a = np.deg2rad(angle_deg)
        self.rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        self.robot = robot

    def __getattr__(self, name: str):
        return getattr(self.robot, name)

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.rot @ self.robot.fk(q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.rot @ self.robot.jacobian(q)


def test_adapting_recovers_what_a_rotated_sensor_takes_from_the_frozen_network() -> None:
    """End to end, fixed seeds (servo seed 300, held out): an 80 deg sensor rotation defeats the frozen network;
    learning from its own motion, the same network reaches most later targets, by STDP on its weights or by
    refitting its coding (coding_rate 0.25, no STDP), which also reaches the first ones.

    Measured over 48 targets (frozen: all 48; adapting: the first 8, then the 40 after them), training seeds 0 / 1 /
    2 (0.19.0): frozen 2/48 each; STDP 3/8 and 39/40, 3/8 and 36/40, 3/8 and 38/40; the coding refit 8/8 and 39/40
    on each. 0.13.0's STDP measured 28/40, 33/40, 36/40, and with OpenBLAS forced to its Prescott kernels (another
    CPU's rounding) 38/40 on seed 0. The thresholds sit several standard errors below the lowest measured rates
    (STDP 0.45 against 0.70 with 40 trials; the refit 0.6 against 1.0 with 8 and 0.7 against 0.975 with 40; frozen
    0.2: 5 SE above 0.04)."""
    cfg = load_config("planar2dof", ["network.layout=conjunctive", "servo.max_steps=600"])
    model = train(cfg).model
    world = RotatedTask(make_robot(cfg["robot"]), 80.0)
    settings = ServoSettings.from_config(cfg)
    pairs = trial_pairs(world, 48, 300)
    refit = ["control.online_learning.coding_rate=0.25", "control.online_learning.iterations_per_period=0"]
    from dataclasses import replace

    refitting = AdaptiveDmsnnController(replace(model, config=load_config(model.config, refit)))
    controllers = [("frozen", DmsnnController(model)), ("adapting", AdaptiveDmsnnController(model))]
    results = {}
    for name, ctrl in [*controllers, ("refit", refitting)]:
        results[name] = [servo_trial(world, ctrl, q0, xd, settings, k).success for k, (q0, xd) in enumerate(pairs)]
    assert np.mean(results["frozen"]) <= 0.2
    assert np.mean(results["adapting"][8:]) >= 0.45
    assert np.mean(results["refit"][:8]) >= 0.6 and np.mean(results["refit"][8:]) >= 0.7
    assert refitting.iterations_learned == 0 and refitting.coding_refits > 0


def test_the_shipped_adaptation_protocol_loads_and_bad_ones_name_the_key() -> None:
    from dmsnn.experiments.adaptation import load_protocol

    p = load_protocol()
    assert p.targets == 40 and p.last == 20 and "none" in [c.name for c in p.cases]
    assert {c.name for c in p.cases} >= {"camera-roll-30", "camera-roll-60", "camera-roll-90", "tool-longer-30pct"}
    base = 'targets = 4\nlast = 2\ndrift_targets = 2\nlayout = "separate"\nur3_sensing = "oracle"\n'
    with pytest.raises(ConfigError, match="a perturbation is a table with wrapper"):
        load_protocol(base + '[[cases]]\nname = "none"\npreset = "planar2dof"\nperturb = ["network.layout=separate"]\n')
    with pytest.raises(ConfigError, match="wrapper 'camera_roll' needs a camera world"):
        load_protocol(
            base + '[[cases]]\nname = "none"\npreset = "planar2dof"\nperturb = [{wrapper="camera_roll", roll_deg=5}]\n'
        )
    with pytest.raises(ConfigError, match="'none'"):
        load_protocol(base + '[[cases]]\nname = "a"\npreset = "planar2dof"\nperturb = []\n')
    with pytest.raises(ConfigError, match="last"):
        load_protocol(base.replace("last = 2", "last = 5"))


def test_adaptation_reproduce_on_the_planar_arm_writes_the_contract(tmp_path) -> None:
    from dmsnn.experiments.adaptation import load_protocol, reproduce

    protocol = load_protocol(
        'targets = 4\nlast = 2\ndrift_targets = 3\nlayout = "separate"\nur3_sensing = "oracle"\n'
        '[[cases]]\nname = "tool"\npreset = "planar2dof"\nperturb = [{ wrapper = "longer_tool", extra_m = 0.09 }]\n'
        '[[cases]]\nname = "none"\npreset = "planar2dof"\nperturb = []\n'
    )
    res = reproduce(
        tmp_path, ["training.iterations=600", "training.checkpoint_every=600"], protocol=protocol, progress=False
    )
    assert [c["name"] for c in res["cases"]] == ["tool", "none"]
    keys = {
        "frozen_success_rate",
        "adapting_success_rate_last20",
        "adapting_median_time_s_last20",
        "pinv_success_rate",
    }
    for c in res["cases"]:
        assert keys <= set(c) and 0.0 <= c["adapting_success_rate_last20"] <= 1.0
        assert len(c["trials"]["adapting"]["success"]) == 4
    assert res["cases"][1]["pinv_success_rate"] == 1.0  # nothing perturbed: the model-based baseline is exact
    assert set(res["drift_planar"]) == {"n_targets", "frozen", "adapting"}
    for name in ("results.json", "report.md", "adaptation.png"):
        assert (tmp_path / name).is_file()


def test_the_control_network_gets_every_learned_change_scaled_by_the_layout() -> None:
    """The conjunctive layout controls with 3x its learned weights and syncs only the changed rows (no per-output
    budget): after learning, the control weights are exactly the scaled learner weights."""
    cfg = load_config(
        "planar2dof", ["network.layout=conjunctive", "training.iterations=300", "training.checkpoint_every=300"]
    )
    model = train(cfg).model
    ctrl = AdaptiveDmsnnController(model)
    q = np.deg2rad([45.0, 75.0])
    ctrl.reset(q)
    _moving(ctrl, q, _turned(90.0), periods=30)
    scale = ctrl.layout.control_weight_scale()
    assert scale == ctrl.presentation.weight_scale == 3.0 and ctrl.iterations_learned == 29
    assert not np.array_equal(ctrl.learner.weights.exc, model.weights.exc)
    np.testing.assert_array_equal(ctrl.sim.weights.exc, scale * ctrl.learner.weights.exc)
    np.testing.assert_array_equal(ctrl.sim.weights.inh, scale * ctrl.learner.weights.inh)


def test_reproduce_adaptation_takes_a_protocol_file_and_names_a_bad_one(tmp_path, capsys) -> None:
    from dmsnn.cli import main
    from dmsnn.experiments.adaptation import read_protocol

    good = tmp_path / "mine.toml"
    good.write_text(
        'targets = 2\nlast = 1\ndrift_targets = 1\nlayout = "conjunctive"\nur3_sensing = "rendered"\n'
        '[[cases]]\nname = "none"\npreset = "planar2dof"\nperturb = []\n'
    )
    assert read_protocol(good).ur3_sensing == "rendered"
    shipped = read_protocol(Path(__file__).parents[1] / "benchmarks" / "protocols" / "adaptation-rendered.toml")
    assert shipped.ur3_sensing == "rendered" and [c.name for c in shipped.cases] == ["camera-roll-90", "none"]
    bad = tmp_path / "bad.toml"
    bad.write_text("targets = [")
    with pytest.raises(ConfigError, match="bad.toml is not valid TOML"):
        read_protocol(bad)
    assert main(["reproduce", "adaptation", "--protocol", str(tmp_path / "no.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no.toml" in capsys.readouterr().err
    assert main(["reproduce", "planar2dof", "--protocol", str(good), "--out", str(tmp_path / "p")]) == 2
    assert "--protocol" in capsys.readouterr().err


def test_reproduce_adaptation_refuses_an_adapting_condition_that_cannot_learn(tmp_path, capsys) -> None:
    """iterations_per_period 0 with no coding refit is a servo setting (buffer, never replay); for the experiment's
    adapting condition it would be a second frozen run: refused before any training, naming the fields and ranges.
    With a coding refit it learns, and is taken."""
    from dmsnn.cli import main
    from dmsnn.experiments.adaptation import check_model_configs, load_protocol, reproduce

    protocol = load_protocol(
        'targets = 2\nlast = 1\ndrift_targets = 1\nlayout = "separate"\nur3_sensing = "oracle"\n'
        '[[cases]]\nname = "none"\npreset = "planar2dof"\nperturb = []\n'
    )
    zero = ["control.online_learning.iterations_per_period=0"]
    message = (
        r"reproduce adaptation \(planar2dof\): control\.online_learning\.iterations_per_period must be an integer "
        r"in \[1, 1000\] .*or control\.online_learning\.coding_rate in \(0, 1\]; got 0 and 0"
    )
    with pytest.raises(ConfigError, match=message):
        reproduce(tmp_path / "out", zero, protocol=protocol, progress=False)
    assert not (tmp_path / "out").exists()
    check_model_configs(protocol, [*zero, "control.online_learning.coding_rate=0.25"], quick=True)  # it learns
    assert main(["reproduce", "adaptation", "--quick", "--set", zero[0], "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ur3-planar" in err and "iterations_per_period" in err
    with pytest.raises(ConfigError, match="layout must be a string naming network.layout, got None"):
        load_protocol('targets = 2\nlast = 1\ndrift_targets = 1\nur3_sensing = "oracle"\n')
