"""Robots checked when built (robots.base.check_moves): kinematics finite and a tool that moves with the joints
over the joint box, else refused at make_robot / load_config (exit 2); and robot model files bounded before they
are read (robots/mujoco_arm.py: regular files of at most 16 MiB, includes too)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.robots import make_robot
from dmsnn.robots.base import check_postures
from dmsnn.robots.mujoco_arm import MAX_ROBOT_FILE_BYTES

ZERO_DH = {
    "kind": "dh",
    "dh": {"convention": "standard", "a_m": [0, 0], "d_m": [0, 0], "alpha_deg": [0, 0]},
    "home_deg": [0, 0],
    "half_range_deg": 30,
}


def _mjcf(folder: Path, link: str = "0.3 0 0", tool: str = "0.25 0 0", extra: str = "") -> Path:
    """A two-hinge MJCF arm: the second link's body at ``link``, the tool body at ``tool`` in it (m)."""
    path = folder / "arm.xml"
    path.write_text(
        f"""<mujoco>{extra}<worldbody><body name="upper"><joint name="a" type="hinge" axis="0 0 1"/>
        <geom type="sphere" size="0.01"/><body name="fore" pos="{link}"><joint name="b" type="hinge" axis="0 0 1"/>
        <geom type="sphere" size="0.01"/><body name="tool" pos="{tool}"/></body></body></worldbody></mujoco>"""
    )
    return path


def _arm(path: Path) -> dict:
    return {"kind": "mjcf", "file": str(path), "body": "tool", "joints": ["a", "b"], "half_range_deg": 45}


def test_the_checked_postures_are_the_centre_one_joint_ends_and_two_corners() -> None:
    q = check_postures(np.array([[-1.0, 1.0], [0.0, 2.0]]))
    assert q.tolist() == [[0, 1], [-1, 1], [1, 1], [0, 0], [0, 2], [-1, 0], [1, 2]]


def test_a_well_formed_mjcf_arm_builds(tmp_path: Path) -> None:
    assert make_robot(_arm(_mjcf(tmp_path))).n_joints == 2


def test_a_dh_table_of_zero_links_is_refused() -> None:
    with pytest.raises(ValueError, match=r"robot.kind 'dh': the tool does not move .*largest singular value is 0"):
        make_robot(ZERO_DH)
    with pytest.raises(ConfigError, match="robot.kind 'dh': the tool does not move"):
        load_config({"robot": ZERO_DH})


@pytest.mark.parametrize(
    "link, tool, message",
    [
        ("0 0 0", "0 0 0", "the tool does not move when the joints move"),
        ("nan 0 0", "0.25 0 0", "its forward kinematics or Jacobian is not finite"),
        ("1e308 0 0", "0.25 0 0", "the tool lies 1e\\+308 m from the base .* beyond the 100 m of a robot arm"),
    ],
)
def test_mjcf_arms_that_cannot_move_or_sit_at_nan_are_refused(tmp_path: Path, link: str, tool: str, message: str):
    path = _mjcf(tmp_path, link, tool)
    with pytest.raises(ValueError, match=f"robot.file {re.escape(repr(str(path)))}: {message}"):
        make_robot(_arm(path))


def test_a_refused_robot_exits_2_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(
        f'[robot]\nkind = "mjcf"\nfile = "{_mjcf(tmp_path, "0 0 0", "0 0 0")}"\nbody = "tool"\n'
        'joints = ["a", "b"]\nhalf_range_deg = 45\n'
    )
    assert main(["config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the tool does not move" in err


def test_a_fifo_robot_file_or_include_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.xml"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="fifo.xml' is not a regular file"):
        make_robot(_arm(fifo))
    path = _mjcf(tmp_path, extra='<include file="fifo.xml"/>')
    with pytest.raises(ValueError, match=r"arm.xml': its include '.*fifo.xml' is not a regular file"):
        make_robot(_arm(path))


def test_a_huge_robot_file_or_include_is_refused_before_it_is_read(tmp_path: Path) -> None:
    big = tmp_path / "big.xml"
    with big.open("wb") as fh:
        fh.truncate(1 << 30)  # sparse: 1 GiB long, no disk used
    with pytest.raises(ValueError, match=f"big.xml' is larger than {MAX_ROBOT_FILE_BYTES >> 20} MiB"):
        make_robot(_arm(big))
    path = _mjcf(tmp_path, extra='<include file="big.xml"/>')
    with pytest.raises(ValueError, match=r"its include '.*big.xml' is larger than 16 MiB \(1073741824 bytes\)"):
        make_robot(_arm(path))


def test_a_directory_as_robot_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="is not a regular file"):
        make_robot(_arm(tmp_path))


def test_a_regular_include_is_read_as_before(tmp_path: Path) -> None:
    (tmp_path / "options.xml").write_text('<mujoco><option timestep="0.001"/></mujoco>')
    path = _mjcf(tmp_path, extra='<include file="options.xml"/>')
    assert make_robot(_arm(path)).model.opt.timestep == 0.001


def test_mujocos_error_comes_out_on_one_line_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = _mjcf(tmp_path, extra="<bogus/>")  # MuJoCo: "...unrecognized element\nElement 'bogus', line 1\n"
    with pytest.raises(ValueError, match=r"arm.xml' is not a model MuJoCo can load: .*unrecognized element; "
                       r"Element 'bogus', line 1$") as caught:  # fmt: skip
        make_robot(_arm(path))
    assert "\n" not in str(caught.value)
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(
        f'[robot]\nkind = "mjcf"\nfile = "{path}"\nbody = "tool"\njoints = ["a", "b"]\nhalf_range_deg = 45\n'
    )
    assert main(["config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "arm.xml" in err and "Element 'bogus'" in err


def test_a_robot_file_or_include_that_is_not_utf8_is_refused_naming_the_element(tmp_path: Path, capsys) -> None:
    path = _mjcf(tmp_path)
    path.write_bytes(path.read_bytes().replace(b'name="fore"', b'name="f\xe9re"'))
    at = path.read_bytes().index(b"\xe9")
    with pytest.raises(ValueError, match=rf"arm.xml' is not UTF-8 text: byte 0xe9 at offset {at} \(line 2, in element "
                       r"<body>\)"):  # fmt: skip
        make_robot(_arm(path))
    (tmp_path / "latin.xml").write_bytes(b'<mujoco><option timestep="0.001"/><!-- caf\xe9 --></mujoco>')
    inc = _mjcf(tmp_path, extra='<include file="latin.xml"/>')
    with pytest.raises(
        ValueError, match=r"its include '.*latin.xml' is not UTF-8 text: byte 0xe9 at offset 42 \(line 1\)"
    ):
        make_robot(_arm(inc))
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(f'[robot]\nkind = "mjcf"\nfile = "{inc}"\nbody = "tool"\njoints = ["a", "b"]\nhalf_range_deg = 45\n')
    assert main(["config", str(cfg)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
