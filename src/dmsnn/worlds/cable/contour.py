"""The cable's centre line from an RGB image: colour threshold, then a walk along the tube from the clamp.

The mask is the cable's red (:data:`CABLE_RGB_LOW` .. :data:`CABLE_RGB_HIGH`). It must be one piece, clear of the
image border, starting at the clamp. A coarse walk starts at the clamp (its pixel is known from the camera's
calibration), steps :data:`STEP_RADII` cable radii ahead (turning as much as the last step turned), and moves each new
point to the centroid of the mask across the tube (a profile along the normal): ordered from the clamp by
construction. Where the profile empties the tube has ended; the exact end is found along the last direction, and the
tip lies one cable radius before it (the last capsule's round cap). A second pass then centres points every
:data:`FINE_PX` along the walk, averages :data:`SMOOTH_POINTS` neighbours, and the result is resampled to equal
arc-length steps. Against the simulator's centre line: 0.2 mm RMS, 0.5 mm at worst (1 px = 1 mm).

The walk, the end search and the centring are Numba loops over the uint8 mask, reading 0 outside the cable's
bounding box (so no sample can leave the image and no padded copy is made): the walk's steps, one profile of a
few dozen samples each, cost ~55 us each as NumPy calls on tiny arrays (overhead, not work). Compiled on the first
call on a machine (cached beside the module, ``cache=True``), then under 1 ms for the whole centre line on one
core (docs/shape.md, "Time per servo step")."""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit

from ...errors import SensorError
from .camera import OrthoGeometry
from .geometry import arc_length, resample_by_arc_length

CABLE_RGB_LOW = (150, 0, 0)
CABLE_RGB_HIGH = (255, 90, 90)
MIN_PIECE_PX = 8  # smaller specks are noise, not a piece of cable
STEP_RADII = 3.0  # the walk's step, in cable radii: with the turn predicted, bends of 6 radii stay in the profile
SMOOTH_POINTS = 3  # centred points averaged along the curve: 0.48 -> 0.31 mm worst error of a point feature
FINE_PX = 1.0  # arc-length spacing of the centred points (px)


class ContourError(SensorError):
    """The cable's contour is lost or broken: ``reason`` says how (nothing seen, in pieces, at the border, ...)."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"cable contour: {reason}")
        self.reason = reason


def cable_mask(image: np.ndarray) -> np.ndarray:
    """The cable's pixels of an RGB image (H, W, 3) uint8: a uint8 mask, 1 on the cable."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise SensorError(f"image must be (H, W, 3) uint8 RGB; got shape {img.shape}, dtype {img.dtype}")
    return (cv2.inRange(img, CABLE_RGB_LOW, CABLE_RGB_HIGH) > 0).astype(np.uint8)


def _check_mask(mask: np.ndarray) -> tuple[int, int, int, int]:
    """The bounding box (x, y, w, h) of the one piece of cable in ``mask``; ContourError if there is not one piece
    clear of the border."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0:
        raise ContourError("nothing seen (no cable-coloured pixels)")
    # the labels alone, and their areas counted here: connectedComponentsWithStats takes five times as long
    inside = mask[y : y + h, x : x + w]
    n_labels, labels = cv2.connectedComponents(inside, connectivity=8)
    areas = [cv2.countNonZero(inside)] if n_labels == 2 else np.bincount(labels.ravel())[1:]  # 2: one label
    pieces = int(np.sum(np.asarray(areas) >= MIN_PIECE_PX))
    if pieces == 0:
        raise ContourError("nothing seen (no cable-coloured pixels)")
    if pieces > 1:
        raise ContourError(f"the cable is seen in {pieces} pieces (occluded or cut)")
    if x == 0 or y == 0 or x + w == mask.shape[1] or y + h == mask.shape[0]:
        raise ContourError("the cable touches the image border (it leaves the image)")
    return x, y, w, h


WALK_ENDED = 0  # _walk's status: the profile emptied (the tube ended)
WALK_LOOPED = 1  # it took max_steps steps without the profile emptying


@njit(cache=True, inline="always")
def _pixel(mask: np.ndarray, box: tuple[int, int, int, int], u: int, v: int) -> float:
    """``mask`` (0 or 1) at column ``u``, row ``v``; 0 outside the cable's ``box`` (x, y, w, h)."""
    x, y, w, h = box
    if u < x or u >= x + w or v < y or v >= y + h:
        return 0.0
    return float(mask[v, u])


