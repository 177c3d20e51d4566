"""The default backend: compiled Numba kernels on arrays built from the spec, in modules of one job each.

- :mod:`.backend`: :class:`~.backend.NumbaSimulator` and the kernels' view of a spec (:func:`~.backend.topology`);
- :mod:`.integrate`: the steps of a run (the settled path and the dense loop), threshold, reset and rest snap;
- :mod:`.neurons`: each neuron model's v and u loops, registered by model class;
- :mod:`.propagate`: the one-step current pulses of a step's spikes;
- :mod:`.stdp`: STDP from an iteration's raster, and a training batch (run, then learn);
- :mod:`.budget`: the per-output and per-input caps on the weights;
- :mod:`.weights`: the plastic weights as the kernels keep them, and copies of weight lines;
- :mod:`.parts`: cutting a stage into parts, one per thread.

Parts and threads: the settled path runs the input layer, then the output layer, and both it and the STDP update
can split their work into ``threads`` parts (:func:`.integrate.run_steps`, :func:`.stdp.stdp_update`), each run by
a thread of Numba's pool from a ``parallel=True`` wrapper (``_run_*``). A part owns whole neurons, columns or
presynaptic inputs and does their operations in the order one loop would, so the results are the same bits
whatever the count. ``threads=None`` runs each stage directly, as one part: the compiler then drops the branches
that start threads (it prunes tests of an argument against None), so the parallel wrappers, slow to compile,
are compiled only for a simulator that uses them.

The kernels are compiled with ``cache=True``; Numba compiles the helpers of the other modules into each cached
kernel, inlined (the neuron models' loops too: :mod:`.neurons`). Numba's cache checks only the file of the kernel
it compiled, though: a cached kernel does not see a change to a helper in another module of this package.
:mod:`.cache` keeps a fingerprint of the package's sources beside the cache and drops every cached kernel when it
changes.
"""

from .cache import cached_kernels, drop_stale, fingerprint

drop_stale(cached_kernels(), fingerprint())
