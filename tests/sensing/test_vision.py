"""Tests for the camera model, the colour-marker tracker and the filter, against MuJoCo ground truth.

Ground truth: MuJoCo's marker site seen through the camera (``world_to_camera``, cross-checked
against MuJoCo's own camera pose), ray-sphere intersections computed here, synthetic images
with a drawn disc, and the filter recursion worked by hand.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
import cv2  # noqa: E402

from dmsnn.config import load_config  # noqa: E402
from dmsnn.robots import arm_file_of, make_robot  # noqa: E402
from dmsnn.sensing.camera import CameraIntrinsics, Frame  # noqa: E402
from dmsnn.sensing.tracker import FirstOrderFilter, MarkerLost, MarkerTracker, Observation  # noqa: E402
from dmsnn.worlds.camera.rendered_arm import MujocoCameraArm  # noqa: E402

PRESETS = ["ur3-planar", "ur3-spatial"]
MARKER_RGB = (13, 217, 26)  # the MJCF marker colour 0.05 0.85 0.1, in 0..255
RADIUS = 0.02
FRAME_DT = 0.04  # 25 Hz, the babbling sample rate


def _sim(preset: str, depth_noise_m: float = 0.0, seed: int = 0, **camera_changes) -> tuple[MujocoCameraArm, dict]:
    cfg = load_config(preset)
    cam = dict(cfg["camera"], depth_noise_m=depth_noise_m, **camera_changes)
    return MujocoCameraArm(arm_file_of(make_robot(cfg["robot"])), cam, rng=np.random.default_rng(seed)), cfg


@pytest.fixture(scope="module", params=PRESETS)
def sim(request):
    s, cfg = _sim(request.param)
    yield s, cfg
    s.close()


def _truth(s: MujocoCameraArm) -> tuple[np.ndarray, np.ndarray]:
    p_cam = s.world_to_camera(s.marker_world())
    return p_cam, s.intrinsics.project(p_cam)


def babble(s: MujocoCameraArm, cfg: dict, rng: np.random.Generator, n_frames: int = 100):
    """Babbling-like motion of the preset's controlled joints; yields (frame, true p_cam, true uv) every 40 ms."""
    lo, hi = np.deg2rad(np.asarray(cfg["robot"]["joint_ranges_deg"], float)).T
    kappa_range = cfg["training"]["babbling"]["kappa_range_rad_s"]
    s.place(rng.uniform(lo, hi))
    target, kappa = rng.uniform(lo, hi), rng.uniform(*kappa_range)
    for _ in range(n_frames):
        qa = s.read_joints()
        if np.linalg.norm(target - qa) < 0.05:
            target, kappa = rng.uniform(lo, hi), rng.uniform(*kappa_range)
        s.send_velocity(kappa * (target - qa) / np.linalg.norm(target - qa))
        s.wait(FRAME_DT)
        qa = s.read_joints()
        assert np.all((qa >= lo - 0.01) & (qa <= hi + 0.01)), "babbling left the preset's joint ranges"
        p_cam, uv = _truth(s)
        yield s.capture(), p_cam, uv
    s.stop()


def _errors(s, cfg, rng, n_frames=100):
    tracker = MarkerTracker.from_config(cfg["vision"])
    px, mm = [], []
    for frame, p_cam, uv in babble(s, cfg, rng, n_frames):
        obs = tracker.detect(frame)  # must never be lost in the preset's workspace
        px.append(np.hypot(obs.u - uv[0], obs.v - uv[1]))
        mm.append(1e3 * np.linalg.norm(obs.position_m - p_cam))
    return np.array(px), np.array(mm)


@pytest.mark.render
# ----------------------------------------------------------------------------------------
# acceptance: tracker vs MuJoCo ground truth over babbling
# ----------------------------------------------------------------------------------------
def test_tracker_matches_ground_truth_over_babbling(sim):
    s, cfg = sim
    assert s.depth_noise_m == 0.0
    px, mm = _errors(s, cfg, np.random.default_rng(11))
    assert px.size == 100
    # measured: max 0.33-0.54 px and 0.7-1.1 mm (planar), 0.29-0.43 px and 0.4-0.6 mm (spatial) over seeds 0-5
    assert px.max() <= 1.0, f"centroid error {px.max():.3f} px"
    assert mm.max() <= 2.0, f"3-D error {mm.max():.3f} mm"


