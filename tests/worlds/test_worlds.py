"""make_world (dmsnn.worlds): each world.kind gets its world once, and the world answers every command; the
kinematic world refuses what only a world with devices or a recorded babbling run takes, naming it."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from dmsnn.config import load_config
from dmsnn.errors import ConfigError, DmsnnError
from dmsnn.settings import WORLDS as DECLARED_WORLDS
from dmsnn.settings_tree import load_settings
from dmsnn.training.trainer import train
from dmsnn.worlds import WORLDS, CableWorld, CameraWorld, KinematicWorld, ServoRequest, World, make_world


def test_every_declared_world_kind_has_a_world():
    assert set(WORLDS) == set(DECLARED_WORLDS)


@pytest.mark.parametrize(
    ("preset", "cls", "section", "takes_dataset"),
    [
        ("planar2dof", KinematicWorld, "servo", False),
        ("ur3-planar", CameraWorld, "visual_servo", True),
        ("cable-shape", CableWorld, "shape_servo", True),
    ],
)
def test_make_world_picks_the_configs_world(preset, cls, section, takes_dataset):
    world = make_world(load_config(preset))
    assert type(world) is cls and world.kind == load_config(preset)["world"]["kind"]
    assert world.protocol_section == section and world.takes_dataset is takes_dataset
    assert section in world.cfg


@pytest.mark.parametrize("cls", [KinematicWorld, CameraWorld, CableWorld])
def test_each_world_answers_every_command_with_the_protocols_signature(cls):
    for name in ("train", "babble", "servo", "sweep_data", "sweep_run"):
        expected = list(inspect.signature(getattr(World, name)).parameters)
        assert list(inspect.signature(getattr(cls, name)).parameters) == expected, name


def test_an_unknown_kind_is_refused_naming_the_choices():
    cfg = {**load_config("planar2dof"), "world": {"kind": "fluid"}}
    with pytest.raises(ConfigError, match=r"world.kind must be one of \['cable', 'camera', 'kinematic'\]; got 'fluid'"):
        make_world(cfg)


def test_the_kinematic_world_refuses_a_dataset_and_babbling(tmp_path: Path):
    world = make_world(load_config("planar2dof"))
    with pytest.raises(DmsnnError, match="--dataset .* applies to camera-world configs only"):
        world.train(tmp_path / "d.npz", tmp_path / "m.babbling.npz", progress=False, log=print)
    with pytest.raises(ConfigError, match="--dataset .* applies to camera-world configs only"):
        world.sweep_data(tmp_path / "d.npz", {}, "run 1")
    assert world.sweep_data(None, {}, "run 1") is None
    with pytest.raises(DmsnnError, match="dmsnn babble needs a UR3 config of the camera world"):
        world.babble(tmp_path / "d.npz", None, None, False, log=print)


def test_the_kinematic_world_refuses_device_flags_naming_them():
    cfg = load_config("planar2dof", ["training.iterations=20"])
    model = train(load_settings(cfg)).model
    request = ServoRequest(targets=2, seed=1, repeats=1, robot="sim", dry_run=True)
    with pytest.raises(DmsnnError, match=r"^--robot, --dry-run: .* apply to camera-world models only"):
        make_world(cfg).servo(model, "m.npz", request, log=print)


def test_the_kinematic_world_servoes_with_the_request_and_logs_the_table():
    cfg = load_config("planar2dof", ["training.iterations=20"])
    model = train(load_settings(cfg)).model
    lines: list[str] = []
    summary = make_world(cfg).servo(
        model, "m.npz", ServoRequest(targets=3, seed=5, repeats=1, controller="pinv"), log=lines.append
    )
    assert summary["controller"] == "pinv" and summary["n_trials"] == 3
    assert lines[0].splitlines()[0].split()[:2] == ["controller", "success"]
    assert lines[0].splitlines()[1].split()[0] == "pinv"


def test_the_arm_worlds_refuse_the_cable_worlds_target_set():
    cfg = load_config("planar2dof", ["training.iterations=20"])
    request = ServoRequest(targets=2, seed=1, repeats=1, target_set="far")
    match = r"^--target-set applies to cable-world models only .*world.kind is '{}'"
    with pytest.raises(DmsnnError, match=match.format("kinematic")):
        make_world(cfg).servo(train(load_settings(cfg)).model, "m.npz", request, log=print)
    with pytest.raises(DmsnnError, match=match.format("camera")):
        make_world(load_config("ur3-planar")).servo(None, "m.npz", request, log=print)