@njit(cache=True, inline="always")
def _bilinear(mask: np.ndarray, box: tuple[int, int, int, int], u: float, v: float) -> float:
    """``mask`` at pixel coordinates (``u`` column, ``v`` row), bilinear; 0 outside ``box``, where there is no
    cable (:func:`_check_mask`), so that a sample may lie anywhere."""
    u0, v0 = int(np.floor(u)), int(np.floor(v))
    fu, fv = u - u0, v - v0
    x, y, w, h = box
    if x <= u0 < x + w - 1 and y <= v0 < y + h - 1:  # the four pixels inside the box: no check for each
        p00, p01 = float(mask[v0, u0]), float(mask[v0, u0 + 1])
        p10, p11 = float(mask[v0 + 1, u0]), float(mask[v0 + 1, u0 + 1])
    else:
        p00, p01 = _pixel(mask, box, u0, v0), _pixel(mask, box, u0 + 1, v0)
        p10, p11 = _pixel(mask, box, u0, v0 + 1), _pixel(mask, box, u0 + 1, v0 + 1)
    top = p00 * (1 - fu) + p01 * fu
    bottom = p10 * (1 - fu) + p11 * fu
    return top * (1 - fv) + bottom * fv


@njit(cache=True, inline="always")
def _centre_across(
    mask: np.ndarray, box: tuple[int, int, int, int], u: float, v: float, nu: float, nv: float, offsets: np.ndarray
) -> tuple[float, float, float]:
    """The mask's centroid across the tube at (``u``, ``v``) along the normal (``nu``, ``nv``), px, and the mask's
    mass (its width, px) there: samples at ``offsets`` px along the normal."""
    mass = 0.0
    moment = 0.0
    for k in range(offsets.size):
        sample = _bilinear(mask, box, u + offsets[k] * nu, v + offsets[k] * nv)
        mass += sample
        moment += sample * offsets[k]
    shift = moment / max(mass, 1e-9)
    return u + shift * nu, v + shift * nv, mass


