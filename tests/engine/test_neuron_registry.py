"""Each backend builds the neuron models from a registry of its own (model classes hold no simulator code), and the
Numba kernels' cache is dropped when a module they inline changes (Numba itself checks only the kernel's file)."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import pytest

from dmsnn.engine.brian2.neurons import BRIAN2_NEURONS, brian2_neuron
from dmsnn.engine.numba.cache import MARK, cached_kernels, drop_stale, fingerprint
from dmsnn.engine.numba.neurons import NUMBA_NEURONS, numba_neuron
from dmsnn.model.neurons import NEURON_MODELS, IzhikevichParams, LifParams, NeuronModel, Parameter


@dataclass(frozen=True)
class Unbuilt(NeuronModel):
    """A model no backend knows."""

    model: ClassVar[str] = "unbuilt"
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    u_meaning: ClassVar[str] = "nothing"
    bifurcation_current = 1.0
    resting_state = (0.0, 0.0)
    spike_threshold = 1.0


def test_every_model_is_found_and_built_by_both_backends():
    assert list(NEURON_MODELS) == ["izhikevich", "lif"]
    assert set(NUMBA_NEURONS) == set(BRIAN2_NEURONS) == set(NEURON_MODELS.values())
    tags = [numba_neuron(m).tag for m in NEURON_MODELS.values()]
    assert len({type(t) for t in tags}) == len(tags)  # a type per model: the kernels compile for each
    assert numba_neuron(IzhikevichParams).numbers(IzhikevichParams(0.1, 0.2, -65.0, 2.0)) == (0.1, 0.2, -65.0, 2.0)
    lif = LifParams(20.0, -65.0, -70.0, -50.0, 1.0)
    assert numba_neuron(LifParams).numbers(lif) == (20.0, -65.0, -70.0, 1.0)  # tau_m, v_rest, v_reset, t_ref


def test_model_classes_hold_no_simulator_code():
    for model in NEURON_MODELS.values():
        names = {n for cls in model.__mro__ for n in vars(cls)}
        assert not {n for n in names if "brian2" in n or "kernel" in n}, model


def test_a_model_a_backend_does_not_build_is_named():
    with pytest.raises(ValueError, match="numba backend has no kernels for neuron model 'unbuilt'"):
        numba_neuron(Unbuilt)
    with pytest.raises(ValueError, match="brian2 backend has no statements for neuron model 'unbuilt'"):
        brian2_neuron(Unbuilt)


def test_importing_the_backend_leaves_its_cache_marked_with_the_sources():
    kernels = cached_kernels()
    assert {k.__name__ for k in kernels} >= {"run_steps", "stdp_update", "train_batch", "copy_weight_lines"}
    for path in {k._cache.cache_path for k in kernels}:
        assert (Path(path) / MARK).read_text() == fingerprint()


KERNEL = """
from numba import njit

@njit(cache=True)
def twice(x):
    return 2 * x
"""
CALL = (
    "import sys; sys.path.insert(0, {d!r}); import kern; "
    "kern.twice(1); print(sum(kern.twice.stats.cache_hits.values()))"
)


def test_a_changed_fingerprint_drops_the_cached_kernels(tmp_path):
    (tmp_path / "kern.py").write_text(KERNEL)

    def hits() -> int:  # a fresh process calls the kernel: 1 if it came from the cache
        out = subprocess.run([sys.executable, "-c", CALL.format(d=str(tmp_path))], capture_output=True, text=True)
        return int(out.stdout.strip())

    assert hits() == 0 and hits() == 1  # compiled and cached, then loaded
    sys.path.insert(0, str(tmp_path))
    try:
        import kern
    finally:
        sys.path.remove(str(tmp_path))
    assert drop_stale([kern.twice], "a") == 1  # no fingerprint yet: dropped, then marked
    assert hits() == 0 and hits() == 1
    assert drop_stale([kern.twice], "a") == 0  # the same sources: kept
    assert hits() == 1
    assert drop_stale([kern.twice], "b") == 1  # changed sources: dropped again
    assert hits() == 0
    assert (Path(kern.twice._cache.cache_path) / MARK).read_text() == "b"
