"""dmsnn sweep: grid parsing, a 4-point sweep on a 2-worker LocalCluster and on a running cluster, failures, resume."""

import csv
import json
import subprocess
import sys
import time

import pytest

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.experiments import sweep

TINY = ["--set", "training.iterations=300", "--set", "servo.targets=2", "--set", "servo.repeats=1"]
GRID = ["--grid", "network.output_neuron.b=0.1,0.15", "--grid", "network.neurons_per_bundle=20,36"]
METRICS = ("success_rate", "n_trials", "e_mean_mm", "xi", "direction_error_deg", "final_error_mm", "n_neurons")


def rows_of(out):
    with (out / "results.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def by_run(rows):
    return {(r["network.output_neuron.b"], r["network.neurons_per_bundle"], r["seed"]): r for r in rows}


def test_grid_values_are_read_like_set_values():
    assert sweep.split_values("0.1, 0.2") == ["0.1", "0.2"]
    assert sweep.split_values("[0.0, 90.0],[10.0, 80.0]") == ["[0.0, 90.0]", "[10.0, 80.0]"]
    assert sweep.split_values('"a,b",c') == ['"a,b"', "c"]
    grid = sweep.parse_grid(
        ["network.output_neuron.b=0.1,0.15", "network.layout=separate,conjunctive", "robot.link_lengths_m=[0.3, 0.3]"]
    )
    assert grid == {
        "network.output_neuron.b": [0.1, 0.15],
        "network.layout": ["separate", "conjunctive"],
        "robot.link_lengths_m": [[0.3, 0.3]],
    }
    for bad, message in (
        (["b=0.1"], "must look like section.key=V1,V2"),
        (["network.layout="], "must look like"),
        (["training.seed=1,2"], "seeds of a sweep are --seeds"),
        (["network.layout=separate", "network.layout=conjunctive"], "given twice"),
        (["network.output_neuron.b=0.1,,0.2"], "empty value"),
        (["network.output_neuron.b=0.1,0.10"], "repeats a value"),
    ):
        with pytest.raises(ConfigError, match=message):
            sweep.parse_grid(bad)
    assert sweep.parse_seeds("3,1") == [3, 1]
    with pytest.raises(ConfigError, match="repeats a seed"):
        sweep.parse_seeds("1,1")
    with pytest.raises(ConfigError, match=r"--seeds must be an integer in \[0, 4294967295\]"):
        sweep.parse_seeds("-1")


def test_bad_grid_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "s"
    for grid, message in (
        ("network.output_neuron.b=0.1,5", "--grid network.output_neuron.b=5: network.output_neuron.b must be a number"),
        ("network.bogus=1", "--grid network.bogus=1: unknown key network.bogus"),
        ("network.layout=separate,grid", "network.layout must be one of ['auto', 'separate', 'conjunctive'], got"),
    ):
        assert main(["sweep", "planar2dof", "--grid", grid, "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
    assert main(["sweep", "planar2dof", "--grid", "network.layout=separate", "--seeds", "0,x", "--out", str(out)]) == 2
    assert "--seeds must be comma-separated integers" in capsys.readouterr().err
    assert main(["sweep", "planar2dof", "--grid", "network.layout=separate", "--workers", "0", "--out", str(out)]) == 2
    assert "--workers must be an integer in [1, 64], got 0" in capsys.readouterr().err
    assert main(["sweep", "ur3-planar", "--grid", "network.layout=separate", "--out", str(out)]) == 2
    assert "give --dataset DIR/babbling.npz" in capsys.readouterr().err
    assert not out.exists()


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The 4-point sweep (2 values of b x 2 bundle sizes, seed 0) on an embedded cluster of 2 workers."""
    out = tmp_path_factory.mktemp("sweep") / "local"
    assert main(["sweep", "planar2dof", *GRID, "--seeds", "0", *TINY, "--out", str(out), "--workers", "2"]) == 0
    return out


@pytest.mark.slow
def test_sweep_on_a_local_cluster_writes_rows_summary_and_figures(local_sweep):
    rows = rows_of(local_sweep)
    assert len(rows) == 4 and all(r["status"] == "ok" and r["error"] == "" for r in rows)
    assert set(by_run(rows)) == {(b, n, "0") for b in ("0.1", "0.15") for n in ("20", "36")}
    assert {r["n_neurons"] for r in rows} == {str(6 * 20), str(6 * 36)}
    assert all(set(METRICS) <= set(r) and float(r["wall_s"]) > 0 and r["worker"] for r in rows)
    assert all(len(json.loads(r["final_error_mm"])) == 2 for r in rows)
    meta = json.loads((local_sweep / "sweep.json").read_text())
    assert meta["grid"] == {"network.output_neuron.b": [0.1, 0.15], "network.neurons_per_bundle": [20, 36]}
    assert meta["seeds"] == [0] and meta["config"]["training"]["iterations"] == 300
    summary = (local_sweep / "summary.md").read_text()
    assert summary.count("| 1/1 |") == 4 and "n_neurons" in summary and "n_trials = 2" in summary
    for key in ("network.output_neuron.b", "network.neurons_per_bundle"):
        assert (local_sweep / f"vs_{key}.png").stat().st_size > 0


@pytest.mark.slow
def test_run_in_process_gives_the_rows_of_the_cluster(local_sweep):
    """The engine is deterministic: the same config and seed give the same metrics in this process."""
    cfg = load_config("planar2dof", [*TINY[1::2], "network.output_neuron.b=0.15", "network.neurons_per_bundle=20"])
    row = sweep.run(cfg)
    there = by_run(rows_of(local_sweep))[("0.15", "20", "0")]
    assert row["status"] == "ok"
    for m in METRICS:
        assert sweep.cell(row[m]) == there[m], m


@pytest.mark.slow
def test_resumed_sweep_runs_only_what_is_missing(local_sweep, tmp_path, capsys):
    out = tmp_path / "resumed"
    out.mkdir()
    for name in ("sweep.json", "results.csv"):
        (out / name).write_bytes((local_sweep / name).read_bytes())
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    (out / "results.csv").write_text("".join(lines[:-1]))  # interrupted before the last run finished
    before = by_run(rows_of(out))
    args = ["sweep", "planar2dof", *GRID, "--seeds", "0,1", *TINY, "--out", str(out), "--workers", "2"]
    assert main(args) == 0
    assert "8 runs, 3 already done" in capsys.readouterr().out
    after = by_run(rows_of(out))
    assert len(after) == 8 and all(r["status"] == "ok" for r in after.values())
    for key, row in before.items():
        assert after[key] == row  # not recomputed: the same wall time and worker
    last = by_run(rows_of(local_sweep))[("0.15", "36", "0")]
    assert all(after[("0.15", "36", "0")][m] == last[m] for m in METRICS)  # recomputed, the same numbers
    assert json.loads((out / "sweep.json").read_text())["seeds"] == [0, 1]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "8 runs, 8 already done" in printed and "running" not in printed
    assert main(["sweep", "planar2dof", "--grid", "network.output_neuron.b=0.1,0.2", *TINY, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds another sweep: it differs at grid.network.output_neuron.b" in err
    assert main(["sweep", "planar2dof", *GRID, "--out", str(out)]) == 2
    assert "differs at config.training.iterations (300 there, 3000 here)" in capsys.readouterr().err


@pytest.mark.slow
def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    out = tmp_path / "fail"
    grid = ["--grid", "training.iterations=300,10000000"]  # 10^7 iterations: refused by the trainer (memory)
    assert main(["sweep", "planar2dof", *grid, *TINY[2:], "--out", str(out), "--workers", "1"]) == 0
    assert "1 failed runs" in capsys.readouterr().out
    rows = {r["training.iterations"]: r for r in rows_of(out)}
    assert rows["300"]["status"] == "ok" and rows["300"]["success_rate"] != ""
    assert rows["10000000"]["status"] == "error" and "ConfigError: training.iterations" in rows["10000000"]["error"]
    assert rows["10000000"]["success_rate"] == ""
    summary = (out / "summary.md").read_text()
    assert "| 10000000 | 0/1 |" in summary and "Failed runs:" in summary


@pytest.fixture
def dask_cluster(dask_processes):
    """The address of a running ``dask scheduler`` with one worker."""
    return dask_processes[0]


@pytest.fixture
def dask_processes(tmp_path):
    """A ``dask scheduler`` and one ``dask worker`` on 127.0.0.1, started as processes; yields the address and the
    scheduler's process."""
    info = tmp_path / "scheduler.json"
    common = ["--no-dashboard"]
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(info)]
        + common,
        stderr=subprocess.DEVNULL,
    )
    procs = [scheduler]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        worker = [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--nworkers", "1"]
        procs.append(subprocess.Popen(worker + common, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
        yield address, scheduler
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


@pytest.mark.slow
def test_the_same_sweep_on_a_running_cluster(local_sweep, dask_cluster, tmp_path, capsys):
    out = tmp_path / "remote"
    args = ["sweep", "planar2dof", *GRID, "--seeds", "0", *TINY, "--out", str(out)]
    assert main([*args, "--scheduler", dask_cluster]) == 0
    assert f"Dask scheduler {dask_cluster} (1 worker now)" in capsys.readouterr().out
    remote, local = by_run(rows_of(out)), by_run(rows_of(local_sweep))
    assert set(remote) == set(local) and all(r["status"] == "ok" for r in remote.values())
    for key, row in remote.items():
        assert all(row[m] == local[key][m] for m in METRICS), key
    assert len({r["worker"] for r in remote.values()}) == 1


@pytest.mark.slow
def test_a_scheduler_lost_mid_sweep_is_reported_with_a_nonzero_exit(dask_processes, tmp_path, capsys):
    """The scheduler dies while runs are queued: one line naming it, exit 2, and the finished runs kept."""
    import threading

    address, scheduler = dask_processes
    out = tmp_path / "lost"
    args = ["sweep", "planar2dof", "--grid", "network.output_neuron.b=0.1,0.12,0.14,0.16,0.18,0.2", "--seeds", "0"]
    args += ["--set", "training.iterations=50", "--set", "servo.targets=2", "--set", "servo.repeats=1"]
    args += ["--scheduler", address, "--out", str(out)]
    result: list[int] = []
    sweep = threading.Thread(target=lambda: result.append(main(args)))
    sweep.start()
    deadline = time.monotonic() + 600  # the worker compiles the engine first: minutes on a loaded machine
    while not (out / "results.csv").exists() and time.monotonic() < deadline:  # let one run finish first
        time.sleep(0.1)
    scheduler.kill()
    assert (out / "results.csv").exists(), "no run finished within 10 minutes"
    sweep.join(timeout=120)
    assert result == [2]
    err = capsys.readouterr().err
    assert f"lost the Dask scheduler {address} after" in err and "run the same command again to resume" in err
    assert "Traceback" not in err
    rows = rows_of(out)
    assert rows and all(r["status"] == "ok" for r in rows)  # no run was recorded as failed for the lost scheduler


def test_no_scheduler_at_the_address_is_refused(tmp_path, capsys, monkeypatch):
    from dmsnn import executor

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "s"
    args = ["sweep", "planar2dof", "--grid", "network.layout=separate", "--scheduler", "tcp://127.0.0.1:9", "--out"]
    assert main([*args, str(out)]) == 2
    assert "--scheduler tcp://127.0.0.1:9: no Dask scheduler answered within 1 s" in capsys.readouterr().err
    assert not (out / "sweep.json").exists()


@pytest.mark.render
@pytest.mark.slow
def test_ur3_sweep_runs_the_held_out_protocol_on_a_recorded_babbling_run(tmp_path, capsys):
    import numpy as np

    from dmsnn.robots import make_robot
    from dmsnn.worlds import camera

    overrides = ["training.iterations=200", "visual_servo.targets=1", "visual_servo.max_time_s=2"]
    cfg = load_config("ur3-planar", overrides)
    robot, scene = make_robot(cfg["robot"]), camera.make_scene(cfg)
    try:
        scene.place(robot.sample_joints(np.random.default_rng(0), 1)[0])
        data = camera.record_babbling(cfg, scene, scene, robot, 150, np.random.default_rng(0), scene.camera_rotation_cv)
    finally:
        scene.close()
    dataset = camera.save_dataset(tmp_path / "babbling.npz", data, cfg)
    sets = [arg for o in overrides for arg in ("--set", o)]
    args = ["sweep", "ur3-planar", "--grid", "network.tuning_width_steps=1.5,2.0", *sets]
    assert main([*args, "--dataset", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--grid network.tuning_width_steps=1.5: babbling dataset" in err and "does not exist" in err
    out = tmp_path / "ur3"
    assert main([*args, "--dataset", str(dataset), "--out", str(out), "--workers", "1"]) == 0
    rows = rows_of(out)
    assert [r["network.tuning_width_steps"] for r in rows] == ["1.5", "2.0"]
    for r in rows:
        assert r["status"] == "ok", r["error"]
        assert r["n_targets"] == "1" and r["n_lost"] != "" and len(json.loads(r["final_error_px"])) == 1
        assert r["n_neurons"] == str(8 * 68) and r["layout"] == "separate"
