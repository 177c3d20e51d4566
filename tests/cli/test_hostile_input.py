"""Hostile but ordinary input, round 2: every case is refused with one line (exit 2 from the command line), before
any work, instead of a traceback, exit 1, a hang or a lost row. Fuzzed where the input space is large."""

from __future__ import annotations

import io
import json
import os
import signal
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import npz_arrays as _arrays
from doubles import fake_scheduler, sweep_at
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmsnn.cli import main
from dmsnn.config import MAX_CONFIG_BYTES, load_config
from dmsnn.errors import ConfigError, ModelFileError, OutputPathError
from dmsnn.experiments.sweep import MAX_RUNS, Sweep, parse_seeds, run_sweep
from dmsnn.modelio import load_model
from dmsnn.outputs import atomic_write, locked_dir

HUGE = int("9" * 400)  # beyond float range: TOML integers are unbounded


def _header(path: Path) -> dict:
    return json.loads(bytes(_arrays(path)["header"]).decode())


def _write(dst: Path, arrays: dict[str, np.ndarray]) -> Path:
    np.savez_compressed(dst, **arrays)
    return dst


def _with_header(src: Path, dst: Path, text: str) -> Path:
    return _write(dst, {**_arrays(src), "header": np.frombuffer(text.encode(), dtype=np.uint8)})


# --- configs and options ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "override",
    [
        f"training.iterations={HUGE}",
        f"network.stdp.s={HUGE}",
        f"network.stdp.s=-{HUGE}",
        f"robot.link_lengths_m=[{HUGE}, 0.5]",
        f"robot.joint_ranges_deg=[[0, {HUGE}], [0, 90]]",
        "training.seed=" + "[" * 3000,
    ],
)
def test_numbers_beyond_float_range_and_deep_nesting_in_set_are_config_errors(override: str) -> None:
    with pytest.raises(ConfigError):
        load_config("planar2dof", [override])


def test_toml_file_with_huge_numbers_or_deep_nesting(tmp_path: Path) -> None:
    huge = tmp_path / "huge.toml"
    huge.write_text(
        f'[robot]\nkind = "planar"\nlink_lengths_m = [{HUGE}, 1.0]\njoint_ranges_deg = [[0, 90], [0, 90]]\n'
    )
    with pytest.raises(ConfigError, match="robot.link_lengths_m must be a list of numbers"):
        load_config(huge)
    deep = tmp_path / "deep.toml"
    deep.write_text("[training]\nseed = " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(ConfigError, match="nests arrays or tables too deeply"):
        load_config(deep)


def test_a_pipe_a_device_and_an_oversized_file_are_not_read_as_configs(tmp_path: Path) -> None:
    fifo = tmp_path / "cfg.toml"
    os.mkfifo(fifo)  # reading it would block for ever
    with pytest.raises(ConfigError, match="not a regular file"):
        load_config(fifo)
    with pytest.raises(ConfigError, match="not a regular file"):
        load_config(os.devnull)
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_CONFIG_BYTES + 1))
    with pytest.raises(ConfigError, match="larger than 1 MiB"):
        load_config(big)


