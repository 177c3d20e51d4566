"""World wrappers (dmsnn.worlds.perturbations): each perturbation gives the world a scene or an arm configured with
it gives, bit for bit; wrappers stack and forward; a wrapper on a world it cannot perturb is refused by name."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from doubles import KinematicArm, PlaneCamera  # noqa: E402

from dmsnn.config import load_config  # noqa: E402
from dmsnn.control import DmsnnController, ServoSettings, trial_pairs  # noqa: E402
from dmsnn.control.visual_servo import VisualServoSettings  # noqa: E402
from dmsnn.errors import ConfigError  # noqa: E402
from dmsnn.robots import PlanarArm, make_robot  # noqa: E402
from dmsnn.settings_tree import load_settings
from dmsnn.training.trainer import train  # noqa: E402
from dmsnn.worlds import CameraTrials, KinematicTrials  # noqa: E402
from dmsnn.worlds import camera as camera_world  # noqa: E402
from dmsnn.worlds.camera.heldout import OracleCamera, OracleTracker  # noqa: E402
from dmsnn.worlds.perturbations import (  # noqa: E402
    CameraMove,
    CameraRoll,
    LongerTool,
    WorldWrapper,
    check_perturbation,
    perturb,
)

MOVE = {"pos_m": [0.54, -1.35, 0.29], "look_at_m": [0.54, -0.112, 0.29]}


def _camera_world(cfg, oracle: bool = False) -> tuple[CameraTrials, object]:
    scene = camera_world.make_scene(cfg)
    camera, tracker = (OracleCamera(scene), OracleTracker(scene)) if oracle else (scene, None)
    world = CameraTrials(scene, camera, tracker, VisualServoSettings.from_config(cfg), None, scene.place)
    return world, scene


def _same_views(a, b, n: int = 4) -> bool:
    """Both scenes render the same RGB-D frames and put the marker at the same camera-frame point (arm placed and
    moved alike)."""
    rng = np.random.default_rng(3)
    same = True
    for _ in range(n):
        q = a.read_joints() + rng.uniform(-0.3, 0.3, a.n_joints)
        for s in (a, b):
            s.place(q)
        fa, fb = a.capture(), b.capture()
        same &= np.array_equal(fa.rgb, fb.rgb) and np.array_equal(fa.depth, fb.depth)
        same &= np.array_equal(a.world_to_camera(a.marker_world()), b.world_to_camera(b.marker_world()))
    return bool(same)


@pytest.mark.render
@pytest.mark.parametrize(
    ("specs", "overrides"),
    [
        ([{"wrapper": "camera_roll", "roll_deg": 90}], ["camera.roll_deg=90"]),
        (
            [{"wrapper": "camera_roll", "roll_deg": 30}, {"wrapper": "camera_roll", "roll_deg": 60}],
            ["camera.roll_deg=90"],
        ),
        (
            [{"wrapper": "camera_move", **MOVE}],
            [f"camera.pos_m={MOVE['pos_m']}", f"camera.look_at_m={MOVE['look_at_m']}"],
        ),
    ],
)
def test_a_camera_wrapper_renders_what_a_scene_configured_with_it_renders(specs, overrides) -> None:
    cfg = load_config("ur3-planar")
    world, scene = _camera_world(cfg)
    configured = camera_world.make_scene(load_config("ur3-planar", overrides))
    try:
        assert not _same_views(scene, configured, n=1)  # the perturbation changes what the camera sees
        wrapped = perturb(world, specs)
        assert _same_views(scene, configured)
        assert wrapped.unwrapped is world and wrapped.arm is scene  # attributes forward to the wrapped world
        assert isinstance(wrapped, WorldWrapper) and len(specs) == 1 or isinstance(wrapped.world, WorldWrapper)
    finally:
        scene.close()
        configured.close()


@pytest.mark.render
def test_the_oracle_camera_is_moved_with_its_scene() -> None:
    """The held-out protocol's oracle reads the scene's ground truth: it sees the rolled camera."""
    cfg = load_config("ur3-planar")
    world, scene = _camera_world(cfg, oracle=True)
    try:
        before = world.tracker.detect(world.camera.capture()).position_m
        CameraRoll(world, 90.0)
        after = world.tracker.detect(world.camera.capture()).position_m
        # a camera turned +90 deg about its optical axis sees (x, y) as (y, -x)
        np.testing.assert_allclose(after, [before[1], -before[0], before[2]], atol=1e-12)
    finally:
        scene.close()


def test_the_longer_tool_servoes_the_arm_a_config_with_that_link_describes() -> None:
    cfg = load_config("planar2dof", ["training.iterations=300", "training.checkpoint_every=300"])
    model = train(load_settings(cfg)).model
    settings = ServoSettings.from_config(cfg)
    world = KinematicTrials(make_robot(cfg["robot"]), settings)
    wrapped = LongerTool(world, 0.09)
    configured = make_robot(load_config(cfg, ["robot.link_lengths_m=[0.3, 0.39]"])["robot"])
    assert isinstance(wrapped.robot, PlanarArm) and repr(wrapped.robot) == repr(configured)
    assert world.robot.link_lengths_m.tolist() == [0.3, 0.3]  # the wrapped world itself is not changed
    (task,) = trial_pairs(wrapped.robot, 1, 7)
    a = wrapped.trial("dmsnn", DmsnnController(model), task, 0)
    b = KinematicTrials(configured, settings).trial("dmsnn", DmsnnController(model), task, 0)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.steps == b.steps and a.success == b.success


def test_a_wrapper_on_a_world_it_cannot_perturb_is_refused_by_name() -> None:
    robot = PlanarArm([0.3, 0.3], [[0, 90], [0, 120]])
    arm = KinematicArm(np.deg2rad([45.0, 60.0]))
    camera = PlaneCamera(robot, arm)
    cfg = load_config("ur3-planar")
    real_like = CameraTrials(arm, camera, camera, VisualServoSettings.from_config(cfg), None, lambda q: None)
    with pytest.raises(ConfigError, match="'camera_roll' moves a simulated camera.*PlaneCamera"):
        CameraRoll(real_like, 30.0)
    with pytest.raises(ConfigError, match="'camera_move' moves a simulated camera"):
        CameraMove(real_like, **MOVE)
    with pytest.raises(ConfigError, match="'longer_tool' lengthens a planar arm of the kinematic world"):
        LongerTool(real_like, 0.1)
    ur3_world = KinematicTrials(make_robot(load_config("ur3-kinematic")["robot"]), ServoSettings.from_config(cfg))
    with pytest.raises(ConfigError, match="'longer_tool' lengthens a planar arm.*got JointSubset in KinematicTrials"):
        LongerTool(ur3_world, 0.1)
    with pytest.raises(ConfigError, match=r"longer_tool.extra_m must be a finite number in \[-10, 10\], got nan"):
        LongerTool(KinematicTrials(robot, ServoSettings.from_config(cfg)), float("nan"))


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"wrapper": "camera_tilt", "deg": 3}, r"here: a perturbation is a table with wrapper = one of"),
        ("camera.roll_deg=30", r"here: a perturbation is a table"),
        ({"wrapper": "camera_roll"}, r"here: wrapper 'camera_roll' takes exactly the fields \['roll_deg'\]"),
        ({"wrapper": "camera_roll", "roll_deg": True}, r"here: camera_roll.roll_deg must be a finite number"),
        ({"wrapper": "camera_roll", "roll_deg": 361}, r"in \[-360, 360\], got 361"),
        ({"wrapper": "camera_move", "pos_m": [0, 0, 1], "look_at_m": [0, 0, 0]}, r"must not be vertical"),
        ({"wrapper": "camera_move", "pos_m": [0, 0, "a"], "look_at_m": [1, 0, 0]}, r"camera_move.pos_m must be a"),
        ({"wrapper": "longer_tool", "extra_m": 0.1}, r"'longer_tool' needs a planar arm in the kinematic world"),
    ],
)
def test_a_bad_perturbation_names_its_field_and_range(spec, message) -> None:
    with pytest.raises(ConfigError, match=message):
        check_perturbation(spec, load_config("ur3-planar"), "here")
