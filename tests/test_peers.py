"""``dmsnn bench --peers``: Brian2 and NEST timed on the bench's networks, in the same run."""

from __future__ import annotations

import json
from importlib.util import find_spec

import numpy as np
import pytest
from networks import tiny_spec

from dmsnn.cli import main
from dmsnn.tools.peer_bench import PEERS, PeerUnavailable, nest_ms


@pytest.mark.brian2
@pytest.mark.slow
def test_bench_peers_json_has_every_peer_and_the_ratios(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--iterations", "20", "--peers", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for size in ("2dof", "4dof"):
        r = data[size]
        assert set(r["peers"]) == set(PEERS)
        timed = {k: v for k, v in r["peers"].items() if isinstance(v, float)}
        assert {"brian2 run per iteration", "brian2 network_operation"} <= set(timed)
        if find_spec("nest") is None:
            assert r["peers"]["nest"].startswith("nest is not installed")
        assert all(v > 0 for v in timed.values())
        assert r["best_peer"] == min(timed, key=timed.get)
        assert r["speedup_vs_best_peer"] == pytest.approx(timed[r["best_peer"]] / r["ms_per_iteration"])
    assert "peers" not in data["2dof-conjunctive"]
    assert "fastest peer" in capsys.readouterr().out


def test_nest_peer_is_reported_missing_or_runs():
    """NEST is optional (the peers extra): without it the peer says how to install it; with it, a tiny run times."""
    spec = tiny_spec()
    ext = np.full((4, spec.n_neurons), 10.0)
    if find_spec("nest") is None:
        with pytest.raises(PeerUnavailable, match=r'pip install -e "\.\[peers\]"'):
            nest_ms(spec, ext)
    else:
        assert nest_ms(spec, ext) > 0
