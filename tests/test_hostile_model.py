"""Hostile and damaged model files, round 3: refused at load, on one line, naming the file and the field."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import npz_arrays as _arrays

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.errors import ConfigError, ModelFileError
from dmsnn.modelio import MAX_HEADER_DEPTH, load_model


def _with_header(src: Path, dst: Path, change) -> Path:
    arrays = _arrays(src)
    header = json.loads(bytes(arrays["header"]).decode())
    change(header)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez_compressed(dst, **arrays)
    return dst


def _zip_with_many_members(src: Path, dst: Path, n: int) -> Path:
    """``src``'s archive with ``n`` empty members appended (a valid zip64 archive), built byte by byte: writing
    200 000 members through zipfile takes seconds."""
    body = bytearray(src.read_bytes())
    end = body.rfind(b"PK\x05\x06")
    _, _, _, _, count, dir_size, dir_offset, _ = struct.unpack("<4s4H2LH", body[end : end + 22])
    directory = bytes(body[dir_offset : dir_offset + dir_size])
    data = bytearray(body[:dir_offset])
    extra = bytearray()
    crc = zlib.crc32(b"")
    for i in range(n):
        name = f"x{i}.npy".encode()
        offset = len(data)
        data += struct.pack("<4s5H3L2H", b"PK\x03\x04", 20, 0, 0, 0, 0, crc, 0, 0, len(name), 0) + name
        extra += struct.pack("<4s6H3L5HLL", b"PK\x01\x02", 20, 20, 0, 0, 0, 0, crc, 0, 0, len(name), 0, 0, 0, 0, 0,
                             offset) + name  # fmt: skip
    start = len(data)
    central = directory + bytes(extra)
    total = count + n
    zip64_end = len(data) + len(central)
    tail = struct.pack("<4sQ2H2L4Q", b"PK\x06\x06", 44, 45, 45, 0, 0, total, total, len(central), start)
    tail += struct.pack("<4sLQL", b"PK\x06\x07", 0, zip64_end, 1)
    listed = min(total, 0xFFFF)  # the classic end record holds at most 0xFFFF (then the zip64 one is read)
    tail += struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, listed, listed, len(central), start, 0)
    dst.write_bytes(bytes(data) + central + tail)
    return dst


def test_a_model_file_with_200000_extra_members_is_refused_from_its_end_record(model_file: Path, tmp_path: Path):
    path = _zip_with_many_members(model_file, tmp_path / "many.npz", 200_000)
    with pytest.raises(ModelFileError, match=r"many\.npz lists 200007 members; a dmsnn model holds at most 7"):
        load_model(path)
    assert main(["servo", str(path)]) == 2


def test_a_model_file_whose_end_record_understates_its_directory_is_refused(model_file: Path, tmp_path: Path):
    path = _zip_with_many_members(model_file, tmp_path / "many.npz", 5000)
    body = bytearray(path.read_bytes())
    end = body.rfind(b"PK\x05\x06")
    body[end + 8 : end + 12] = struct.pack("<2H", 7, 7)  # the count says 7; the directory holds 5007 entries
    path.write_bytes(bytes(body))
    with pytest.raises(ModelFileError, match=r"its zip directory is \d+ bytes; a dmsnn model needs at most 65536"):
        load_model(path)


def test_a_member_of_a_zip_version_that_zipfile_cannot_read_is_refused(model_file: Path, tmp_path: Path):
    """A damaged "version needed to extract" (6.4, past what zipfile reads) raises NotImplementedError in zipfile: a
    corrupt file, refused as one (found by the fuzzed-bytes test)."""
    body = bytearray(model_file.read_bytes())
    entry = body.find(b"PK\x01\x02")  # the first central directory entry
    body[entry + 6 : entry + 8] = struct.pack("<H", 64)
    path = tmp_path / "v64.npz"
    path.write_bytes(bytes(body))
    with pytest.raises(ModelFileError, match=r"v64\.npz is corrupt or not a dmsnn model \(.*zip file version 6\.4"):
        load_model(path)
    assert main(["servo", str(path)]) == 2


def test_a_few_unknown_members_are_named(model_file: Path, tmp_path: Path):
    path = _zip_with_many_members(model_file, tmp_path / "few.npz", 3)
    with pytest.raises(ModelFileError, match=r"few\.npz is not a dmsnn model: unexpected array 'x0'"):
        load_model(path)


def test_a_deleted_posture_record_is_refused(model_file: Path, tmp_path: Path):
    arrays = _arrays(model_file)
    del arrays["posture_theta"], arrays["posture_x"]
    np.savez_compressed(tmp_path / "gone.npz", **arrays)
    with pytest.raises(ModelFileError, match=r"gone\.npz has no posture record \(posture_theta, posture_x\)"):
        load_model(tmp_path / "gone.npz")
    assert main(["servo", str(tmp_path / "gone.npz")]) == 2


@pytest.mark.parametrize(
    "pair, shown",
    [
        ([-1e308, 1e308], r"\[-1e\+308, 1e\+308\]"),
        (["0", "1"], r'\["0", "1"\]'),
        ([False, True], r"\[false, true\]"),
        ([1.0, 0.0], r"\[1.0, 0.0\]"),
        ([0.0], r"\[0.0\]"),
        ("0..1", '"0..1"'),
        ([0.0, 2e6], r"\[0.0, 2000000.0\]"),
    ],
)
def test_header_ranges_must_be_bounded_numbers(model_file: Path, tmp_path: Path, pair, shown: str):
    path = _with_header(model_file, tmp_path / "r.npz", lambda h: h["ranges"].update(theta1=pair))
    with pytest.raises(
        ModelFileError, match=rf"r\.npz: header ranges\.theta1 must be two numbers lo < hi in \[-1e\+06, 1e\+06\], "
        rf"got {shown}$"
    ):  # fmt: skip
        load_model(path)


@pytest.mark.parametrize("where", ["meta", "config"])
def test_a_header_nested_500_deep_is_refused(model_file: Path, tmp_path: Path, capsys, where: str):
    deep = json.loads("[" * 500 + "]" * 500)
    path = _with_header(model_file, tmp_path / "deep.npz", lambda h: h[where].update(x=deep))
    with pytest.raises(ModelFileError, match=f"deep.npz: its header nests arrays or objects deeper than "
                       f"{MAX_HEADER_DEPTH} levels"):  # fmt: skip
        load_model(path)
    assert main(["servo", str(path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_planar_model_whose_header_names_the_ur3_is_refused_at_load(model_file: Path, tmp_path: Path):
    ur3 = load_config("ur3-planar")["robot"]  # 3 active joints: the model has 2
    path = _with_header(model_file, tmp_path / "ur3.npz", lambda h: h["config"].update(robot=ur3))
    with pytest.raises(ModelFileError, match=r"ur3\.npz: header meta\.robot\.kind 'planar' is not its config's "
                       r"robot\.kind 'ur3'"):  # fmt: skip
        load_model(path)
    path = _with_header(model_file, tmp_path / "meta.npz", lambda h: h["meta"]["robot"].update(kind="ur3"))
    with pytest.raises(ModelFileError, match="meta.robot.kind 'ur3' is not its config's robot.kind 'planar'"):
        load_model(path)
    path = _with_header(model_file, tmp_path / "n.npz", lambda h: h["meta"]["robot"].update(n_joints=3))
    with pytest.raises(ModelFileError, match="meta.robot.n_joints 3 is not the model's 2 joints"):
        load_model(path)


def test_a_model_whose_config_robot_has_other_joints_is_refused_when_servoing(model_file: Path, tmp_path: Path):
    """Without a robot record to compare, the robot the config builds is checked against the model's sizes."""

    def change(header):
        header["config"]["robot"] = load_config("ur3-planar")["robot"]
        del header["meta"]["robot"]

    model = load_model(_with_header(model_file, tmp_path / "ur3.npz", change))
    with pytest.raises(ConfigError, match="its config's robot has 3 joints; the model was "
                       "trained for 2"):  # fmt: skip
        model.robot  # noqa: B018
