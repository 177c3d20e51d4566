"""Command line: the JSON contracts users script against, and clear errors."""

import json

import pytest

from dmsnn.cli import main

SERVO_KEYS = {
    "success_rate",
    "n_trials",
    "e_mean_mm",
    "sigma_servoing_mm",
    "direction_error_deg",
    "xi",
    "final_error_mm",
}


def test_train_then_servo_json(tmp_path, capsys):
    model = tmp_path / "m.npz"
    assert main(["train", "planar2dof", "--set", "training.iterations=300", "--out", str(model), "--quiet"]) == 0
    out = tmp_path / "servo.json"
    assert main(["servo", str(model), "--targets", "2", "--repeats", "1", "--seed", "3", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert SERVO_KEYS <= set(data)
    assert data["n_trials"] == 2 and len(data["final_error_mm"]) == 2
    assert data["n_neurons"] == 216 and data["layout"] == "separate" and data["n_targets"] == 2
    assert (
        main(["servo", str(model), "--targets", "2", "--repeats", "1", "--controller", "pinv", "--json", str(out)]) == 0
    )
    assert json.loads(out.read_text())["success_rate"] == 1.0


def test_bad_inputs_exit_2_with_message(tmp_path, capsys):
    assert main(["train", "planar2dof", "--set", "network.neurons_per_bundle=0", "--out", str(tmp_path / "m.npz")]) == 2
    assert "network.neurons_per_bundle must be an integer in [2, 4096]" in capsys.readouterr().err
    assert main(["train", "planar2dof", "--set", "network.layout=grid", "--out", str(tmp_path / "m.npz")]) == 2
    assert "network.layout must be one of ['auto', 'separate', 'conjunctive'], got 'grid'" in capsys.readouterr().err
    big = [
        "--set",
        "network.layout=conjunctive",
        "--set",
        "network.conjunctive.posture_code=grid",
        "--set",
        "network.conjunctive.grid=256",
        "--set",
        "network.conjunctive.directions=1024",
    ]
    assert main(["train", "planar2dof", *big, "--out", str(tmp_path / "m.npz")]) == 2
    assert "network.conjunctive: the conjunctive layout would have 67108864 input neurons" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()
    (tmp_path / "junk.npz").write_bytes(b"not a model")
    assert main(["servo", str(tmp_path / "junk.npz")]) == 2
    assert "corrupt" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--iterations", "20", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for size in ("2dof", "4dof"):
        assert data[size]["ms_per_iteration"] > 0
        assert data[size]["control_ms_per_period"] > 0 and data[size]["control_period_ms"] == 20.0
    assert data["2dof"]["n_neurons"] == 216 and data["4dof"]["n_neurons"] == 7 * 136 + 4 * 136
    assert (
        data["2dof-conjunctive"]["layout"] == "conjunctive"
        and data["2dof-conjunctive"]["n_neurons"] == 10 * 10 * 19 + 2 * 36
    )
    assert data["4dof-conjunctive"]["control_learning_budget_ms"] == 1.0  # the activity-driven engine's goal
    assert data["7dof-conjunctive"]["target_ms"] == 1.0 and data["2dof"]["target_ms"] == 0.05
    assert all(r["output_layer_ms_per_iteration"] > 0 for r in data.values())
    printed = capsys.readouterr().out
    assert printed.count("with every input silent") == len(data)
    previous = [k for k, r in data.items() if "previous_ms_per_iteration" in r]  # the conjunctive sizes
    assert previous == [k for k in data if k.endswith("conjunctive")]
    assert printed.count("with the defaults of 0.18.0") == 4
    assert all(data[k]["previous_control_learning_ms_per_period"] > 0 for k in previous)
    # 0.18.0 gave UR3-spatial conjunctive the network's 136 outputs a bundle, today's default the layout's 68
    assert data["4dof-conjunctive"]["previous_n_neurons"] - data["4dof-conjunctive"]["n_neurons"] == 4 * (136 - 68)
    assert data["2dof-conjunctive"]["previous_n_neurons"] == data["2dof-conjunctive"]["n_neurons"]  # its own 36
    threads = {r["threads"] for r in data.values()}  # Numba's pool: the machine's cores unless NUMBA_NUM_THREADS
    assert len(threads) == 1
    threaded = [k for k, r in data.items() if "threads_ms_per_iteration" in r]
    assert threaded == (list(data) if threads.pop() > 1 else [])
    assert printed.count("(engine.numba.threads, exact)") == len(threaded)
    assert all(data[k]["threads_control_learning_ms_per_period"] > 0 for k in threaded)


@pytest.mark.slow
def test_bench_times_only_the_sizes_asked_for(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["bench", "--iterations", "20", "--sizes", "2dof-conjunctive,2dof", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert list(data) == ["2dof", "2dof-conjunctive"]  # in the bench's own order
    for r in data.values():  # activity as a cost: an input spike reaches up to 2 synapses of each output
        assert 0 < r["control_spikes_per_period"] < r["control_synaptic_events_per_period"]


@pytest.mark.slow
def test_reproduce_quick_writes_everything(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "planar2dof", "--quick", "--out", str(out), "--workers", "1"]) == 0
    for name in (
        "results.json",
        "report.md",
        "model.npz",
        "err_trials.png",
        "err_std.png",
        "firing.png",
        "weights_update.png",
        "stdp.png",
        "servo_2d.png",
    ):
        assert (out / name).stat().st_size > 0, name
    res = json.loads((out / "results.json").read_text())
    assert {"runs", "baselines", "timing"} <= set(res)
    assert {"train_ms_per_iteration", "wall_s"} <= set(res["timing"])
    assert set(res["baselines"]) == {"pinv", "linear"}
    for run in res["runs"]:
        assert {"output_b", "seed", "checkpoints"} <= set(run)
        for cp in run["checkpoints"]:
            assert {"iteration", "success_rate", "e_mean_mm", "direction_error_deg", "xi"} <= set(cp)
    assert res["baselines"]["pinv"]["success_rate"] == 1.0
    assert "| DMSNN |" in (out / "report.md").read_text()
    conj = [r for r in res["runs"] if r["layout"] == "conjunctive"]
    assert len(conj) == 1 and conj[0]["n_neurons"] == 1972  # reproduce.extra_layouts
    assert [c["iteration"] for c in conj[0]["checkpoints"]] == [600, 900]
    assert "| DMSNN | conjunctive | 1972 |" in (out / "report.md").read_text()


def test_tune_single_neuron_json(capsys):
    assert main(["tune", "--neuron", "0.1,0.2,-65,2", "--current", "3", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    for key in ("I_star", "equilibria", "eigenvalues", "classification", "rheobase_simulated"):
        assert key in info
    assert info["I_star"] == 4.0
    assert sorted(e["v"] for e in info["equilibria"]) == pytest.approx([-65.0, -55.0])  # roots of 0.04v²+4.8v+143
    assert sorted(info["classification"]) == ["saddle", "stable focus"]
    assert main(["tune", "--neuron", "0.1,0.2"]) == 2


@pytest.mark.slow
def test_tune_writes_config_log_and_figures(tmp_path, capsys):
    out = tmp_path / "t"
    assert (
        main(
            [
                "tune",
                "planar2dof",
                "--set",
                "training.iterations=1500",
                "--set",
                "servo.targets=3",
                "--set",
                "servo.repeats=1",
                "--max-steps",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    for name in (
        "tuned.toml",
        "tune_log.json",
        "report.md",
        "tuning_trace.png",
        "phase_portrait.png",
        "four_pre.png",
        "fi_curves.png",
        "stdp.png",
    ):
        assert (out / name).stat().st_size > 0, name
    log = json.loads((out / "tune_log.json").read_text())
    assert len(log["log"]) == 2 and set(log["comparison"]) == {"tuned", "preset"}
    assert (
        main(
            [
                "train",
                str(out / "tuned.toml"),
                "--set",
                "training.iterations=50",
                "--out",
                str(tmp_path / "m.npz"),
                "--quiet",
            ]
        )
        == 0
    )


def test_reproduce_all_runs_every_experiment_with_its_preset(tmp_path, monkeypatch, capsys):
    """The orchestration (each real experiment has its own --quick test): every experiment and the
    tuning run get their own preset and folder; the index and the gathered report are written."""
    from dmsnn.experiments import paper
    from dmsnn.outputs import write_text
    from dmsnn.tuning import run as tuning

    seen = []

    def fake(name):
        def run(cfg, out_dir, quick=False, **kwargs):
            seen.append((name, cfg["experiment"]["name"] if "experiment" in cfg else None, quick))
            write_text(out_dir / "report.md", f"# {name}\n")
            return {}

        return run

    monkeypatch.setattr(paper, "EXPERIMENTS", {name: fake(name) for name in paper.EXPERIMENTS})
    monkeypatch.setattr(
        tuning, "run_tune", lambda cfg, out_dir, settings, progress, ex: fake("tune")(cfg, out_dir, quick=True)
    )
    out = tmp_path / "all"
    assert main(["reproduce", "all", "--quick", "--out", str(out)]) == 0
    assert [s[0] for s in seen] == ["planar2dof", "summation", "ur3-planar", "ur3-spatial", "tune"]
    assert all(quick for *_, quick in seen)
    assert [s[1] for s in seen[2:4]] == ["ur3-planar", "ur3-spatial"]  # their own presets
    index = json.loads((out / "results.json").read_text())
    assert list(index["experiments"]) == ["planar2dof", "summation", "ur3-planar", "ur3-spatial", "tune"]
    assert (out / "report.md").read_text().count("# ") == 5
    assert main(["reproduce", "all", "--set", "training.iterations=5", "--out", str(out)]) == 2
    assert "own preset" in capsys.readouterr().err
    assert main(["reproduce", "summation", "--dataset", "b.npz", "--out", str(out)]) == 2


def test_version(capsys):
    import dmsnn

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"dmsnn {dmsnn.__version__}"


def test_demo_trains_both_layouts(tmp_path, capsys):
    out = tmp_path / "demo"
    args = ["--set", "training.iterations=300", "--set", "servo.targets=2", "--set", "servo.repeats=1"]
    assert main(["demo", "--out", str(out), *args]) == 0
    table = capsys.readouterr().out
    for row in ("dmsnn separate", "dmsnn conjunctive", "pinv", "linear"):
        assert row in table
    res = json.loads((out / "results.json").read_text())
    assert set(res) == {"dmsnn separate", "dmsnn conjunctive", "pinv", "linear"}
    assert res["pinv"]["success_rate"] == 1.0 and res["dmsnn conjunctive"]["n_trials"] == 2
    for name in ("model.npz", "model-conjunctive.npz", "weights.png", "servo_2d.png"):
        assert (out / name).stat().st_size > 0, name
