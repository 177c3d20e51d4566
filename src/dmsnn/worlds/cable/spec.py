"""The cable world's physical and camera parameters (:class:`CableSpec`), validated, with two named variants."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ...errors import ConfigError

Range = tuple[float, float]
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class CableSpec:
    """A planar cable of ``n_links`` capsules in the vertical x-z plane, clamped at the origin pointing +x and
    welded at its other end to a gripper at pose r = (x, z, pitch) (m, m, rad; pitch from +x towards +z).

    The bending spring between links is ``bend_stiffness_nm_per_rad`` per hinge, i.e. a bending stiffness
    EI = k * link length (N m^2); :meth:`gravity_number` is w L^3 / EI, how much gravity shapes the cable.
    The camera looks along +y, orthographically, with ``pixels_per_m`` at ``image_width_px`` x ``image_height_px``
    centred on ``camera_center_m`` (x, z).
    """

    length_m: float = 0.30
    n_links: int = 20
    radius_m: float = 0.004
    mass_kg: float = 0.030
    bend_stiffness_nm_per_rad: float = 0.35
    damping_nms_per_rad: float = 0.02
    armature_kgm2: float = 2e-5  # rotor-like inertia on each hinge: keeps the springs stable at timestep_s
    timestep_s: float = 0.002
    weld_timeconst_s: float = 0.004  # the soft weld to the gripper, at least 2 timesteps
    gravity_m_s2: float = 9.81
    x_range_m: Range = (0.17, 0.27)
    z_range_m: Range = (-0.10, 0.06)
    pitch_range_rad: Range = (-math.pi / 4, math.pi / 4)
    home: Pose = (0.22, -0.02, 0.0)
    settle_tol_rad_s: float = 2e-3
    settle_cap_steps: int = 1500
    max_submove_m: float = 0.004
    max_submove_rad: float = math.radians(4.0)
    snap_ratio: float = 5.0  # a sub-move is a snap if the centre line moved this many times the gripper's motion
    image_width_px: int = 400
    image_height_px: int = 320
    pixels_per_m: float = 1000.0
    camera_center_m: tuple[float, float] = (0.14, -0.05)

    def __post_init__(self) -> None:
        self.validate()

    @property
    def link_length_m(self) -> float:
        return self.length_m / self.n_links

    def gravity_number(self) -> float:
        """w L^3 / EI (dimensionless): the cable's weight per length times L^3 over its bending stiffness."""
        ei = self.bend_stiffness_nm_per_rad * self.link_length_m
        return self.mass_kg * self.gravity_m_s2 / self.length_m * self.length_m**3 / ei

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> CableSpec:
        """A spec from ``values`` (missing keys keep their defaults); ConfigError naming any unknown or bad field."""
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - fields)
        if unknown:
            raise ConfigError(f"cable spec: unknown field(s) {unknown}; allowed: {sorted(fields)}")
        kwargs: dict[str, Any] = {}
        for name, value in values.items():
            default = getattr(cls, name)
            if isinstance(default, tuple):
                kwargs[name] = _floats(name, value, len(default))
            elif isinstance(default, int):
                kwargs[name] = _int(name, value)
            else:
                kwargs[name] = _float(name, value)
        return cls(**kwargs)

    def validate(self) -> None:
        """ConfigError naming the first field out of its allowed range."""
        _positive("length_m", self.length_m, 0.05, 2.0)
        _positive("n_links", self.n_links, 4, 200)
        _positive("radius_m", self.radius_m, 1e-4, self.link_length_m / 2)
        _positive("mass_kg", self.mass_kg, 1e-4, 5.0)
        _positive("bend_stiffness_nm_per_rad", self.bend_stiffness_nm_per_rad, 1e-4, 100.0)
        _positive("damping_nms_per_rad", self.damping_nms_per_rad, 1e-5, 10.0)
        _positive("armature_kgm2", self.armature_kgm2, 0.0, 1.0, strict=False)
        _positive("timestep_s", self.timestep_s, 1e-4, 0.01)
        _positive("weld_timeconst_s", self.weld_timeconst_s, 2 * self.timestep_s, 1.0, strict=False)
        _positive("gravity_m_s2", self.gravity_m_s2, 0.0, 50.0, strict=False)
        for name in ("x_range_m", "z_range_m", "pitch_range_rad"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigError(f"cable spec: {name} must be (low, high) with low < high; got ({lo}, {hi})")
        if not (0 < self.x_range_m[0] and self.x_range_m[1] < self.length_m):
            raise ConfigError(
                f"cable spec: x_range_m must lie in (0, length_m = {self.length_m}) m; got {self.x_range_m}"
            )
        if not (-math.pi / 2 <= self.pitch_range_rad[0] and self.pitch_range_rad[1] <= math.pi / 2):
            raise ConfigError(f"cable spec: pitch_range_rad must lie in [-pi/2, pi/2]; got {self.pitch_range_rad}")
        reach = math.hypot(self.x_range_m[1], max(abs(z) for z in self.z_range_m))
        if reach >= self.length_m:
            raise ConfigError(
                f"cable spec: the gripper box reaches {reach:.4f} m from the clamp; it must stay below "
                f"length_m = {self.length_m} m (the cable is inextensible)"
            )
        for name, value, (lo, hi) in zip(
            ("home x", "home z", "home pitch"),
            self.home,
            (self.x_range_m, self.z_range_m, self.pitch_range_rad),
        ):
            if not lo <= value <= hi:
                raise ConfigError(f"cable spec: {name} = {value} must lie in the gripper box [{lo}, {hi}]")
        _positive("settle_tol_rad_s", self.settle_tol_rad_s, 1e-6, 1.0)
        # at least the few steps every settle takes
        _positive("settle_cap_steps", self.settle_cap_steps, 5, 1_000_000, strict=False)
        _positive("max_submove_m", self.max_submove_m, 1e-4, 0.05)
        _positive("max_submove_rad", self.max_submove_rad, 1e-4, 0.5)
        _positive("snap_ratio", self.snap_ratio, 1.0, 1000.0)
        _positive("image_width_px", self.image_width_px, 16, 4096)
        _positive("image_height_px", self.image_height_px, 16, 4096)
        _positive("pixels_per_m", self.pixels_per_m, 10.0, 1e5)
        if self.radius_m * self.pixels_per_m < 1.5:
            raise ConfigError(
                f"cable spec: pixels_per_m = {self.pixels_per_m} shows the cable's radius as "
                f"{self.radius_m * self.pixels_per_m:.2f} px; at least 1.5 px is needed to segment it"
            )


def _float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"cable spec: {name} must be a finite number; got {value!r}")
    return float(value)