def test_names_longer_than_the_file_system_allows(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    long = "a" * 300
    assert main(["train", f"{tmp_path / long}.toml", "--out", str(tmp_path / "m.npz")]) == 2
    assert "cannot be read: File name too long" in capsys.readouterr().err
    assert main(["train", "planar2dof", "--out", str(tmp_path / f"{long}.npz")]) == 2
    assert "longer than the file system allows" in capsys.readouterr().err


# --- model files ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("header", "message"),
    [
        ("[]", r"is not a dmsnn model \(format 'list'\)"),
        ("null", r"is not a dmsnn model \(format 'NoneType'\)"),
        ('"dmsnn-model"', r"is not a dmsnn model \(format 'str'\)"),
        ("9" * 400, r"is not a dmsnn model \(format 'int'\)"),
        ("[" * 100_000 + "]" * 100_000, "nests too deeply"),
        ("\xff not json", "its header is not JSON text"),
    ],
)
def test_headers_that_are_not_a_dmsnn_header(model_file: Path, tmp_path: Path, header: str, message: str) -> None:
    with pytest.raises(ModelFileError, match=message):
        load_model(_with_header(model_file, tmp_path / "bad.npz", header))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("config", [], "header field 'config' has the wrong type"),
        ("ranges", "x", "header field 'ranges' has the wrong type"),
        ("iterations", "abc", "header field 'iterations' has the wrong type"),
        ("iterations", 10**30, "iterations or reference_speed_m_s out of range"),
        ("reference_speed_m_s", None, "header field 'reference_speed_m_s' has the wrong type"),
        ("meta", 5, "header field 'meta' has the wrong type"),
    ],
)
def test_header_fields_of_the_wrong_type(model_file: Path, tmp_path: Path, field: str, value, message: str) -> None:
    header = {**_header(model_file), field: value}
    with pytest.raises(ModelFileError, match=message):
        load_model(_with_header(model_file, tmp_path / "bad.npz", json.dumps(header)))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.__setitem__("w_exc", a["w_exc"].astype(complex)), "w_exc must hold real floating-point"),
        (lambda a: a.__setitem__("w_exc", a["w_exc"].astype(np.int64)), "w_exc must hold real floating-point"),
        (lambda a: a.__setitem__("w_inh", a["w_inh"][None]), "w_inh must have 2 dimensions"),
        (lambda a: a.__setitem__("header", a["header"].astype(np.float64)), r"header must hold bytes \(uint8\)"),
        (lambda a: a.__setitem__("extra", np.zeros(3)), "unexpected array 'extra'"),
        (lambda a: a.pop("w_inh"), "no w_inh array"),
        (lambda a: a.__setitem__("w_exc", np.zeros((3000, 3000))), r"weights of shape \(3000, 3000\) do not fit"),
    ],
)
def test_arrays_of_the_wrong_kind_rank_or_size(model_file: Path, tmp_path: Path, change, message: str) -> None:
    arrays = _arrays(model_file)
    change(arrays)
    with pytest.raises(ModelFileError, match=message):
        load_model(_write(tmp_path / "bad.npz", arrays))


def _huge_npy() -> bytes:
    """A .npy member whose header claims 10^12 float64 (7 TiB) over 24 bytes of data."""
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000, 1000000), }"
    header += " " * (118 - len(header)) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + bytes(24)


def test_a_member_declaring_a_huge_shape_is_refused_without_reading_it(model_file: Path, tmp_path: Path) -> None:
    fake = _huge_npy()
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as zf:
        for name, value in _arrays(model_file).items():
            buf = io.BytesIO()
            np.save(buf, value)
            zf.writestr(f"{name}.npy", fake if name == "w_exc" else buf.getvalue())
    with pytest.raises(ModelFileError, match=r"w_exc declares shape \(1000000, 1000000\)"):
        load_model(path)


def test_babbling_datasets_are_checked_from_their_member_headers(tmp_path: Path) -> None:
    from dmsnn.worlds.camera.dataset import load_dataset

    cfg = load_config("ur3-planar")
    huge = tmp_path / "huge.npz"
    with zipfile.ZipFile(huge, "w") as zf:
        zf.writestr("theta.npy", _huge_npy())
    with pytest.raises(ModelFileError, match=r"theta declares shape \(1000000, 1000000\)"):
        load_dataset(huge, cfg)
    odd = tmp_path / "odd.npz"
    np.savez(odd, theta=np.zeros((3, 2)), notes=np.zeros(2))
    with pytest.raises(ModelFileError, match="unexpected array 'notes'"):
        load_dataset(odd, cfg)
    text = tmp_path / "text.npz"
    np.savez(text, theta=np.array(["a", "b"]))
    with pytest.raises(ModelFileError, match="theta must hold real numbers"):
        load_dataset(text, cfg)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from(["config", "ranges", "reference_speed_m_s", "iterations", "meta", "format_version"]),
       value=json_values)  # fmt: skip
def test_fuzzed_header_fields_give_a_model_or_a_model_file_error(model_file: Path, tmp_path: Path, field, value):
    header = {**_header(model_file), field: value}
    try:
        load_model(_with_header(model_file, tmp_path / "fuzz.npz", json.dumps(header)))
    except ModelFileError:
        pass


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, 2**31), st.integers(0, 255)), min_size=1, max_size=6))
def test_fuzzed_bytes_give_a_model_or_a_model_file_error(model_file: Path, tmp_path: Path, edits) -> None:
    data = bytearray(model_file.read_bytes())
    for where, byte in edits:
        data[where % len(data)] = byte
    bad = tmp_path / "bytes.npz"
    bad.write_bytes(bytes(data))
    try:
        load_model(bad)
    except ModelFileError:
        pass


# --- sweeps -----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["1_0", "١", "0,,1", "0x10", "1e3"])
def test_seeds_are_plain_integers(text: str) -> None:
    with pytest.raises(ConfigError, match="--seeds must be comma-separated integers"):
        parse_seeds(text)