@pytest.mark.render
@pytest.mark.parametrize("preset", PRESETS)
def test_depth_noise_keeps_3d_error_small(preset):
    s, cfg = _sim(preset, depth_noise_m=0.002, seed=3)
    try:
        px, mm = _errors(s, cfg, np.random.default_rng(12), n_frames=60)
    finally:
        s.close()
    assert px.max() <= 1.0  # noise is on depth only
    assert mm.mean() < 5.0, f"mean 3-D error {mm.mean():.2f} mm with 2 mm depth noise"  # measured ~0.8-0.9 mm


@pytest.mark.render
def test_depth_noise_is_applied():
    s, _ = _sim("ur3-planar", depth_noise_m=0.002, seed=4)
    try:
        a, b = s.capture().depth, s.capture().depth
    finally:
        s.close()
    diff = (a - b)[(a > 0) & (b > 0)]
    # difference of two independent N(0, 2 mm) draws: std 2.83 mm
    assert np.std(diff) == pytest.approx(0.002 * np.sqrt(2), rel=0.05)


# ----------------------------------------------------------------------------------------
# camera geometry
# ----------------------------------------------------------------------------------------
def test_intrinsics_hand_values():
    k = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)
    # u = 615 * 0.1 / 1 + 319.5 = 381.0; v = 615 * -0.05 / 1 + 239.5 = 208.75
    np.testing.assert_allclose(k.project(np.array([0.1, -0.05, 1.0])), [381.0, 208.75])
    # at 2 m the same pixel is twice as far out: x = (381 - 319.5) * 2 / 615 = 0.2
    np.testing.assert_allclose(k.back_project(381.0, 208.75, 2.0), [0.2, -0.1, 2.0])


def test_project_back_project_round_trip():
    rng = np.random.default_rng(20)
    k = CameraIntrinsics(640, 480, 615.0, 600.0, 321.3, 238.7)
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 500), rng.uniform(-0.4, 0.4, 500), rng.uniform(0.2, 3.0, 500)])
    uv = k.project(pts)
    assert uv.shape == (500, 2)
    back = np.array([k.back_project(u, v, z) for (u, v), z in zip(uv, pts[:, 2])])
    np.testing.assert_allclose(back, pts, atol=1e-12)
    for u, v, z in zip(rng.uniform(0, 639, 50), rng.uniform(0, 479, 50), rng.uniform(0.2, 3, 50)):
        np.testing.assert_allclose(k.project(k.back_project(u, v, z)), [u, v], atol=1e-9)


@pytest.mark.render
def test_world_to_camera_matches_mujoco_camera(sim):
    s, cfg = sim
    cam = cfg["camera"]
    # MuJoCo's camera frame (x right, y up, looking along -z) -> OpenCV (x right, y down, along +z)
    pos, mat = s.data.cam("d415").xpos, s.data.cam("d415").xmat.reshape(3, 3)
    np.testing.assert_allclose(pos, cam["pos_m"], atol=1e-12)
    rng = np.random.default_rng(21)
    for p in rng.uniform(-1, 1, size=(20, 3)):
        mj = mat.T @ (p - pos)
        np.testing.assert_allclose(s.world_to_camera(p), [mj[0], -mj[1], -mj[2]], atol=1e-9)
    # the look-at point is on the optical axis, at its distance from the camera
    look = np.asarray(cam["look_at_m"], float)
    p = s.world_to_camera(look)
    np.testing.assert_allclose(p, [0, 0, np.linalg.norm(look - pos)], atol=1e-9)
    np.testing.assert_allclose(s.intrinsics.project(p), [(cam["width"] - 1) / 2, (cam["height"] - 1) / 2])
    # the fovy MuJoCo renders with gives fy = focal_px
    fovy = np.deg2rad(s.model.cam_fovy[0])
    assert cam["height"] / 2 / np.tan(fovy / 2) == pytest.approx(cam["focal_px"], rel=1e-9)


