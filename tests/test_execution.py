"""The executor: ordered map with a window, retries, a worker that dies, and tune's steps on it."""

import json
import os
import struct
import time

import pytest
from doubles import fake_scheduler, sweep_at

from dmsnn.config import load_config
from dmsnn.executor import Executor
from dmsnn.tuning.algorithm1 import TuneSettings, tune


@pytest.fixture(scope="module")
def executor():
    with Executor(workers=2) as ex:
        yield ex


def test_map_yields_in_order_and_cancels_what_is_left(executor, monkeypatch):
    assert list(executor.map(abs, [-3, 1, -2])) == [3, 1, 2]
    submitted = []
    submit = executor.submit
    monkeypatch.setattr(executor, "submit", lambda fn, *args: submitted.append(submit(fn, *args)) or submitted[-1])

    def slow(x):
        time.sleep(0.5)
        return -x

    steps = executor.map(slow, range(10), window=2)
    assert [next(steps), next(steps)] == [0, -1]
    steps.close()  # stopped early: only the window was ahead of the consumer, and it is cancelled
    assert len(submitted) == 3 and submitted[-1].cancelled()
    assert executor.n_workers == 2 and "2 worker processes" in executor.describe()


def test_a_task_that_raises_is_retried(executor, tmp_path):
    marker = tmp_path / "raised"

    def flaky(x):
        if not marker.exists():
            marker.touch()
            raise RuntimeError("first attempt")
        return x + 1

    assert executor.submit(flaky, 1).result() == 2 and marker.exists()


def test_a_task_whose_worker_dies_is_rerun(executor, tmp_path):
    marker = tmp_path / "died"

    def dies_once(x):
        if not marker.exists():
            marker.touch()
            os._exit(1)  # the worker process dies mid-task
        return os.getpid(), x

    pid, x = executor.submit(dies_once, 5).result(timeout=120)
    assert x == 5 and marker.exists() and pid != os.getpid()
    executor.client.wait_for_workers(2, timeout=60)  # the nanny restarts the dead one


@pytest.mark.slow
def test_tune_steps_in_parallel_keep_the_sequential_log(executor):
    cfg = load_config("planar2dof", ["training.iterations=200"])
    settings = TuneSettings(b_start=0.05, b_step=0.1, max_steps=3, e_th=0.0, servo_targets=2)
    sequential = tune(cfg, settings, progress=False)  # its own one-worker executor
    parallel = tune(cfg, settings, progress=False, executor=executor)
    assert json.dumps(parallel.log) == json.dumps(sequential.log)  # NaN e_mean where no trial succeeded
    assert [e["step"] for e in parallel.log] == [0, 1, 2]
    assert parallel.best_step == sequential.best_step
    stop_at_first = TuneSettings(b_start=0.05, b_step=0.1, max_steps=3, e_th=10.0, servo_targets=2)
    assert [e["step"] for e in tune(cfg, stop_at_first, progress=False, executor=executor).log] == [0]


def _refused(address: str) -> str:
    """What a plain client (no certificate) gets at ``address``: the exception's name, or "" when it connected."""
    import asyncio

    from distributed.comm import connect

    async def attempt() -> str:
        try:
            comm = await connect(address, timeout=2)
        except Exception as exc:  # noqa: BLE001 -- any refusal will do; a connection is the failure
            return type(exc).__name__
        try:
            await comm.write({"op": "identity"})
            await asyncio.wait_for(comm.read(), 2)
        except Exception as exc:  # noqa: BLE001
            return type(exc).__name__
        finally:
            comm.abort()
        return ""

    return asyncio.run(attempt())


def test_the_embedded_cluster_refuses_a_client_without_its_certificate(executor):
    """Another local process cannot reach the sweep's scheduler or workers, so it cannot run code on them as this
    user: each listener speaks mutual TLS with the cluster's own temporary certificate."""
    from distributed import Client

    assert executor.submit(abs, -4).result() == 4  # the cluster itself is up and its client connected
    scheduler = executor.client.scheduler.address
    workers = list(executor.client.scheduler_info(n_workers=-1)["workers"])
    nannies = [w.address for w in executor._cluster.workers.values()]
    assert scheduler.startswith("tls://127.0.0.1:") and all(a.startswith("tls://") for a in workers + nannies)
    for address in [scheduler, *workers, *nannies]:
        assert _refused(address.replace("tls://", "tcp://", 1)), address  # plain TCP: reset at the handshake
    t0 = time.perf_counter()
    with pytest.raises(Exception):  # noqa: B017 -- plain TCP to a TLS listener: the reset, whatever Dask calls it
        Client(scheduler.replace("tls://", "tcp://", 1), timeout=2)
    assert time.perf_counter() - t0 < 10


@pytest.mark.parametrize(("frame", "error"), [(2**63, "ValueError"), (2**45, "MemoryError")])
def test_a_peer_at_scheduler_that_declares_a_huge_frame_is_refused(tmp_path, capsys, frame, error):
    """A broken or hostile --scheduler that answers the handshake with a 2^63- or 2^45-byte frame: exit 2 and one
    line naming the address, not a MemoryError, exit 1 (Dask allocates the declared size before it reads)."""
    with fake_scheduler(lambda conn: conn.sendall(struct.pack("Q", frame))) as address:
        assert sweep_at(address, tmp_path) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"--scheduler {address}: the peer sent what no Dask scheduler sends ({error}" in err
