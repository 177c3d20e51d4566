"""The cable world's physical and camera parameters (:class:`CableSpec`), validated, with two named variants.

Each parameter is declared once, with its range and unit, by the config table ``[cable]``
(:class:`dmsnn.settings.Cable`); the spec adds what involves several of them (the gripper box inside the cable's
reach, the home pose in the box, a radius the camera can see) and the quantities derived from them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ConfigError
from ...params import params_of
from ...settings import Cable

FIXED_LENGTHS = {"home": 3, "camera_center_m": 2}  # list fields of a fixed length


@dataclass(frozen=True)
class CableSpec(Cable):
    """A planar cable of ``n_links`` capsules in the vertical x-z plane, clamped at the origin pointing +x and
    welded at its other end to a gripper at pose r = (x, z, pitch) (m, m, rad; pitch from +x towards +z).

    The bending spring between links is ``bend_stiffness_nm_per_rad`` per hinge, i.e. a bending stiffness
    EI = k * link length (N m^2); :meth:`gravity_number` is w L^3 / EI, how much gravity shapes the cable.
    The camera looks along +y, orthographically, with ``pixels_per_m`` at ``image_width_px`` x ``image_height_px``
    centred on ``camera_center_m`` (x, z). Every field is checked against its declaration in ``[cable]``; list
    fields are kept as tuples.
    """

    def __post_init__(self) -> None:
        for key, p in params_of(Cable).items():
            value = getattr(self, key)
            if isinstance(value, tuple):
                value = list(value)
            checked = p.check(f"cable.{key}", value)
            object.__setattr__(self, key, tuple(checked) if isinstance(checked, list) else checked)
        self.validate()

    @property
    def link_length_m(self) -> float:
        return self.length_m / self.n_links

    @property
    def gripper_box(self) -> np.ndarray:
        """The gripper's box as (3, 2) [low, high] rows for x, z, pitch (m, m, rad)."""
        return np.array([self.x_range_m, self.z_range_m, self.pitch_range_rad], dtype=float)

    def camera_turn(self, points_m: np.ndarray) -> np.ndarray:
        """``points_m`` (..., 2) (x, z), m, as the camera sees them: turned by ``camera_roll_deg`` (from +x towards
        +z) about ``camera_center_m``; the identity for an unrolled camera."""
        pts = np.asarray(points_m, dtype=float)
        if self.camera_roll_deg == 0.0:
            return pts
        t = math.radians(self.camera_roll_deg)
        turn = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        centre = np.asarray(self.camera_center_m)
        return (pts - centre) @ turn.T + centre

    def gravity_number(self) -> float:
        """w L^3 / EI (dimensionless): the cable's weight per length times L^3 over its bending stiffness."""
        ei = self.bend_stiffness_nm_per_rad * self.link_length_m
        return self.mass_kg * self.gravity_m_s2 / self.length_m * self.length_m**3 / ei

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> CableSpec:
        """A spec from ``values`` (a ``[cable]`` table; missing keys keep their defaults); ConfigError naming any
        unknown or bad field and its allowed range."""
        fields = set(params_of(Cable))
        unknown = sorted(set(values) - fields)
        if unknown:
            raise ConfigError(f"cable: unknown field(s) {unknown}; allowed: {sorted(fields)}")
        return cls(**values)

    def validate(self) -> None:
        """ConfigError naming the first relation between fields that does not hold (each field's own range is its
        declaration's)."""
        for name, n in FIXED_LENGTHS.items():
            if len(getattr(self, name)) != n:
                raise ConfigError(f"cable.{name} must be {n} numbers; got {list(getattr(self, name))}")
        if self.radius_m > self.link_length_m / 2:
            raise ConfigError(
                f"cable.radius_m = {self.radius_m} must be at most half a link ({self.link_length_m / 2:g} m)"
            )
        if self.weld_timeconst_s < 2 * self.timestep_s:
            raise ConfigError(
                f"cable.weld_timeconst_s = {self.weld_timeconst_s} must be at least 2 time steps "
                f"({2 * self.timestep_s:g} s)"
            )
        if not (0 < self.x_range_m[0] and self.x_range_m[1] < self.length_m):
            raise ConfigError(f"cable.x_range_m must lie in (0, length_m = {self.length_m}) m; got {self.x_range_m}")
        reach = math.hypot(self.x_range_m[1], max(abs(z) for z in self.z_range_m))
        if reach >= self.length_m:
            raise ConfigError(
                f"cable: the gripper box reaches {reach:.4f} m from the clamp; it must stay below "
                f"length_m = {self.length_m} m (the cable is inextensible)"
            )
        for name, value, (lo, hi) in zip(
            ("home x", "home z", "home pitch"),
            self.home,
            (self.x_range_m, self.z_range_m, self.pitch_range_rad),
        ):
            if not lo <= value <= hi:
                raise ConfigError(f"cable.{name} = {value} must lie in the gripper box [{lo}, {hi}]")
        if self.radius_m * self.pixels_per_m < 1.5:
            raise ConfigError(
                f"cable.pixels_per_m = {self.pixels_per_m} shows the cable's radius as "
                f"{self.radius_m * self.pixels_per_m:.2f} px; at least 1.5 px is needed to segment it"
            )


SHIPPED = CableSpec()
"""The shipped cable: 300 mm, 20 links, 30 g, 0.35 N m/rad per hinge (gravity number about 5: stiffness-dominated)."""

SOFT = dataclasses.replace(
    SHIPPED, length_m=0.33, n_links=22, mass_kg=0.066, bend_stiffness_nm_per_rad=0.05, damping_nms_per_rad=0.005
)
"""A soft, heavy, longer cable: 330 mm of 15 mm links, 66 g, 0.05 N m/rad (gravity number about 94). Softness alone
moved the shape only 2-8 mm (the clamped ends and the length set it); with the extra 30 mm it settles at least 10 mm
RMS away from the shipped cable's shape at the same gripper pose (12 mm at home)."""

VARIANTS: dict[str, CableSpec] = {"shipped": SHIPPED, "soft": SOFT}
