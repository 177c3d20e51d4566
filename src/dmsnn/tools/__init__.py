"""The speed tools of ``dmsnn bench``: the engine timed per training iteration and control period
(:mod:`~dmsnn.tools.engine_bench`), each servo preset's step on the clock (:mod:`~dmsnn.tools.loop_bench`, ``--loop``)
and Brian2 and NEST on the same network (:mod:`~dmsnn.tools.peer_bench`, ``--peers``). The scripts that measure
the results of docs/ are the repository's ``benchmarks/``."""