def test_a_sweep_larger_than_the_bound_is_refused_before_planning() -> None:
    values = list(range(1, 1001))
    grid = {"training.iterations": values, "training.checkpoint_every": values}  # 10^6 points
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=f"more than {MAX_RUNS}"):
        Sweep.plan(load_config("planar2dof"), grid, [0])
    assert time.perf_counter() - t0 < 30  # refused from the sizes, not after validating a million configs


class _NoExecutor:
    """Fails the test if the sweep gets as far as running anything."""

    def describe(self) -> str:
        return "no executor"

    def submit(self, *args, **kwargs):
        raise AssertionError("the sweep ran although its directory was locked")


def test_a_sweep_directory_in_use_is_refused(tmp_path: Path) -> None:
    sweep = Sweep.plan(load_config("planar2dof", ["training.iterations=10"]), {"network.output_neuron.b": [0.1]}, [0])
    with locked_dir(tmp_path / "out"):
        with pytest.raises(OutputPathError, match=rf"is in use by another dmsnn run \(pid {os.getpid()}\)"):
            run_sweep(sweep, tmp_path / "out", _NoExecutor(), progress=False)
    assert not (tmp_path / "out" / "results.csv").exists()


def test_the_lock_is_held_across_processes(tmp_path: Path) -> None:
    code = (
        "import sys, time; from dmsnn.outputs import locked_dir\n"
        f"with locked_dir({str(tmp_path)!r}):\n    print('held', flush=True); time.sleep(30)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputPathError, match=rf"pid {holder.pid}"):
            with locked_dir(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    with locked_dir(tmp_path):  # a killed holder leaves no stale lock
        pass


def test_a_truncated_or_malformed_row_is_run_again(tmp_path: Path) -> None:
    from dmsnn.experiments.sweep import open_results

    sweep = Sweep.plan(
        load_config("planar2dof", ["training.iterations=10"]), {"network.output_neuron.b": [0.1]}, [0, 1]
    )
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps({**sweep.identity(), "seeds": [0, 1]}))
    (out / "results.csv").write_text(
        "network.output_neuron.b,seed,status,error,wall_s,worker\n0.1,0,ok,,1.0,h:1\n0.1,1,ok,,1.0\n"
    )
    rows, _ = open_results(out, sweep)
    assert list(rows) == [("0.1", "0")]  # the cut-short row of seed 1 is not kept as ok
    (out / "sweep.json").write_text(json.dumps({**sweep.identity(), "seeds": [0, "one"]}))
    with pytest.raises(OutputPathError, match="is not a dmsnn sweep file"):
        open_results(out, sweep)


@pytest.mark.parametrize(
    "text,message",
    [
        ("network.output_neuron.b,seed,status,error,wall_s,worker\n0.1,x,ok,,1.0,h:1\n", r"line 2: seed 'x' is not"),
        ("network.output_neuron.b,seed,status,error,wall_s,worker\n0.1,1_0,ok,,1.0,h:1\n", r"seed '1_0' is not"),
        ("network.output_neuron.b,seed,status,error,wall_s,worker\n0.1,99999999999,ok,,1,h\n", r"seed must be an"),
        ("network.output_neuron.b,SEED,status,error,wall_s,worker\n0.1,0,ok,,1.0,h:1\n", r"lacks the column\(s\) seed"),
    ],
)
def test_a_hand_edited_results_csv_is_refused_before_any_run(tmp_path: Path, text: str, message: str) -> None:
    """Not exit 1 after the runs, and again on every resume: refused with the file, line and value first."""
    from dmsnn.experiments.sweep import open_results

    sweep = Sweep.plan(load_config("planar2dof", ["training.iterations=10"]), {"network.output_neuron.b": [0.1]}, [0])
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps({**sweep.identity(), "seeds": [0]}))
    (out / "results.csv").write_text(text)
    with pytest.raises(OutputPathError, match=message):
        open_results(out, sweep)


# --- faults -----------------------------------------------------------------------------------------------------


