"""What dmsnn writes: configs as TOML by tomli_w (any string read back equal, nothing injected), values and paths
escaped where they reach the terminal, and a disk that fills during an atomic write refused naming the file."""

from __future__ import annotations

import errno
import os
import subprocess
import tomllib
from pathlib import Path

import pytest
from paths import DATA

from dmsnn.cli import main
from dmsnn.config import defaults, dumps_toml, effective_settings, load_config
from dmsnn.errors import OutputPathError
from dmsnn.outputs import atomic_write, write_text
from dmsnn.params import toml_value

HOSTILE = [
    'a path\nwith a newline, "quotes" and a \\ backslash',
    "".join(map(chr, range(0x20))) + "\x7f",
    '"x"\n[evil]\nk = 1',
    "\x1b[2J\x1b]0;title\x07 \x9b31m",
]


@pytest.mark.parametrize("text", HOSTILE)
def test_configs_with_hostile_strings_read_back_equal(text: str) -> None:
    cfg = defaults() | {"experiment": {"name": text, "notes": [text, {"k": text}], "off": None}}
    back = tomllib.loads(dumps_toml(cfg))
    assert back["experiment"] == {"name": text, "notes": [text, {"k": text}], "off": False}
    assert set(back) == set(cfg)  # no table injected


@pytest.mark.parametrize("text", HOSTILE)
def test_the_one_line_toml_of_a_table_reads_back_equal(text: str) -> None:
    line = toml_value({"file": text, "odd key\n": [text]})
    assert "\n" not in line
    assert tomllib.loads(f"v = {line}")["v"] == {"file": text, "odd key\n": [text]}


def test_a_robot_file_named_with_control_characters_round_trips_through_a_tuned_config(tmp_path: Path) -> None:
    cfg = load_config("planar2dof")
    cfg["experiment"] = {"out": str(tmp_path / "run\n[evil]\nk = 1")}
    path = write_text(tmp_path / "tuned.toml", dumps_toml(cfg))
    back = tomllib.loads(path.read_text())
    assert back["experiment"] == cfg["experiment"] and "evil" not in back


def test_dmsnn_config_escapes_control_characters_of_paths(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    folder = tmp_path / "a\x1b[2Jb\nc"
    folder.mkdir()
    (folder / "arm.urdf").write_bytes((DATA / "three_link.urdf").read_bytes())
    cfg = folder / "cfg.toml"
    cfg.write_text(
        '[robot]\nkind = "mjcf"\nfile = "arm.urdf"\nbody = "tool"\njoints = ["yaw", "shoulder", "elbow"]\n'
        "home_deg = [0.0, -30.0, 60.0]\nhalf_range_deg = 30\n"
    )
    assert main(["config", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\\x1b[2Jb\\nc" in out and "a\\u001b[2Jb\\nc" in out
    assert len(out.splitlines()) == len(effective_settings(cfg))  # one line per setting


def test_error_messages_escape_control_characters(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["config", str(tmp_path / "no\x1b[2Jsuch\n.toml")]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and err.count("\n") == 1 and "no\\x1b[2Jsuch\\n.toml" in err


def _enospc(*args: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize(
    "code, words", [(errno.ENOSPC, "the disk is full"), (errno.EDQUOT, "the disk quota is used up")]
)
def test_a_full_disk_names_the_file_and_keeps_the_old_one(tmp_path: Path, code: int, words: str) -> None:
    path = write_text(tmp_path / "results.json", "old\n")

    def fail(fh: object) -> None:
        raise OSError(code, os.strerror(code))

    with pytest.raises(OutputPathError, match=f"cannot write {path}: {words}.*any older results.json is unchanged"):
        atomic_write(path, fail)
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_other_write_errors_are_not_called_a_full_disk(tmp_path: Path) -> None:
    def fail(fh: object) -> None:
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    with pytest.raises(OSError) as caught:
        atomic_write(tmp_path / "x.bin", fail)
    assert not isinstance(caught.value, OutputPathError) and list(tmp_path.iterdir()) == []


def test_a_full_disk_while_saving_a_model_exits_2_naming_it(tmp_path: Path, monkeypatch, capsys) -> None:
    import dmsnn.outputs

    model = tmp_path / "m.npz"
    monkeypatch.setattr(dmsnn.outputs.os, "fsync", _enospc)
    argv = ["train", "planar2dof", "--set", "training.iterations=50", "--out", str(model), "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert (
        err == f"dmsnn: error: cannot write {model}: the disk is full (No space left on device); any older "
        "m.npz is unchanged: free some space or write elsewhere\n"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def small_tmpfs(tmp_path: Path):
    """A 64 KiB tmpfs (root only, where mount works: the CI machine; skipped elsewhere)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    folder = tmp_path / "small"
    folder.mkdir()
    run = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True)
    if run.returncode != 0:
        pytest.skip(f"mount -t tmpfs failed here: {run.stderr.decode(errors='replace').strip()}")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_a_real_full_disk_is_refused_naming_the_file(small_tmpfs: Path) -> None:
    path = write_text(small_tmpfs / "report.md", "old report\n")
    with pytest.raises(OutputPathError, match=f"cannot write {path}: the disk is full"):
        write_text(path, "x" * (1 << 20))
    assert path.read_text() == "old report\n" and [p.name for p in small_tmpfs.iterdir()] == ["report.md"]