@njit(cache=True)
def _centre_inner(
    mask: np.ndarray, box: tuple[int, int, int, int], line: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """The inner points of the polyline ``line`` (K, 2) moved by :func:`_centre_across` along their normals, the
    tangents being central differences: (K - 2, 2)."""
    centres = np.empty((line.shape[0] - 2, 2))
    for i in range(1, line.shape[0] - 1):
        t0, t1 = line[i + 1, 0] - line[i - 1, 0], line[i + 1, 1] - line[i - 1, 1]
        norm = np.sqrt(t0 * t0 + t1 * t1)
        t0, t1 = t0 / norm, t1 / norm
        u, v, _ = _centre_across(mask, box, line[i, 0], line[i, 1], -t1, t0, offsets)
        centres[i - 1, 0], centres[i - 1, 1] = u, v
    return centres


@njit(cache=True)
def _walk(
    mask: np.ndarray,
    box: tuple[int, int, int, int],
    start: np.ndarray,
    direction: np.ndarray,
    step: float,
    offsets: np.ndarray,
    max_steps: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The coarse walk from ``start`` (px) leaving along the unit vector ``direction``: its points (K, 2) from
    ``start``, its last direction and a status (:data:`WALK_ENDED` or :data:`WALK_LOOPED`).

    Each step goes ``step`` px ahead, turning as much as the last step turned, and moves there to the centroid
    across the tube; the walk ends where the profile's mass falls under half a pixel."""
    points = np.empty((max_steps + 1, 2))
    points[0, 0], points[0, 1] = start[0], start[1]
    d0, d1 = direction[0], direction[1]
    turn = 0.0  # the last step's change of direction (rad): the next step is predicted to turn as much
    n = 1
    for _ in range(max_steps):
        c, s = np.cos(turn), np.sin(turn)
        a0, a1 = c * d0 - s * d1, s * d0 + c * d1
        u, v, mass = _centre_across(
            mask, box, points[n - 1, 0] + step * a0, points[n - 1, 1] + step * a1, -a1, a0, offsets
        )
        if mass < 0.5:
            return points[:n], np.array([d0, d1]), WALK_ENDED
        e0, e1 = u - points[n - 1, 0], v - points[n - 1, 1]
        norm = np.hypot(e0, e1)
        e0, e1 = e0 / norm, e1 / norm
        turn = np.arctan2(d0 * e1 - d1 * e0, d0 * e0 + d1 * e1) if n > 1 else 0.0
        d0, d1 = e0, e1
        points[n, 0], points[n, 1] = u, v
        n += 1
    return points[:n], np.array([d0, d1]), WALK_LOOPED


@njit(cache=True)
def _mask_end(
    mask: np.ndarray, box: tuple[int, int, int, int], point: np.ndarray, direction: np.ndarray, distances: np.ndarray
) -> np.ndarray:
    """The first point at ``distances`` (px, increasing) from ``point`` along ``direction`` where the mask is under
    one half; the last of them if there is none."""
    for t in distances:
        u, v = point[0] + t * direction[0], point[1] + t * direction[1]
        if _bilinear(mask, box, u, v) < 0.5:
            return np.array([u, v])
    return point + distances[-1] * direction


def _smooth(points: np.ndarray, width: int) -> np.ndarray:
    """A moving average of ``width`` points along the curve (fewer at its ends): the centres' pixel noise is
    independent from point to point, the curve's bend is not."""
    if width <= 1 or len(points) < width:
        return points
    kernel = np.ones(width)
    counts = np.convolve(np.ones(len(points)), kernel, mode="same")
    return np.column_stack([np.convolve(points[:, k], kernel, mode="same") / counts for k in range(2)])


def extract_centerline(
    image: np.ndarray,
    geometry: OrthoGeometry,
    radius_m: float,
    length_m: float,
    n_points: int = 41,
    clamp_m: tuple[float, float] = (0.0, 0.0),
    clamp_direction: tuple[float, float] = (1.0, 0.0),
) -> np.ndarray:
    """The cable's centre line (n_points, 2) in m, equally spaced in arc length from the clamp at ``clamp_m``
    (leaving it along ``clamp_direction``); ContourError naming why it cannot be seen whole.

    A coarse walk (steps of STEP_RADII radii) finds and orders the tube; a second pass then centres points every
    FINE_PX of arc length along it."""
    mask = cable_mask(image)
    box = _check_mask(mask)
    r_px = radius_m * geometry.pixels_per_m
    step = STEP_RADII * r_px
    offsets = np.arange(-np.ceil(3 * r_px), np.ceil(3 * r_px) + 1)
    p = geometry.to_px(np.asarray(clamp_m, dtype=float))
    if not (0 <= p[0] < mask.shape[1] and 0 <= p[1] < mask.shape[0]):
        raise ContourError("the clamp lies outside the image")
    d = np.array([clamp_direction[0], -clamp_direction[1]], dtype=float)  # rows grow downwards
    d /= np.linalg.norm(d)
    max_steps = int(3 * length_m * geometry.pixels_per_m / step) + 10
    points, d, status = _walk(mask, box, p, d, step, offsets, max_steps)
    if status == WALK_LOOPED:
        raise ContourError(f"the walk along the cable did not end within {max_steps} steps (a loop?)")
    if len(points) < 3:
        raise ContourError("the cable does not start at the clamp")
    # the mask's end along the last direction, to a quarter pixel
    end = _mask_end(mask, box, points[-1], d, np.arange(0.0, step + 2 * r_px, 0.25))
    coarse = np.vstack([points, end])
    # centre points every FINE_PX of arc length (the clamp itself is known), then the tip one radius before the end
    n_fine = max(int(arc_length(coarse)[-1] / FINE_PX), 3)
    fine = resample_by_arc_length(coarse, n_fine)
    centred = _centre_inner(mask, box, fine, offsets)
    walk = np.vstack([fine[:1], _smooth(centred, SMOOTH_POINTS), fine[-1:]])
    s = arc_length(walk)
    tip_s = s[-1] - r_px
    k = int(np.searchsorted(s, tip_s))
    frac = (tip_s - s[k - 1]) / (s[k] - s[k - 1])
    tip = walk[k - 1] + frac * (walk[k] - walk[k - 1])
    curve_px = np.vstack([walk[:k], tip])
    return resample_by_arc_length(geometry.to_m(curve_px), n_points)
