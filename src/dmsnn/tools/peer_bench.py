"""Peer simulators timed on the same network as ``dmsnn bench``: Brian2 and NEST (``dmsnn bench --peers``).

* **Brian2** (cython target, warm cache): the reference backend itself
  (:mod:`dmsnn.engine.brian2_backend`), so the network is exactly the engine's, STDP step
  included (written in NumPy: Brian2's synapse code cannot express the rule). Two stepping
  styles: one ``Network.run`` per 80 ms iteration, and one ``Network.run`` for all iterations
  with a ``network_operation`` between them.
* **NEST** (``nest-simulator``): its ``izhikevich`` neuron and its closest built-in plasticity,
  ``stdp_nn_symm_synapse`` (symmetric nearest-neighbour pairing with exponential windows), one
  excitatory and one inhibitory synapse per pair, static lateral synapses, 1 ms delays, the
  currents as ``I_e``. This is an approximation of the network (NEST's neuron integrates
  v in one step or two half steps, spikes jump the membrane potential instead of a one-step
  current pulse, the window is not the paper's): same size and connectivity, not the same
  dynamics. It is timed with one ``Simulate`` per iteration.

Each returns wall ms per 80 ms iteration, or raises :class:`PeerUnavailable` when the
simulator is not installed. :func:`peer_ms` runs each peer in a fresh process of its own, so that
what a peer leaves behind (threads, imported libraries) slows neither the next peer nor dmsnn's
own timing, which ``dmsnn bench`` takes in its own process, where no peer has run.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from importlib.util import find_spec

import numpy as np

from ..engine import Weights, make_simulator
from ..errors import DmsnnError
from ..model.network import NetworkSpec

PEERS = ("brian2 run per iteration", "brian2 network_operation", "nest")


class PeerUnavailable(DmsnnError):
    """A peer simulator that is not installed here."""


def _require(package: str, extra: str) -> None:
    if find_spec(package) is None:
        raise PeerUnavailable(f'{package} is not installed: pip install -e ".[{extra}]"')


def brian2_ms(spec: NetworkSpec, ext: np.ndarray, style: str, warmup: int = 2) -> float:
    """Brian2 (cython) ms per iteration over the rows of ``ext`` after ``warmup`` untimed ones; ``style`` is
    ``"run"`` (one Network.run per iteration) or ``"network_operation"`` (one Network.run in all)."""
    _require("brian2", "reference")
    if style not in ("run", "network_operation"):
        raise ValueError(f"style must be 'run' or 'network_operation', got {style!r}")
    sim = make_simulator(spec, backend="brian2", target="cython")
    sim.compile()
    steps = spec.timing.steps_per_iteration
    sim.train(ext[:warmup], steps)
    t0 = time.perf_counter()
    if style == "run":
        for row in ext[warmup:]:
            sim.run(row, steps, learn=True)
    else:
        sim.train(ext[warmup:], steps)
    return 1e3 * (time.perf_counter() - t0) / (len(ext) - warmup)


def nest_ms(spec: NetworkSpec, ext: np.ndarray, warmup: int = 2) -> float:
    """NEST ms per iteration (one ``Simulate`` each, one thread) of the approximate network (module docstring)."""
    if {spec.population_model(role) for role in ("input", "output")} != {"izhikevich"}:
        raise ValueError("the NEST peer runs NEST's izhikevich neuron; this network has other neuron models")
    _require("nest", "peers")
    os.environ.setdefault("PYNEST_QUIET", "1")
    import nest

    nest.verbosity = nest.VerbosityLevel.ERROR
    nest.ResetKernel()
    nest.resolution = spec.timing.dt_ms
    nest.local_num_threads = 1
    params = spec.neuron_params()
    neurons = nest.Create("izhikevich", spec.n_neurons)
    neurons.set({"a": params[:, 0], "b": params[:, 1], "c": params[:, 2], "d": params[:, 3]})
    pre, post = neurons[: spec.n_inputs], neurons[spec.n_inputs :]
    syn, w0 = spec.synapses, Weights.initial(spec)
    delay = spec.timing.dt_ms
    # NEST's STDP keeps a weight's sign, so a zero initial weight (the default) starts at +-1e-3 instead
    for weight, w_max in ((max(float(w0.exc.flat[0]), 1e-3), syn.c_e), (min(float(w0.inh.flat[0]), -1e-3), syn.c_i)):
        rule = {"synapse_model": "stdp_nn_symm_synapse", "weight": weight, "Wmax": w_max, "delay": delay}
        nest.Connect(pre, post, "all_to_all", rule)
    lateral = spec.lateral_matrix()
    src, dst = np.nonzero(lateral)
    if src.size:
        ids = np.asarray(post.tolist())
        weights = lateral[src, dst]
        static = {"synapse_model": "static_synapse", "weight": weights, "delay": np.full(weights.shape, delay)}
        nest.Connect(ids[src], ids[dst], "one_to_one", static)
    iteration_ms = spec.timing.iteration_ms
    for row in ext[:warmup]:
        neurons.I_e = row
        nest.Simulate(iteration_ms)
    t0 = time.perf_counter()
    for row in ext[warmup:]:
        neurons.I_e = row
        nest.Simulate(iteration_ms)
    return 1e3 * (time.perf_counter() - t0) / (len(ext) - warmup)


def peer_ms(spec: NetworkSpec, ext: np.ndarray) -> dict[str, float | str]:
    """Every peer's ms per iteration on ``spec`` under the rows of ``ext``, each timed in a fresh process; a peer
    not installed gets its reason."""
    runs = {PEERS[0]: (brian2_ms, "run"), PEERS[1]: (brian2_ms, "network_operation"), PEERS[2]: (nest_ms,)}
    out: dict[str, float | str] = {}
    context = multiprocessing.get_context("spawn")  # a fresh interpreter: nothing of the parent's or a peer's
    for name, (run, *args) in runs.items():
        with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
            try:
                out[name] = pool.submit(run, spec, ext, *args).result()
            except PeerUnavailable as exc:
                out[name] = str(exc)
    return out