def _int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"cable spec: {name} must be an integer; got {value!r}")
    return value


def _floats(name: str, value: Any, n: int) -> tuple[float, ...]:
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != n:
        raise ConfigError(f"cable spec: {name} must be {n} numbers; got {value!r}")
    return tuple(_float(f"{name}[{k}]", v) for k, v in enumerate(value))


def _positive(name: str, value: float, lo: float, hi: float, strict: bool = True) -> None:
    ok = (lo < value if strict else lo <= value) and value <= hi
    if not ok:
        bracket = "(" if strict else "["
        raise ConfigError(f"cable spec: {name} = {value} is out of its allowed range {bracket}{lo}, {hi}]")


SHIPPED = CableSpec()
"""The shipped cable: 300 mm, 20 links, 30 g, 0.35 N m/rad per hinge (gravity number about 5: stiffness-dominated)."""

SOFT = dataclasses.replace(
    SHIPPED, length_m=0.33, n_links=22, mass_kg=0.066, bend_stiffness_nm_per_rad=0.05, damping_nms_per_rad=0.005
)
"""A soft, heavy, longer cable: 330 mm of 15 mm links, 66 g, 0.05 N m/rad (gravity number about 94). Softness alone
moved the shape only 2-8 mm (the clamped ends and the length set it); with the extra 30 mm it settles at least 10 mm
RMS away from the shipped cable's shape at the same gripper pose (12 mm at home)."""

VARIANTS: dict[str, CableSpec] = {"shipped": SHIPPED, "soft": SOFT}