def test_sigterm_is_handled_like_ctrl_c(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "dmsnn.cli", "train", "planar2dof", "--set", "training.iterations=200000"]
    cmd += ["--set", "training.checkpoint_every=200000", "--out", str(tmp_path / "m.npz"), "--quiet"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    time.sleep(6)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert err.strip().splitlines() == [
        "dmsnn: terminated (SIGTERM); files already written are complete (writes are atomic)"
    ]
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_atomic_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    from dmsnn.cli import Terminated

    def write(fh) -> None:
        fh.write(b"partial")
        raise Terminated

    with pytest.raises(Terminated):
        atomic_write(tmp_path / "out.bin", write)
    assert list(tmp_path.iterdir()) == []


def test_options_that_would_be_ignored_are_refused(model_file: Path, tmp_path: Path, capsys) -> None:
    assert main(["tune", "--neuron", "0.02,0.2,-65,8", "--out", str(tmp_path / "t")]) == 2
    assert "it takes none of: --out" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
    assert main(["crosscheck", "planar2dof", "--model", str(model_file), "--json", str(tmp_path / "c.json")]) == 2
    assert "give a CONFIG or --model MODEL, not both" in capsys.readouterr().err


def test_a_scheduler_address_that_accepts_and_never_answers(tmp_path: Path, capsys, monkeypatch) -> None:
    """The deadline covers the registration after the TCP connect, which Dask's own timeout does not."""
    from dmsnn import executor

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT_S", 1)
    monkeypatch.setattr(executor, "HANDSHAKE_GRACE_S", 1)
    t0 = time.perf_counter()
    with fake_scheduler() as address:
        assert sweep_at(address, tmp_path) == 2
    assert time.perf_counter() - t0 < 30
    err = capsys.readouterr().err
    assert "accepted the connection but no Dask scheduler answered within 2 s" in err
    assert not (tmp_path / "s" / "sweep.json").exists()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("roll_deg = 30", "rol_deg = 30"), r"cases\[0\].perturb\[0\]: wrapper 'camera_roll' takes exactly the fields"),
        (("roll_deg = 60", "roll_deg = 1e999"), r"cases\[1\].perturb\[0\]: camera_roll.roll_deg must be a finite"),
        (("roll_deg = 90", f"roll_deg = {HUGE}"), r"cases\[2\].perturb\[0\]: camera_roll.roll_deg must be a finite"),
        (
            ('wrapper = "camera_roll", roll_deg = 30', 'wrapper = "camera_rol", roll_deg = 30'),
            r"cases\[0\].perturb\[0\]: .*wrapper = one of",
        ),
        (
            ("pos_m = [0.54, -1.35, 0.29]", "pos_m = [0.54, -1.35]"),
            r"cases\[3\].perturb\[0\]: camera_move.pos_m must be 3",
        ),
        (("look_at_m = [0.54, -0.112, 0.29]", "look_at_m = [0.54, -1.35, 9.0]"), r"must not be vertical"),
        (("extra_m = 0.09", "extra_m = -0.3"), r"cases\[4\].perturb\[0\]: longer_tool.extra_m = -0.3 leaves"),
        (
            ('preset = "planar2dof"', 'preset = "ur3-planar"'),
            r"cases\[4\].perturb\[0\]: wrapper 'longer_tool' needs a planar",
        ),
        (("targets = 40", "targets = 400000000000"), r"targets must be an integer in \[1, 100000\]"),
        (
            ('perturb = [{ wrapper = "camera_roll", roll_deg = 30 }]', 'perturb = "camera.roll_deg=30"'),
            r"cases\[0\].perturb must be a list",
        ),
    ],
)
def test_adaptation_protocol_errors_are_refused_before_any_work(tmp_path: Path, edit, message: str) -> None:
    """A perturbation is checked against its preset when the protocol is read, not after babbling and training."""
    from importlib import resources

    from dmsnn.experiments.adaptation import read_protocol

    text = resources.files("dmsnn.experiments").joinpath("adaptation.toml").read_text()
    assert edit[0] in text
    path = tmp_path / "protocol.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ConfigError, match=message):
        read_protocol(path)
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match="protocol .*fifo.toml is not a regular file"):
        read_protocol(fifo)


def test_a_model_whose_array_header_is_garbled_is_a_model_file_error(model_file: Path, tmp_path: Path) -> None:
    """A byte of a member's .npy header flipped so that NumPy's header parser raises its tokenizer's error (found
    by the fuzzing test above): refused as a corrupt model, not a crash."""
    import zipfile

    bad = tmp_path / "garbled.npz"
    with zipfile.ZipFile(model_file) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "w_exc.npy":
                data = data.replace(b"'shape': (", b"'shape': \x8d", 1)
            dst.writestr(info, data)
    with pytest.raises(ModelFileError, match="corrupt .npy header"):
        load_model(bad)
