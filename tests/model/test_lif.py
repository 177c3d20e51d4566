"""The leaky integrate-and-fire neuron: its closed forms, its kernel against an independent Euler loop, its
validation, and spike-for-spike agreement of the two backends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.model.neurons import LifParams, neuron_from_table
from dmsnn.tuning.phase_plane import izhikevich_neuron
from dmsnn.tuning.responses import _run_constant, fi_curve, rheobase
from dmsnn.tuning.rules import current_for_rate

LIF = LifParams(tau_m=10.0, v_rest=-65.0, v_reset=-70.0, v_th=-50.0, t_ref=2.0)
LIF_TABLE = '{model="lif", tau_m=10.0, v_rest=-65.0, v_reset=-70.0, v_th=-50.0, t_ref=2.0}'


def euler_spikes(p: LifParams, current: float, n_steps: int, dt: float = 1.0, substeps: int = 4) -> list[int]:
    """The documented scheme written out in plain Python: sub-steps of v (held while refractory or at threshold),
    the refractory clock, then threshold and reset."""
    h = dt / substeps
    v, u, out = p.v_rest, 0.0, []
    for t in range(n_steps):
        for _ in range(substeps):
            if v < p.v_th and u <= 0.0:
                v = v + h * ((p.v_rest - v) / p.tau_m + current)
        u = max(u - dt, 0.0)
        if v >= p.v_th:
            out.append(t)
            v, u = p.v_reset, u + p.t_ref
    return out


def test_closed_forms() -> None:
    assert LIF.bifurcation_current == 1.5
    assert LIF.resting_state == (-65.0, 0.0)
    assert LIF.firing_rate_hz(1.5) == 0.0
    i = 3.0  # v_inf = -35 mV: period = t_ref + tau ln((v_inf - v_reset) / (v_inf - v_th))
    assert LIF.firing_rate_hz(i) == pytest.approx(1000.0 / (2.0 + 10.0 * math.log(35.0 / 15.0)))


@pytest.mark.parametrize("current", [1.4, 1.55, 2.0, 4.0, 20.0])
def test_kernel_matches_plain_euler(current: float) -> None:
    """Spike steps through the engine equal the plain loop's, step for step."""
    t, _ = _run_constant(LIF, np.array([current]), 600, 1.0, 4)
    assert list(t) == euler_spikes(LIF, current, 600)
    assert fi_curve(LIF, [current], duration_ms=600.0, transient_ms=0.0)[0] == pytest.approx(len(t) / 0.6)


def test_simulated_rate_near_closed_form_and_rheobase() -> None:
    """The engine's rate approaches the continuous-time closed form (Euler sub-steps of 0.25 ms and spikes on
    whole 1 ms steps make it differ), and the simulated rheobase is the closed-form I* = (v_th - v_rest) / tau_m."""
    currents = np.array([2.0, 3.0, 6.0])
    sim = fi_curve(LIF, currents, duration_ms=3000.0, transient_ms=100.0)
    exact = np.array([LIF.firing_rate_hz(i) for i in currents])
    np.testing.assert_allclose(sim, exact, rtol=0.15)
    assert rheobase(LIF, tol=1e-3, duration_ms=3000.0) == pytest.approx(LIF.bifurcation_current, abs=0.05)
    assert current_for_rate(LIF, 50.0) > LIF.bifurcation_current


def test_refractory_caps_rate() -> None:
    """Under a huge current a neuron spikes, is held t_ref ms, and spikes at the first step it integrates."""
    t, _ = _run_constant(LIF, np.array([1e3]), 30, 1.0, 4)
    assert len(t) == 10 and np.all(np.diff(t) == 3)  # 2 ms held, then one step to threshold


def test_config_validation() -> None:
    cfg = load_config("planar2dof", [f"network.output_neuron={LIF_TABLE}"])
    assert neuron_from_table(cfg["network"]["output_neuron"]) == LIF
    with pytest.raises(ConfigError, match=r"network.input_neuron \(lif\) must have exactly the keys tau_m"):
        load_config("planar2dof", ["network.input_neuron.model=lif"])
    with pytest.raises(ConfigError, match=r"network.input_neuron.tau_m must be a number in \[1.0, 1000.0\]"):
        load_config("planar2dof", [f"network.input_neuron={LIF_TABLE.replace('tau_m=10.0', 'tau_m=0.5')}"])
    with pytest.raises(ConfigError, match="v_th .* must be above v_rest"):
        load_config("planar2dof", [f"network.input_neuron={LIF_TABLE.replace('v_th=-50.0', 'v_th=-66.0')}"])
    with pytest.raises(ConfigError, match="model must be one of"):
        load_config("planar2dof", ['network.input_neuron={model="hh", a=1}'])
    with pytest.raises(ConfigError, match="written for the izhikevich neuron"):
        izhikevich_neuron(cfg["network"]["output_neuron"], "network.output_neuron")


def test_tune_refuses_lif_before_any_work(tmp_path, capsys) -> None:
    from dmsnn.cli import main

    assert main(["tune", "planar2dof-lif", "--out", str(tmp_path / "t")]) == 2
    assert "written for the izhikevich neuron" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
