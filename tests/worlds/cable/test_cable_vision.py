"""The cable's camera and centre-line extraction: the image agrees with the ground truth; broken views are refused."""

import cv2
import numpy as np
import pytest

from dmsnn.errors import SensorError
from dmsnn.worlds.cable import (
    SHIPPED,
    SOFT,
    CableCamera,
    CablePlant,
    ContourError,
    FourierFeatures,
    OrthoGeometry,
    VisionSensor,
    contour_rms_m,
    extract_centerline,
    resample_by_arc_length,
)


@pytest.fixture(scope="module")
def seen():
    plant = CablePlant(SHIPPED)
    camera = CableCamera(plant)
    yield plant, camera
    camera.close()


def _extract(plant, image):
    return extract_centerline(image, OrthoGeometry.of(plant.spec), plant.spec.radius_m, plant.spec.length_m, 41)


def test_pixels_and_metres_round_trip():
    g = OrthoGeometry.of(SHIPPED)
    xz = np.array([[0.0, 0.0], [0.123, -0.045]])
    np.testing.assert_allclose(g.to_m(g.to_px(xz)), xz)
    # the image centre (between the middle pixels) is the camera's centre
    np.testing.assert_allclose(g.to_m(np.array([g.width / 2 - 0.5, g.height / 2 - 0.5])), g.center_m)


@pytest.mark.render
@pytest.mark.parametrize("spec", [SHIPPED, SOFT], ids=["shipped", "soft"])
def test_centerline_matches_the_truth_within_half_a_mm(spec):
    """Over several poses: < 0.5 mm RMS and < 1.2 mm at worst, arc-length matched (1 px = 1 mm here)."""
    plant = CablePlant(spec)
    camera = CableCamera(plant)
    rng = np.random.default_rng(3)
    for pose in [np.array(spec.home), *(rng.uniform(plant.lo, plant.hi) for _ in range(4))]:
        plant.reset(pose)
        seen = _extract(plant, camera.render())
        truth = resample_by_arc_length(plant.centerline_m(), 41)
        assert contour_rms_m(seen, truth) < 0.5e-3
        assert np.linalg.norm(seen - truth, axis=1).max() < 1.2e-3
    camera.close()


@pytest.mark.render
def test_the_image_is_flat_red_on_black(seen):
    plant, camera = seen
    plant.reset()
    image = camera.render()
    assert image.shape == (SHIPPED.image_height_px, SHIPPED.image_width_px, 3) and image.dtype == np.uint8
    u, v = np.round(camera.geometry.to_px(plant.centerline_m()[10])).astype(int)
    assert image[v, u, 0] > 150 and image[v, u, 1:].max() < 90


@pytest.mark.render
def test_a_blank_image_is_refused(seen):
    plant, _ = seen
    with pytest.raises(ContourError, match="nothing seen") as info:
        _extract(plant, np.zeros((SHIPPED.image_height_px, SHIPPED.image_width_px, 3), np.uint8))
    assert isinstance(info.value, SensorError) and info.value.reason.startswith("nothing seen")


@pytest.mark.render
def test_a_cable_cut_in_two_is_refused(seen):
    plant, camera = seen
    plant.reset()
    image = camera.render().copy()
    u = int(camera.geometry.to_px(plant.centerline_m()[10])[0])
    image[:, u - 3 : u + 3] = 0
    with pytest.raises(ContourError, match="2 pieces"):
        _extract(plant, image)


@pytest.mark.render
def test_a_cable_at_the_border_is_refused(seen):
    plant, camera = seen
    plant.reset()
    image = camera.render().copy()
    u, v = np.round(camera.geometry.to_px(plant.centerline_m()[-1])).astype(int)
    cv2.line(image, (int(u), int(v)), (image.shape[1] - 1, int(v)), (220, 40, 30), 5)
    with pytest.raises(ContourError, match="border"):
        _extract(plant, image)


@pytest.mark.render
def test_a_cable_away_from_the_clamp_is_refused(seen):
    plant, camera = seen
    plant.reset()
    image = camera.render()
    moved = np.zeros_like(image)
    moved[:, 40:] = image[:, :-40]  # the whole cable shifted 40 px to the right
    with pytest.raises(ContourError, match="clamp"):
        _extract(plant, moved)


@pytest.mark.render
def test_a_wrong_image_is_refused(seen):
    plant, _ = seen
    with pytest.raises(SensorError, match="uint8"):
        _extract(plant, np.zeros((10, 10), np.float32))


@pytest.mark.render
def test_the_vision_sensor_reads_points_and_features(seen):
    plant, _ = seen
    plant.reset()
    sensor = VisionSensor(plant, FourierFeatures(2))
    reading = sensor.read()
    assert reading.points_m.shape == (41, 2) and reading.features.shape == (6,)
    np.testing.assert_allclose(reading.points_m[0], [0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(reading.points_m[-1], plant.pose[:2], atol=1.5e-3)
    sensor.close()
