"""Input layouts: the separate (paper) layout unchanged, the conjunctive layout's codes, sizes, limits and learning."""

import json

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control.controllers import DmsnnController
from dmsnn.errors import ConfigError
from dmsnn.model import Bundle, DirectionCode, IzhikevichParams, PopulationCode
from dmsnn.model.layouts import ConjunctiveLayout, SeparateLayout, Task, make_layout
from dmsnn.modelio import load_model, save_model
from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.training.datasets import Samples
from dmsnn.training.presentation_fit import conditioned
from dmsnn.training.trainer import prepare
from dmsnn.worlds import servo_report

FAST = IzhikevichParams(0.1, 0.2, -65.0, 2.0)


# ---------------------------------------------------------------- direction code


@pytest.mark.parametrize("dim,size", [(1, 2), (2, 16), (3, 64)])
def test_direction_code_centres_are_unit_and_peak_at_one(dim, size):
    code = DirectionCode(dim, size)
    c = code.centers
    assert c.shape == (size, dim)
    np.testing.assert_allclose(np.linalg.norm(c, axis=1), 1.0)
    act = code.encode(2.5 * c)  # the speed is not coded
    np.testing.assert_allclose(np.diag(act), 1.0)
    assert np.all(act <= 1.0 + 1e-12)


def test_direction_code_is_gaussian_in_angle():
    code = DirectionCode(2, 16, 0.75)
    for delta in (0.05, 0.2, 0.4):
        a = code.encode(np.array([np.cos(delta), np.sin(delta)]))[0]  # centre 0 is at angle 0
        assert a == pytest.approx(np.exp((np.cos(delta) - 1) / code.sigma**2), rel=1e-12)
        assert a == pytest.approx(np.exp(-(delta**2) / (2 * code.sigma**2)), rel=0.02)


def test_fibonacci_sphere_covers_evenly():
    code = DirectionCode(3, 200)
    dots = code.centers @ code.centers.T
    np.fill_diagonal(dots, -1.0)
    nearest = np.arccos(np.clip(dots.max(axis=1), -1, 1))
    assert nearest.max() < 1.6 * nearest.min()  # no clumps, no holes
    np.testing.assert_allclose(code.centers.mean(axis=0), 0.0, atol=0.01)


@pytest.mark.parametrize("dim,size", [(4, 16), (2, 2), (1, 3)])
def test_direction_code_rejects_bad_shapes(dim, size):
    with pytest.raises(ValueError, match="direction code"):
        DirectionCode(dim, size)


def test_product_bundle_with_direction_reads_its_columns():
    b = Bundle("t_dir", "input", (PopulationCode(0.0, 1.0, 5), DirectionCode(2, 8)), FAST)
    assert b.size == 40 and b.n_values == 3
    act = b.encode([0.25, 0.0, 3.0])  # theta 0.25, direction +y
    expected = np.outer(
        PopulationCode(0.0, 1.0, 5).encode(0.25), DirectionCode(2, 8).encode(np.array([0.0, 1.0]))
    ).ravel()
    np.testing.assert_allclose(act, expected)
    assert np.argmax(act) == 1 * 8 + 2  # grid index 1 (0.25), direction index 2 (90 deg)


# ---------------------------------------------------------------- conjunctive layout sizes and groups


def conj(n_joints, task_dim, **kw):
    return ConjunctiveLayout(Task.differential_map(n_joints, task_dim), 36, 1.5, **kw)


def test_full_grid_and_subset_groups():
    full = conj(2, 2)
    assert full.groups() == [(0, 1)]
    ranges = {"theta1": (0, 1), "theta2": (0, 1), "thetadot1": (-1, 1), "thetadot2": (-1, 1)}
    bundles = full.input_bundles(ranges, FAST)
    assert [b.name for b in bundles] == ["theta1_theta2_dir"] and bundles[0].size == 8 * 8 * 16
    pairs = conj(4, 3, joints_per_neuron=1, directions=32)
    assert len(pairs.groups()) == 4
    settings = {"joints_per_neuron": 1, "grid": 8, "directions": 32, "posture_code": "auto", "max_input_neurons": 20000}
    assert ConjunctiveLayout.n_input_neurons(settings, pairs.task) == 4 * 8 * 32
    vals = pairs.input_values(np.zeros((5, 4)), np.ones((5, 3)))
    assert set(vals) == {f"theta{k}_dir" for k in range(1, 5)} and vals["theta3_dir"].shape == (5, 4)


