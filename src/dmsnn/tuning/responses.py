"""The Izhikevich (or any) neuron's simulated responses for parameter tuning (paper §II-F, Algorithm 1): spike
trains and traces, the f-I curve, the rheobase, coincidence detection of four presynaptic spikes (Fig. four_pre),
and :func:`describe`, which sets them beside the closed-form phase plane (:mod:`dmsnn.tuning.phase_plane`).

They run on the engine (:func:`dmsnn.engine.make_simulator`, default backend)
(NeMo scheme, default dt = 1 ms with 4 Euler sub-steps for v), so they describe the network's
neurons exactly as trained, discretisation included. Units: v, u in mV, I in model current units, time in ms.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dmsnn.engine import Simulator, make_simulator
from dmsnn.model.coding import PopulationCode
from dmsnn.model.network import Bundle, InhibitionSpec, NetworkSpec, SynapseSpec, TimingSpec
from dmsnn.model.neurons import IzhikevichParams, NeuronModel

from .phase_plane import equilibria, hopf_current

__all__ = [
    "simulate_neuron",
    "firing_rate",
    "fi_curve",
    "rheobase",
    "describe",
    "phase_trajectory",
    "four_pre_response",
    "min_weight_to_fire",
]

DEFAULT_DT_MS = 1.0
DEFAULT_SUBSTEPS = 4
FOUR_PRE_ONSET_MS = 10.0


# ---------------------------------------------------------------- simulation through the engine


def _isolated(params: NeuronModel, n: int, dt_ms: float, substeps: int) -> Simulator:
    """A simulator of ``n`` unconnected neurons (inputs 0..n-1; at least two, and a silent pair of outputs that no
    weight reaches), every neuron at the engine's clock."""
    n_probe = max(n, 2)
    code = PopulationCode(0.0, 1.0, n_probe)
    spec = NetworkSpec(
        (Bundle("probe", "input", (code,), params), Bundle("sink", "output", (PopulationCode(0.0, 1.0, 2),), params)),
        synapses=SynapseSpec(incoming_budget=None),
        inhibition=InhibitionSpec(gain=0.0),
        timing=TimingSpec(dt_ms=float(dt_ms), substeps=int(substeps)),
    )
    return make_simulator(spec)


def _start(params: NeuronModel, n: int, dt_ms: float, substeps: int, v0: float | None, u0: float | None) -> Simulator:
    """The isolated simulator with every neuron at (v0, u0) (default: the I = 0 rest state; when only v0 is given,
    u0 = b v0 for an Izhikevich neuron, on its u-nullcline, else the rest state's u)."""
    sim = _isolated(params, n, dt_ms, substeps)
    rv, ru = params.resting_state
    v = rv if v0 is None else float(v0)
    on_nullcline = params.b * float(v0) if isinstance(params, IzhikevichParams) and v0 is not None else ru
    u = on_nullcline if u0 is None else float(u0)
    sim.set_state(np.full(sim.spec.n_neurons, v), np.full(sim.spec.n_neurons, u))
    return sim


def _drive(sim: Simulator, currents: np.ndarray) -> np.ndarray:
    """External current of every neuron of the isolated simulator: ``currents`` on the probes, 0 elsewhere."""
    ext = np.zeros(sim.spec.n_neurons)
    ext[: len(currents)] = currents
    return ext


