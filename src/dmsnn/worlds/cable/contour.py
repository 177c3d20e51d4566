"""The cable's centre line from an RGB image: colour threshold, then a walk along the tube from the clamp.

The mask is the cable's red (:data:`CABLE_RGB_LOW` .. :data:`CABLE_RGB_HIGH`). It must be one piece, clear of the
image border, starting at the clamp. A coarse walk starts at the clamp (its pixel is known from the camera's
calibration), steps :data:`STEP_RADII` cable radii ahead (turning as much as the last step turned), and moves each new
point to the centroid of the mask across the tube (a profile along the normal): ordered from the clamp by
construction. Where the profile empties the tube has ended; the exact end is found along the last direction, and the
tip lies one cable radius before it (the last capsule's round cap). One vectorised pass then centres points every
:data:`FINE_PX` along the walk, averages :data:`SMOOTH_POINTS` neighbours, and the result is resampled to equal
arc-length steps. Against the simulator's centre line: 0.2 mm RMS, 0.5 mm at worst (1 px = 1 mm)."""

from __future__ import annotations

import cv2
import numpy as np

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
    _, _, stats, _ = cv2.connectedComponentsWithStats(mask[y : y + h, x : x + w], connectivity=8)
    pieces = int(np.sum(stats[1:, cv2.CC_STAT_AREA] >= MIN_PIECE_PX))
    if pieces == 0:
        raise ContourError("nothing seen (no cable-coloured pixels)")
    if pieces > 1:
        raise ContourError(f"the cable is seen in {pieces} pieces (occluded or cut)")
    if x == 0 or y == 0 or x + w == mask.shape[1] or y + h == mask.shape[0]:
        raise ContourError("the cable touches the image border (it leaves the image)")
    return x, y, w, h


def _bilinear(img: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """``img`` at pixel coordinates ``uv`` (..., 2) as (column, row), bilinear; ``img`` is padded by the caller so
    that every sample lies inside."""
    u0, v0 = np.floor(uv[..., 0]).astype(int), np.floor(uv[..., 1]).astype(int)
    fu, fv = uv[..., 0] - u0, uv[..., 1] - v0
    top = img[v0, u0] * (1 - fu) + img[v0, u0 + 1] * fu
    bottom = img[v0 + 1, u0] * (1 - fu) + img[v0 + 1, u0 + 1] * fu
    return top * (1 - fv) + bottom * fv


def _profile_centres(maskf: np.ndarray, points: np.ndarray, normals: np.ndarray, offsets: np.ndarray):
    """The mask's centroid across the tube at each of ``points`` (K, 2) along its ``normals`` (K, 2), px, and the
    mask's mass (its width, px) there."""
    samples = _bilinear(maskf, points[:, None, :] + offsets[None, :, None] * normals[:, None, :])
    mass = samples.sum(axis=1)
    shift = samples @ offsets / np.maximum(mass, 1e-9)
    return points + shift[:, None] * normals, mass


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

    A coarse walk (steps of STEP_RADII radii) finds and orders the tube; one vectorised pass then centres points
    every FINE_PX of arc length along it."""
    mask = cable_mask(image)
    x, y, w, h = _check_mask(mask)
    r_px = radius_m * geometry.pixels_per_m
    step = STEP_RADII * r_px
    offsets = np.arange(-np.ceil(3 * r_px), np.ceil(3 * r_px) + 1)
    p = geometry.to_px(np.asarray(clamp_m, dtype=float))
    if not (0 <= p[0] < mask.shape[1] and 0 <= p[1] < mask.shape[0]):
        raise ContourError("the clamp lies outside the image")
    # the cable's box in a frame of zeros wide enough that no sample leaves it; coordinates shift by `origin`
    pad = int(np.ceil(4 * r_px + 2 * step)) + 2
    origin = np.array([x - pad, y - pad], dtype=float)
    maskf = np.zeros((h + 2 * pad, w + 2 * pad))
    maskf[pad : pad + h, pad : pad + w] = mask[y : y + h, x : x + w]
    p = p - origin
    if not (0 <= p[0] < maskf.shape[1] - 1 and 0 <= p[1] < maskf.shape[0] - 1):
        raise ContourError("the cable does not start at the clamp")
    d = np.array([clamp_direction[0], -clamp_direction[1]], dtype=float)  # rows grow downwards
    d /= np.linalg.norm(d)
    turn = 0.0  # the last step's change of direction (rad): the next step is predicted to turn as much
    points = [p]
    max_steps = int(3 * length_m * geometry.pixels_per_m / step) + 10
    for _ in range(max_steps):
        c, s = np.cos(turn), np.sin(turn)
        ahead = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
        guess = points[-1] + step * ahead
        new, mass = _profile_centres(maskf, guess[None], np.array([[-ahead[1], ahead[0]]]), offsets)
        if mass[0] < 0.5:
            break
        new_d = new[0] - points[-1]
        new_d /= np.hypot(new_d[0], new_d[1])
        turn = float(np.arctan2(d[0] * new_d[1] - d[1] * new_d[0], d @ new_d)) if len(points) > 1 else 0.0
        d = new_d
        points.append(new[0])
    else:
        raise ContourError(f"the walk along the cable did not end within {max_steps} steps (a loop?)")
    if len(points) < 3:
        raise ContourError("the cable does not start at the clamp")
    # the mask's end along the last direction, to a quarter pixel
    ahead = points[-1] + np.arange(0.0, step + 2 * r_px, 0.25)[:, None] * d
    inside = _bilinear(maskf, ahead) >= 0.5
    end = ahead[int(np.argmin(inside))] if not inside.all() else ahead[-1]
    coarse = np.vstack([points, end])
    # centre points every FINE_PX of arc length (the clamp itself is known), then the tip one radius before the end
    n_fine = max(int(arc_length(coarse)[-1] / FINE_PX), 3)
    fine = resample_by_arc_length(coarse, n_fine)
    tangent = np.gradient(fine, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normals = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    centred, _ = _profile_centres(maskf, fine[1:-1], normals[1:-1], offsets)
    walk = np.vstack([fine[:1], _smooth(centred, SMOOTH_POINTS), fine[-1:]])
    s = arc_length(walk)
    tip_s = s[-1] - r_px
    k = int(np.searchsorted(s, tip_s))
    frac = (tip_s - s[k - 1]) / (s[k] - s[k - 1])
    tip = walk[k - 1] + frac * (walk[k] - walk[k - 1])
    curve_px = np.vstack([walk[:k], tip]) + origin
    return resample_by_arc_length(geometry.to_m(curve_px), n_points)