def _front_depth(k: CameraIntrinsics, u: float, v: float, center: np.ndarray, r: float) -> float:
    """z of the first point where the ray through pixel (u, v) meets the sphere (centre, r): smallest t of |t d
    - c| = r."""
    d = np.array([(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0])
    a, b, c = d @ d, -2 * d @ center, center @ center - r * r
    disc = b * b - 4 * a * c
    assert disc > 0, "the ray misses the sphere"
    return float((-b - np.sqrt(disc)) / (2 * a))  # d_z = 1, so t is the depth


@pytest.mark.render
def test_depth_at_centroid_is_sphere_front(sim):
    s, cfg = sim
    k = s.intrinsics
    tracker = MarkerTracker.from_config(cfg["vision"])
    errs = []
    for frame, p_cam, _uv in babble(s, cfg, np.random.default_rng(22), n_frames=25):
        obs = tracker.detect(frame)
        iu, iv = int(round(obs.u)), int(round(obs.v))
        z_truth = _front_depth(k, iu, iv, p_cam, RADIUS)
        errs.append(abs(float(frame.depth[iv, iu]) - z_truth))
        # and the front is about r nearer than the centre
        assert p_cam[2] - z_truth == pytest.approx(RADIUS, abs=2e-3)
    assert max(errs) < 1e-3, f"depth vs sphere front: max {1e3 * max(errs):.3f} mm"


@pytest.mark.render
def test_frame_contents(sim):
    s, _ = sim
    f = s.capture()
    k = s.intrinsics
    assert f.rgb.shape == (k.height, k.width, 3) and f.rgb.dtype == np.uint8
    assert f.depth.shape == (k.height, k.width) and f.depth.dtype == np.float32
    assert f.intrinsics == k
    assert f.time_s == s.time_s


# ----------------------------------------------------------------------------------------
# synthetic frames: the tracker pipeline alone
# ----------------------------------------------------------------------------------------
K = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)


def _disc_frame(center=(300, 200), radius=10, depth=1.0, rgb=MARKER_RGB) -> Frame:
    img = np.full((480, 640, 3), 90, np.uint8)
    cv2.circle(img, center, radius, rgb, thickness=-1, lineType=cv2.LINE_8)
    return Frame(img, np.full((480, 640), depth, np.float32), K, 0.0)


def test_tracker_on_a_drawn_disc():
    frame = _disc_frame()
    drawn = int(np.all(frame.rgb == MARKER_RGB, axis=-1).sum())  # 317 px for r = 10
    obs = MarkerTracker().detect(frame)
    assert isinstance(obs, Observation)
    # a symmetric disc: the centroid is its centre
    assert obs.u == pytest.approx(300.0, abs=1e-9)
    assert obs.v == pytest.approx(200.0, abs=1e-9)
    # the blur spreads the colour by at most about one pixel ring (2 pi r ~ 63 px): measured 373 px
    assert drawn <= obs.area_px <= drawn + 2 * np.pi * 10 * 1.5
    # depth 1 m seen + r along the viewing ray's z: cos = 1 / sqrt(1 + (-19.5/615)^2 + (-39.5/615)^2)
    cos_ray = 1.0 / np.sqrt(1.0 + (19.5 / 615) ** 2 + (39.5 / 615) ** 2)
    z = 1.0 + 0.02 * cos_ray
    assert obs.depth_m == pytest.approx(z, abs=1e-7)
    np.testing.assert_allclose(obs.position_m, [-19.5 * z / 615, -39.5 * z / 615, z], atol=1e-7)


def test_tracker_picks_the_largest_blob():
    f = _disc_frame(center=(500, 100), radius=15)
    cv2.circle(f.rgb, (100, 400), 6, MARKER_RGB, thickness=-1)
    obs = MarkerTracker().detect(f)
    assert (obs.u, obs.v) == (pytest.approx(500.0), pytest.approx(100.0))


# ----------------------------------------------------------------------------------------
# lost marker
# ----------------------------------------------------------------------------------------
def test_blank_frame_raises_marker_lost():
    blank = Frame(np.zeros((480, 640, 3), np.uint8), np.ones((480, 640), np.float32), K, 0.0)
    with pytest.raises(MarkerLost, match="marker not found"):
        MarkerTracker().detect(blank)


def test_other_colour_raises_marker_lost():
    with pytest.raises(MarkerLost, match="marker not found"):
        MarkerTracker().detect(_disc_frame(rgb=(220, 30, 30)))  # a red disc


@pytest.mark.render
@pytest.mark.parametrize("preset", PRESETS)
def test_camera_looking_away_raises_marker_lost(preset):
    cfg = load_config(preset)
    pos = np.asarray(cfg["camera"]["pos_m"], float)
    away = pos - (np.asarray(cfg["camera"]["look_at_m"], float) - pos)  # turned round, back to the robot
    s, _ = _sim(preset, look_at_m=away.tolist())
    try:
        assert s.world_to_camera(s.marker_world())[2] < 0  # the marker is behind the camera
        frame = s.capture()
    finally:
        s.close()
    with pytest.raises(MarkerLost, match="marker not found"):
        MarkerTracker.from_config(cfg["vision"]).detect(frame)