def _run_constant(
    params: NeuronModel,
    currents: np.ndarray,
    n_steps: int,
    dt_ms: float,
    substeps: int,
    v0: float | None = None,
    u0: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One engine run: independent neurons under constant currents; (spike steps, neuron idx)."""
    cur = np.atleast_1d(np.asarray(currents, dtype=float)).ravel()
    sim = _start(params, cur.size, dt_ms, substeps, v0, u0)
    raster = sim.run(_drive(sim, cur), int(n_steps))
    keep = raster.neurons < cur.size
    return raster.steps[keep], raster.neurons[keep]


def _run_traced(
    params: NeuronModel,
    ext: np.ndarray,
    dt_ms: float,
    substeps: int,
    v0: float | None,
    u0: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step one neuron through ``ext`` (current per step), one engine run per step.

    Returns spike times (ms, step index * dt), and v, u traces of length len(ext) + 1 (state
    at t = k dt, k = 0..n_steps; v after a spike is the reset value c).
    """
    n_steps = int(ext.shape[0])
    sim = _start(params, 1, dt_ms, substeps, v0, u0)
    vs = np.empty(n_steps + 1)
    us = np.empty(n_steps + 1)
    state = sim.state
    vs[0], us[0] = state.v[0], state.u[0]
    spikes: list[int] = []
    for t in range(n_steps):
        raster = sim.run(_drive(sim, ext[t : t + 1]), 1)
        if np.any(raster.neurons == 0):
            spikes.append(t)
        state = sim.state
        vs[t + 1] = state.v[0]
        us[t + 1] = state.u[0]
    return np.asarray(spikes, dtype=float) * dt_ms, vs, us


def _n_steps(duration_ms: float, dt_ms: float) -> int:
    if duration_ms <= 0 or dt_ms <= 0:
        raise ValueError("duration_ms and dt_ms must be positive")
    return int(round(duration_ms / dt_ms))


def simulate_neuron(
    params: NeuronModel,
    current: float,
    duration_ms: float = 1000.0,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
    v0: float | None = None,
    u0: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate one isolated neuron under a constant current with the engine kernel.

    Parameters
    ----------
    params : neuron parameters.
    current : constant input I (model current units), applied from t = 0.
    duration_ms : simulated time, ms (``round(duration_ms / dt_ms)`` steps).
    dt_ms, substeps : engine step (ms) and number of Euler sub-steps of v per step.
    v0, u0 : initial state (mV); default the rest state at I = 0
        (:attr:`IzhikevichParams.resting_state`); u0 defaults to b v0 when only v0 is given.

    Returns
    -------
    spike_times_ms : ndarray, spike times (ms) = step index * dt (the engine's raster time).
    v, u : ndarrays of length n_steps + 1, state (mV) at t = k dt, k = 0..n_steps.
    """
    n = _n_steps(duration_ms, dt_ms)
    return _run_traced(params, np.full(n, float(current)), dt_ms, substeps, v0, u0)


def fi_curve(
    params: NeuronModel,
    currents: Sequence[float] | np.ndarray,
    duration_ms: float = 2000.0,
    transient_ms: float = 500.0,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
    v0: float | None = None,
    u0: float | None = None,
) -> np.ndarray:
    """Steady firing rate (Hz) for each constant current (all simulated in one kernel call).

    Each neuron starts from (v0, u0) (default the I = 0 rest state); spikes at t >= transient_ms
    are counted over (duration_ms - transient_ms) ms.
    """
    if not 0 <= transient_ms < duration_ms:
        raise ValueError("need 0 <= transient_ms < duration_ms")
    cur = np.atleast_1d(np.asarray(currents, dtype=float)).ravel()
    if cur.size == 0:
        return np.zeros(0)
    n_steps = _n_steps(duration_ms, dt_ms)
    spk_t, spk_i = _run_constant(params, cur, n_steps, dt_ms, substeps, v0, u0)
    late = spk_t * dt_ms >= transient_ms
    counts = np.bincount(spk_i[late], minlength=cur.size)
    return counts / ((n_steps * dt_ms - transient_ms) / 1000.0)


def firing_rate(
    params: NeuronModel,
    current: float,
    duration_ms: float = 2000.0,
    transient_ms: float = 500.0,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
    v0: float | None = None,
    u0: float | None = None,
) -> float:
    """Steady firing rate (Hz) under a constant current: spikes after ``transient_ms`` per second."""
    return float(fi_curve(params, [current], duration_ms, transient_ms, dt_ms, substeps, v0, u0)[0])


def rheobase(
    params: NeuronModel,
    lo: float | None = None,
    hi: float | None = None,
    duration_ms: float = 2000.0,
    tol: float = 1e-3,
    transient_ms: float = 500.0,
    min_spikes: int = 2,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
    v0: float | None = None,
    u0: float | None = None,
) -> float:
    """Lowest constant current (model units) that gives sustained spiking, by bisection.

    "Sustained" means at least ``min_spikes`` spikes at t >= ``transient_ms`` in a run of
    ``duration_ms`` started from (v0, u0) (default: the I = 0 rest state), i.e. not just an
    onset transient. The default bracket is [I* - 20, I* + 20]; an end on the wrong side is
    moved outwards (doubling the step) until the bracket is valid. Bisection stops when the
    bracket is narrower than ``tol`` (absolute, model current units) and returns its upper
    end (the lowest current found to spike).
    """
    n_steps = _n_steps(duration_ms, dt_ms)
    if not 0 <= transient_ms < n_steps * dt_ms:
        raise ValueError("need 0 <= transient_ms < duration_ms")

    def spikes(current: float) -> bool:
        t, _ = _run_constant(params, np.array([current]), n_steps, dt_ms, substeps, v0, u0)
        return int(np.count_nonzero(t * dt_ms >= transient_ms)) >= min_spikes

    i_star = params.bifurcation_current
    lo = i_star - 20.0 if lo is None else float(lo)
    hi = i_star + 20.0 if hi is None else float(hi)
    if not lo < hi:
        raise ValueError(f"rheobase bracket needs lo < hi, got [{lo}, {hi}]")
    step = hi - lo
    for _ in range(40):
        if not spikes(lo):
            break
        lo -= step
        step *= 2.0
    step = hi - lo
    for _ in range(40):
        if spikes(hi):
            break
        hi += step
        step *= 2.0
    assert not spikes(lo) and spikes(hi), f"no valid rheobase bracket found for {params} (last [{lo}, {hi}])"
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if spikes(mid):
            hi = mid
        else:
            lo = mid
    return float(hi)


# ---------------------------------------------------------------- summaries, phase plane


def describe(
    params: IzhikevichParams,
    current: float,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
    agree_rtol: float = 0.01,
) -> dict[str, Any]:
    """JSON-friendly summary of one parameter set at one current (Algorithm 1, lines 3-7).

    Keys: ``params`` ({a, b, c, d}), ``current``, ``I_star`` (saddle-node current),
    ``hopf_current`` (float or None), ``equilibria`` (list of {"v", "u"} in mV),
    ``eigenvalues`` (per equilibrium a list of [re, im] pairs, 1/ms), ``classification``
    (list of str), ``rheobase_simulated`` (:func:`rheobase`, model units), ``firing_rate_hz``
    (:func:`firing_rate` at ``current``) and ``note``: whether the simulated rheobase agrees
    with I* within ``agree_rtol`` (relative to max(|I*|, 1)) and why not.
    """
    i_star = float(params.bifurcation_current)
    i_h = hopf_current(params)
    eqs = equilibria(params, current)
    rheo = rheobase(params, dt_ms=dt_ms, substeps=substeps)
    rate = firing_rate(params, current, dt_ms=dt_ms, substeps=substeps)
    rel = (rheo - i_star) / max(abs(i_star), 1.0)
    scheme = f"Euler discretisation (dt = {dt_ms:g} ms, {substeps} v sub-steps)"
    if abs(rel) <= agree_rtol:
        note = f"Simulated rheobase {rheo:.4g} agrees with I* = {i_star:.4g} ({100 * rel:+.2f} %): " + (
            "there is no Hopf point (b <= a), so spiking starts at the saddle-node; the residual "
            f"comes from {scheme} and the finite observation window."
            if i_h is None
            else f"the Andronov-Hopf current I_H = {i_h:.4g} lies just below I*, and {scheme} "
            "shifts the onset slightly."
        )
    elif i_h is not None:
        note = (
            f"Simulated rheobase {rheo:.4g} differs from I* = {i_star:.4g} ({100 * rel:+.2f} %) because "
            f"b > a: the rest state loses stability at the Andronov-Hopf current I_H = {i_h:.4g} before "
            "the saddle-node I* (a subcritical Hopf can let spiking start even slightly below I_H), so I* "
            f"is only an upper bound of the rheobase; {scheme} shifts it slightly."
        )
    else:
        note = (
            f"Simulated rheobase {rheo:.4g} differs from I* = {i_star:.4g} ({100 * rel:+.2f} %) although "
            f"b <= a (no Hopf point): the onset is shifted by {scheme}, the initial state "
            "and the finite observation window (slow spiking near the saddle-node)."
        )
    return {
        "params": {"a": params.a, "b": params.b, "c": params.c, "d": params.d},
        "current": float(current),
        "I_star": i_star,
        "hopf_current": i_h,
        "equilibria": [{"v": e.v, "u": e.u} for e in eqs],
        "eigenvalues": [[[float(z.real), float(z.imag)] for z in e.eigenvalues] for e in eqs],
        "classification": [e.kind for e in eqs],
        "rheobase_simulated": rheo,
        "firing_rate_hz": rate,
        "note": note,
    }


def phase_trajectory(
    params: IzhikevichParams,
    current: float,
    v0: float | None = None,
    u0: float | None = None,
    duration_ms: float = 200.0,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
) -> dict[str, np.ndarray]:
    """Trajectory (v(t), u(t)) for a phase portrait, from (v0, u0) (default the I = 0 rest state).

    Returns ``t_ms`` (ms), ``v``, ``u`` (mV; state at t = k dt, k = 0..n_steps), and
    ``spike_times_ms``, ``reset`` (bool per sample: True where a spike reset the state in the
    step leading to that sample, so a plot can break the line at resets).
    """
    spikes, v, u = simulate_neuron(params, current, duration_ms, dt_ms, substeps, v0, u0)
    t = np.arange(v.size) * dt_ms
    reset = np.zeros(v.size, dtype=bool)
    reset[np.round(spikes / dt_ms).astype(np.int64) + 1] = True
    return {"t_ms": t, "v": v, "u": u, "spike_times_ms": spikes, "reset": reset}


# ---------------------------------------------------------------- coincidence detection (Fig. four_pre)


def four_pre_response(
    params: IzhikevichParams,
    weight: float,
    n_pre: int = 4,
    spacing_ms: float = 1.0,
    bias: float = 0.0,
    duration_ms: float = 100.0,
    onset_ms: float = FOUR_PRE_ONSET_MS,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
) -> dict[str, Any]:
    """Response of one neuron to ``n_pre`` presynaptic spikes ``spacing_ms`` apart (Fig. four_pre).

    As in the engine's synapse, each presynaptic spike adds ``weight`` (model current units)
    to the input current for one step; the pulse of input k flows during the step starting at
    ``onset_ms + k spacing_ms`` (rounded to the step grid; pulses in the same step add). The
    neuron carries a constant ``bias`` current and starts at its rest state for that bias
    (lowest equilibrium; the I = 0 rest state if there is none).

    Returns ``t_ms``, ``v``, ``u`` (length n_steps + 1), ``spike_times_ms``,
    ``input_times_ms`` (arrival times of the pulses) and ``fired`` (bool).
    """
    if n_pre < 0:
        raise ValueError("n_pre must be >= 0")
    n = _n_steps(duration_ms, dt_ms)
    ext = np.full(n, float(bias))
    inputs = onset_ms + spacing_ms * np.arange(n_pre)
    idx = np.round(inputs / dt_ms).astype(np.int64)
    if n_pre and (idx.min() < 0 or idx.max() >= n):
        raise ValueError("input spikes fall outside the simulated window")
    np.add.at(ext, idx, float(weight))
    eqs = equilibria(params, bias)
    v0, u0 = (eqs[0].v, eqs[0].u) if eqs else params.resting_state
    spikes, v, u = _run_traced(params, ext, dt_ms, substeps, v0, u0)
    return {
        "t_ms": np.arange(n + 1) * dt_ms,
        "v": v,
        "u": u,
        "spike_times_ms": spikes,
        "input_times_ms": idx * dt_ms,
        "fired": bool(spikes.size > 0),
    }


def min_weight_to_fire(
    params: IzhikevichParams,
    n_pre: int = 4,
    spacing_ms: float = 1.0,
    bias: float = 0.0,
    duration_ms: float = 100.0,
    tol: float = 1e-3,
    hi: float = 10.0,
    dt_ms: float = DEFAULT_DT_MS,
    substeps: int = DEFAULT_SUBSTEPS,
) -> float:
    """Smallest pulse weight (model current units) for which ``n_pre`` inputs make the neuron fire.

    Bisection on [0, hi] (``hi`` doubled until it fires) to an absolute ``tol``; returns the
    upper end of the final bracket (a weight that fires). See :func:`four_pre_response`.
    """
    if n_pre < 1:
        raise ValueError("n_pre must be >= 1")

    def fires(w: float) -> bool:
        return four_pre_response(params, w, n_pre, spacing_ms, bias, duration_ms, dt_ms=dt_ms, substeps=substeps)[
            "fired"
        ]

    lo = 0.0
    if fires(lo):
        raise ValueError(f"neuron fires without input at bias {bias}")
    for _ in range(30):
        if fires(hi):
            break
        lo, hi = hi, 2.0 * hi
    else:
        raise ValueError("no weight up to 2^30 * hi makes the neuron fire")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if fires(mid):
            hi = mid
        else:
            lo = mid
    return float(hi)
