"""The directory lock of sweeps against planted lock files (round 3): a symlink, a hard link, a FIFO or another
user's file as ``.dmsnn.lock`` is refused with one line naming it, and the file it points to is left untouched."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dmsnn.cli import main
from dmsnn.errors import OutputPathError
from dmsnn.outputs import LOCK_NAME, locked_dir

VICTIM = "precious results\n"


def _victim(tmp_path: Path) -> Path:
    victim = tmp_path / "victim.txt"
    victim.write_text(VICTIM)
    return victim


def test_a_symlinked_lock_is_refused_and_its_target_untouched(tmp_path: Path) -> None:
    victim, out = _victim(tmp_path), tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(victim)
    with pytest.raises(OutputPathError, match=rf"lock file {LOCK_NAME} is a symbolic link"):
        with locked_dir(out, "--out"):
            pytest.fail("the block ran")
    assert victim.read_text() == VICTIM


def test_a_dangling_symlink_is_not_followed_to_create_its_target(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(tmp_path / "created-elsewhere")
    with pytest.raises(OutputPathError, match="symbolic link"):
        with locked_dir(out):
            pass
    assert not (tmp_path / "created-elsewhere").exists()


def test_a_hard_linked_lock_is_refused_and_its_other_name_untouched(tmp_path: Path) -> None:
    victim, out = _victim(tmp_path), tmp_path / "out"
    out.mkdir()
    os.link(victim, out / LOCK_NAME)
    with pytest.raises(OutputPathError, match="a file with 2 names"):
        with locked_dir(out):
            pass
    assert victim.read_text() == VICTIM


def test_a_fifo_as_lock_is_refused_without_blocking(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / LOCK_NAME)
    with pytest.raises(OutputPathError, match="not a regular file"):
        with locked_dir(out):
            pass


def test_a_directory_as_lock_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    (out / LOCK_NAME).mkdir(parents=True)
    with pytest.raises(OutputPathError, match=rf"lock file {LOCK_NAME} is not openable"):
        with locked_dir(out):
            pass


@pytest.mark.skipif(os.geteuid() != 0, reason="only root can give a file to another user")
def test_another_users_lock_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).write_text("")
    os.chown(out / LOCK_NAME, 12345, 12345)
    with pytest.raises(OutputPathError, match=r"owned by uid 12345, not 0"):
        with locked_dir(out):
            pass


def test_an_existing_lock_of_ours_is_reused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with locked_dir(out):
        pass
    with locked_dir(out):
        assert (out / LOCK_NAME).read_text() == str(os.getpid())


def test_the_sweep_command_refuses_a_planted_symlink_with_exit_2(tmp_path: Path, capsys) -> None:
    victim, out = _victim(tmp_path), tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(victim)
    code = main(
        [
            "sweep",
            "planar2dof",
            "--grid",
            "network.output_neuron.b=0.1",
            "--seeds",
            "0",
            "--out",
            str(out),
            "--set",
            "training.iterations=10",
            "--workers",
            "1",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "symbolic link" in err
    assert victim.read_text() == VICTIM