def test_layout_sizes_built_match_the_estimate():
    for overrides in (
        [],
        ["network.layout=conjunctive"],
        ["network.layout=conjunctive", "network.conjunctive.joints_per_neuron=1"],
    ):
        cfg = load_config("planar3link", overrides)
        layout = make_layout(cfg["network"], Task.differential_map(3, 2))
        settings = {"neurons_per_bundle": 36} if layout.name == "separate" else cfg["network"]["conjunctive"]
        ranges = {n: (0.0, 1.0) for n in layout.task.scalars + layout.task.velocity_names + layout.task.outputs}
        assert sum(b.size for b in layout.input_bundles(ranges, FAST)) == type(layout).n_input_neurons(
            settings, layout.task
        )


def test_unknown_layout_and_oversized_layout_are_refused_before_allocation():
    with pytest.raises(
        ConfigError, match=r"network.layout must be one of \['auto', 'separate', 'conjunctive'\], got 'grid'"
    ):
        load_config("planar2dof", ["network.layout=grid"])
    with pytest.raises(ConfigError, match=r"network.conjunctive: .* 268435456 input neurons .* GiB"):
        load_config(
            "planar2dof",
            [
                "network.layout=conjunctive",
                "network.conjunctive.posture_code=grid",
                "network.conjunctive.grid=256",
                "network.conjunctive.directions=4096",
            ],
        )
    # the same grid with the posture code left to "auto" spends the budget on centres instead
    cfg = load_config(
        "planar2dof",
        ["network.layout=conjunctive", "network.conjunctive.grid=256", "network.conjunctive.directions=4096"],
    )
    assert make_layout(cfg["network"], Task.differential_map(2, 2)).posture == ("centres", 19500 // 4096)
    with pytest.raises(ConfigError, match="joints_per_neuron must be in \\[0, 2\\]"):
        load_config("planar2dof", ["network.layout=conjunctive", "network.conjunctive.joints_per_neuron=3"])


def test_speed_normalisation_keeps_the_map_and_drops_slow_samples():
    layout = conj(2, 2)
    rng = np.random.default_rng(0)
    speed = rng.uniform(0.5, 1.5, 200)
    speed[:10] = 0.01  # near standstill: mostly noise
    u = rng.normal(size=(200, 2))
    xdot = u / np.linalg.norm(u, axis=1, keepdims=True) * speed[:, None]
    A = np.array([[1.0, 2.0], [-0.5, 3.0]])
    s = Samples(rng.uniform(0, 1, (200, 2)), xdot, xdot @ A.T)
    out = conditioned(layout, s, 200)
    assert len(out) == 200
    np.testing.assert_allclose(np.linalg.norm(out.xdot, axis=1), np.median(speed), rtol=1e-12)
    np.testing.assert_allclose(out.thetadot, out.xdot @ A.T, rtol=1e-10)  # still samples of the same linear map
    assert not np.any(np.isin(out.theta[:, 0], s.theta[:10, 0]))  # the slow ones are gone


def test_separate_layout_needs_no_conditioning():
    s = Samples(np.zeros((3, 2)), np.ones((3, 2)), np.ones((3, 2)))
    assert conditioned(SeparateLayout(Task.differential_map(2, 2), 36, 1.5, 36, 1.5), s, 3) is s


# ---------------------------------------------------------------- end to end


def test_separate_layout_training_is_deterministic():
    """The same config trains to the same bits twice in one process (bit identity holds on one machine and one set
    of versions; across CPUs NumPy's SIMD kernels round differently, so no hash is pinned)."""
    cfg = load_config("planar2dof", ["training.iterations=400", "training.checkpoint_every=400"])
    a, b = train(load_settings(cfg)).model.weights, train(load_settings(cfg)).model.weights
    assert np.array_equal(a.exc, b.exc) and np.array_equal(a.inh, b.inh)
    assert a.exc.any()  # it learned something


@pytest.mark.slow
def test_separate_layout_servoes_as_measured_on_any_cpu():
    """planar2dof (seed 0, 3000 iterations), the paper's layout, within bands that hold across CPUs and seeds.

    Measured (success, e_mean mm, direction error deg), 0.5.1 (joints not held to their ranges; holding them gives
    49.84 mm and 27.1 deg on the Intel machine): seed 0 gave 100%, 50.26, 27.50 (Intel AVX-512), 50.45,
    27.64 and 50.78, 27.67 (OpenBLAS forced to Prescott / Haswell kernels), 51.09 mm (AMD EPYC); seeds 3-6 gave
    35.4-48.2 mm and 24.3-28.7 deg. The bands (30-65 mm, 22-33 deg) hold the seeds' spread with room: a CPU changes
    rounding, and rounding in a spiking network acts like another seed. The linear map's 53 mm / 20 deg is the
    ceiling this layout reaches (docs/layouts.md)."""
    model = train(load_settings("planar2dof")).model
    s = servo_report(model).summary()
    assert s["success_rate"] == 1.0
    assert 30.0 <= s["e_mean_mm"] <= 65.0
    assert 22.0 <= s["direction_error_deg"] <= 33.0


@pytest.fixture(scope="module")
def conjunctive_model():
    return train(load_settings("planar2dof", ["network.layout=conjunctive"])).model


def test_conjunctive_layout_learns_a_theta_dependent_map(conjunctive_model):
    """On held-out targets (servo seed 300) the conjunctive network beats the best theta-independent linear map."""
    servo = {"targets": 6, "repeats": 1, "seed": 300}
    net = servo_report(conjunctive_model, "dmsnn", servo).summary()
    lin = servo_report(conjunctive_model, "linear", servo).summary()
    assert conjunctive_model.spec.n_neurons == 10 * 10 * 19 + 72  # the planar2dof preset's grid
    assert net["success_rate"] == 1.0
    assert net["direction_error_deg"] < 10.0 and net["direction_error_deg"] < 0.5 * lin["direction_error_deg"]
    assert net["e_mean_mm"] < 0.5 * lin["e_mean_mm"]


def test_conjunctive_weights_respect_bounds_and_outgoing_cap(conjunctive_model):
    spec, w = conjunctive_model.spec, conjunctive_model.weights
    assert spec.synapses.incoming_budget is None and spec.synapses.outgoing_budget == 24.0 and spec.stdp.s == 0.02
    assert (
        w.exc.min() >= 0 and w.exc.max() <= spec.synapses.c_e and w.inh.max() <= 0 and w.inh.min() >= spec.synapses.c_i
    )
    rows = np.abs(w.exc).sum(axis=1) + np.abs(w.inh).sum(axis=1)
    assert rows.max() <= 24.0 + 1e-9 and np.mean(rows > 23.9) > 0.1  # the cap binds for a good share of the inputs


def test_conjunctive_model_round_trips_and_old_files_load_as_separate(conjunctive_model, tmp_path):
    path = save_model(conjunctive_model, tmp_path / "c.npz")
    back = load_model(path)
    assert back.layout.name == "conjunctive" and back.spec.n_neurons == conjunctive_model.spec.n_neurons
    q, v = np.deg2rad([40.0, 80.0]), np.array([0.05, -0.02])
    a, b = DmsnnController(conjunctive_model), DmsnnController(back)
    a.reset(q), b.reset(q)
    np.testing.assert_array_equal(a.command(q, v), b.command(q, v))
    # a file written before layouts existed has no network.layout: it is the paper's layout
    sep = train(load_settings("planar2dof", ["training.iterations=50"])).model
    path = save_model(sep, tmp_path / "s.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(bytes(arrays["header"]).decode())
    for key in ("layout", "conjunctive"):
        del header["config"]["network"][key]
    del header["config"]["network"]["synapses"]["outgoing_budget"]
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", **arrays)
    old = load_model(tmp_path / "old.npz")
    assert old.layout.name == "separate" and old.spec.n_neurons == 216


def test_conjunctive_controller_settles_on_its_first_command(conjunctive_model):
    ctrl = DmsnnController(conjunctive_model)
    q = np.deg2rad([30.0, 70.0])
    ctrl.reset(q)
    ctrl.command(q, np.array([0.1, 0.0]))
    assert len(ctrl._window) == ctrl.readout_periods  # the 100 ms settle filled the window


def test_prepare_builds_the_configured_layout(conjunctive_model):
    assert (
        prepare(
            conjunctive_model.settings,
            conjunctive_model.robot.joint_ranges_rad,
            Samples(np.zeros((4, 2)), np.eye(2)[[0, 1, 0, 1]], np.ones((4, 2))),
        ).layout.name
        == "conjunctive"
    )


def layout_and_unit_spec(preset: str, overrides: list[str], n_joints: int, task_dim: int):
    """A preset's layout and its network on unit ranges (every variable over [-1, 1])."""
    from dmsnn.model.from_config import build_spec, differential_map_layout

    cfg = load_config(preset, overrides)
    layout = differential_map_layout(cfg, n_joints, task_dim)
    names = layout.task.scalars + layout.task.velocity_names + layout.task.outputs
    return layout, build_spec(cfg, {k: [-1.0, 1.0] for k in names}, n_joints, task_dim)


@pytest.mark.parametrize(
    ("preset", "overrides", "n_joints", "task_dim"),
    [
        ("planar2dof", ["network.layout=conjunctive"], 2, 2),
        ("ur3-spatial", ["network.layout=conjunctive"], 4, 3),
        ("planar2dof", ["network.layout=conjunctive", "network.conjunctive.joints_per_neuron=2"], 2, 2),
        ("ur5e-kinematic", [], 6, 3),
    ],
)
def test_the_conjunctive_control_encoder_gives_the_training_currents_bit_for_bit(preset, overrides, n_joints, task_dim):
    """The product encoder (each shared code once, products and floor over the layer) gives exactly what
    ``spec.input_currents`` gives for the same sample: grid and centres posture codes, 2 and 3 codes a bundle."""
    layout, spec = layout_and_unit_spec(preset, overrides, n_joints, task_dim)
    encode = layout.encoder(spec)
    rng = np.random.default_rng(5)
    for _ in range(20):  # values beyond the ranges too (clipped alike), and a zero velocity
        theta, xdot = rng.uniform(-1.3, 1.3, n_joints), rng.uniform(-1, 1, task_dim) * rng.integers(0, 2)
        expected = spec.input_currents(layout.input_values(theta[None, :], xdot[None, :]))[0]
        got = encode(theta, xdot)
        assert got.shape == (spec.n_inputs,) and np.array_equal(got, expected)
    assert np.count_nonzero(got) < spec.n_inputs  # the floor zeroes most of a conjunctive layer


@pytest.mark.parametrize(
    "preset, overrides, n_joints, task_dim",
    [
        ("planar2dof", [], 2, 2),
        ("ur3-spatial", [], 4, 3),
        ("planar2dof", ["network.layout=conjunctive"], 2, 2),
        ("ur5e-kinematic", [], 6, 3),
    ],
)
def test_the_training_and_teacher_encoders_give_the_batch_currents_bit_for_bit(preset, overrides, n_joints, task_dim):
    """Online learning encodes its samples one at a time (``Layout.training_encoder``, ``teacher_encoder``): on
    both layouts, exactly the currents ``spec.input_currents`` and ``spec.teacher_currents`` give one sample."""
    layout, spec = layout_and_unit_spec(preset, overrides, n_joints, task_dim)
    inputs, teacher = layout.training_encoder(spec), layout.teacher_encoder(spec)
    rng = np.random.default_rng(6)
    for _ in range(20):
        theta, xdot, thetadot = (
            rng.uniform(-1.3, 1.3, n_joints),
            rng.uniform(-1, 1, task_dim),
            rng.uniform(-1.3, 1.3, n_joints),
        )
        values = layout.values(theta[None, :], xdot[None, :], thetadot[None, :])
        assert np.array_equal(inputs(theta, xdot), spec.input_currents(values)[0])
        assert np.array_equal(teacher(thetadot, None), spec.teacher_currents(values)[0])