def test_small_blob_raises_marker_lost():
    # a radius-1 disc (5 px drawn, 5 px after blur and morphology) is below the default 20 px
    with pytest.raises(MarkerLost, match=r"marker blob of 5 px is below min_area_px = 20"):
        MarkerTracker().detect(_disc_frame(radius=1))
    # radius 2: 13 px drawn, 21 px after the blur spreads it; lost with min_area_px = 30
    with pytest.raises(MarkerLost, match="below min_area_px = 30"):
        MarkerTracker(min_area_px=30.0).detect(_disc_frame(radius=2))


@pytest.mark.render
def test_rendered_blob_below_min_area_raises_marker_lost(sim):
    s, cfg = sim
    frame = next(babble(s, cfg, np.random.default_rng(23), n_frames=1))[0]
    tracker = MarkerTracker.from_config(cfg["vision"])
    area = tracker.detect(frame).area_px
    assert area > 100  # the 2 cm sphere at about 1 m
    with pytest.raises(MarkerLost, match=r"below min_area_px"):
        MarkerTracker.from_config(dict(cfg["vision"], min_area_px=area + 1)).detect(frame)
    tracker_ok = MarkerTracker.from_config(dict(cfg["vision"], min_area_px=area))
    assert tracker_ok.detect(frame).area_px == area


def test_no_depth_under_the_marker_raises_marker_lost():
    for bad in (0.0, np.nan):
        with pytest.raises(MarkerLost, match="no valid depth"):
            MarkerTracker().detect(_disc_frame(depth=bad))


def test_marker_lost_is_a_sensor_value_error():
    from dmsnn.errors import SensorError

    assert issubclass(MarkerLost, SensorError) and issubclass(MarkerLost, ValueError)


# ----------------------------------------------------------------------------------------
# first-order filter
# ----------------------------------------------------------------------------------------
def test_filter_recursion_by_hand():
    f = FirstOrderFilter(0.5)
    # first sample initialises; then s_f <- s_f - 0.5 (s_f - s)
    assert f(np.array([2.0, -4.0])).tolist() == [2.0, -4.0]
    assert f(np.array([4.0, 0.0])).tolist() == [3.0, -2.0]  # 2 - 0.5*(2-4), -4 - 0.5*(-4-0)
    assert f(np.array([0.0, 0.0])).tolist() == [1.5, -1.0]  # 3 - 0.5*3, -2 - 0.5*(-2)
    g = FirstOrderFilter(0.25)
    g.reset([0.0])
    assert g([8.0]).tolist() == [2.0]  # 0 - 0.25*(0-8)
    assert g([8.0]).tolist() == [3.5]  # 2 - 0.25*(2-8)


def test_filter_step_response_converges():
    lam = 0.3
    f = FirstOrderFilter(lam)
    f.reset(np.zeros(3))
    step = np.array([1.0, -2.0, 0.5])
    for n in range(1, 61):
        out = f(step)
        # closed form: s_f(n) = (1 - (1 - lam)^n) * step
        np.testing.assert_allclose(out, (1 - (1 - lam) ** n) * step, rtol=1e-12)
    np.testing.assert_allclose(out, step, atol=1e-8)


def test_filter_lambda_one_is_no_filtering_and_output_is_a_copy():
    f = FirstOrderFilter(1.0)
    for x in ([1.0, 2.0], [5.0, -1.0], [0.0, 3.0]):
        assert f(np.array(x)).tolist() == x
    out = f(np.array([7.0, 7.0]))
    out[:] = 0
    assert f.state.tolist() == [7.0, 7.0]
    f.reset()
    assert f.state is None
    assert f(np.array([9.0, 1.0])).tolist() == [9.0, 1.0]


@pytest.mark.parametrize("lam", [0.0, -0.1, 1.0001, 2.0, float("nan")])
def test_filter_lambda_out_of_range_raises(lam):
    with pytest.raises(ValueError, match="filter_lambda"):
        FirstOrderFilter(lam)


@pytest.mark.render
@pytest.mark.parametrize("offset", [[0.0, 0.0, 0.02], [0.01, -0.005, 0.06]])
def test_marker_sits_at_the_kinematic_tool_point(offset):
    """robot.tool_offset_m moves the rendered marker exactly where the kinematic model puts the tool point."""
    cfg = load_config("ur3-spatial", [f"robot.tool_offset_m={offset}"])
    robot = make_robot(cfg["robot"])
    s = MujocoCameraArm(arm_file_of(robot), cfg["camera"])
    try:
        rng = np.random.default_rng(4)
        for q in robot.sample_joints(rng, 5):
            s.place(q)
            np.testing.assert_allclose(s.marker_world(), robot.fk(q), atol=1e-9)
    finally:
        s.close()
