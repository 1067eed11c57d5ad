"""The schema of a water condition: frozen dataclasses, the fields' valid choices and limits.

A condition fixes everything about the water a clip is filmed in: the arena (floor, walls,
objects), the hydrodynamics (an :class:`aqua_sim.sim.hydro.WaterParams`), the optics (Jerlov
water type, veiling light B_inf, marine snow), the robot's colour, the light, the listener
camera and the sensor. Angles are degrees in YAML and radians in code; colours are display
(sRGB) values 0-1.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from aqua_sim.sim.hydro import WaterParams

FAMILIES = ("pool", "lake", "ocean", "reef")
#: Jerlov (1976) water classes, clearest first; coefficients in ``aqua_sim.render.optics``.
JERLOV_TYPES = ("I", "IA", "IB", "II", "III", "1C", "3C", "5C", "7C", "9C")
TEXTURES = (
    "pool_tiles", "mosaic_tiles", "concrete", "sand", "sand_ripples", "gravel", "pebbles",
    "mud", "rock", "algae_rock", "seagrass", "coral_rubble",
)  # fmt: skip
OBJECT_KINDS = ("rock", "pipe", "plant", "kelp", "coral", "debris", "lane_line", "lane_rope")
#: Shell colours, display RGB. "yellow" is the real Aqua's (the ``shell`` material in aqua.xml).
ROBOT_COLOURS = {
    "yellow": (0.95, 0.75, 0.08),
    "orange": (0.95, 0.42, 0.06),
    "red": (0.78, 0.10, 0.08),
    "white": (0.90, 0.90, 0.88),
    "blue": (0.10, 0.28, 0.75),
    "green": (0.20, 0.60, 0.22),
    "grey": (0.45, 0.46, 0.48),
    "black": (0.07, 0.07, 0.08),
}
#: Where the listener hovers relative to the speaker's initial heading (see render.py).
VIEWPOINTS = ("head_on", "side", "oblique", "behind", "above")
SHADOW_SIZES_PX = (0, 1024, 2048, 4096)
MSAA_SAMPLES = (0, 2, 4)

CAMERA_DISTANCE_LIMITS_M = (1.5, 5.0)
#: Floor at least this far below the start depth: room for heave and a camera below the speaker.
MIN_FLOOR_CLEARANCE_M = 3.0
#: Objects taller than FLOOR_OBJECT_MAX_HEIGHT_M stay outside this radius (m) of the start
#: position, which holds the speaker's swimming volume and the listener's hover positions.
CLEAR_RADIUS_M = 7.0
FLOOR_OBJECT_MAX_HEIGHT_M = 0.8
MAX_CURRENT_M_S = 0.3


@dataclasses.dataclass(frozen=True)
class ArenaSpec:
    floor_depth_m: float  # floor at z = -floor_depth_m
    half_size_m: tuple[float, float]  # floor (and wall) half extents along x, y
    walls: bool
    floor_texture: str
    floor_tint: tuple[float, float, float]
    floor_texture_size_m: float  # ground length covered by one texture repeat
    wall_texture: str
    wall_tint: tuple[float, float, float]
    wall_texture_size_m: float


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    kind: str
    count: tuple[int, int]  # inclusive range; the scene generator draws the count
    size_m: tuple[float, float]  # characteristic size range (rock diameter, kelp height, ...)
    colour: tuple[float, float, float]
    colour_jitter: float  # per-object colour variation, fraction


@dataclasses.dataclass(frozen=True)
class HydroSpec:
    density_kg_m3: float
    viscosity_pa_s: float
    current_speed_m_s: float
    current_azimuth_deg: float  # direction the water flows to, from +x towards +y
    current_elevation_deg: float  # positive upwards
    current_gust_m_s: float  # amplitude of the slow variation along the same direction
    current_period_s: float
    drag_scale: float


@dataclasses.dataclass(frozen=True)
class VisibilitySpec:
    jerlov_type: str
    turbidity_scale: float  # multiplies the Jerlov coefficients (1 = the table)
    b_inf: tuple[float, float, float]  # veiling light (water colour at infinity), display RGB
    backscatter_ratio: float  # beta_B / beta_D (revised model: the two differ)
    veil_gradient: float  # B_inf brightens looking up, darkens looking down, by this fraction
    marine_snow_per_m3: float
    snow_size_mm: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class RobotLook:
    colour: str

    @property
    def rgb(self) -> tuple[float, float, float]:
        return ROBOT_COLOURS[self.colour]


@dataclasses.dataclass(frozen=True)
class LightSpec:
    sun_azimuth_deg: float  # direction the sunlight comes from
    sun_elevation_deg: float
    intensity: float  # diffuse intensity of the sun light (MuJoCo units, 0-2)
    ambient: float
    caustics: float  # contrast of the caustic pattern just under the surface, 0 = none
    caustic_size_m: float  # typical cell size of the caustic network


@dataclasses.dataclass(frozen=True)
class CameraSpec:
    distance_m: tuple[float, float]  # listener-speaker distance range
    viewpoints: tuple[str, ...]
    fovy_deg: float  # vertical field of view in water (flat port: narrower than in air)
    drift_m: float  # amplitude of the listener's slow hover drift
    bob_m: float  # amplitude of its vertical bob
    jitter_deg: float  # amplitude of its attitude wobble


@dataclasses.dataclass(frozen=True)
class SensorSpec:
    read_noise: float  # standard deviation, fraction of full scale
    shot_noise: float  # signal-dependent standard deviation at full scale
    blur_px: float  # Gaussian sigma of the lens / forward-scatter blur


@dataclasses.dataclass(frozen=True)
class QualitySpec:
    shadow_size_px: int  # 0 = no GL shadows
    msaa_samples: int


@dataclasses.dataclass(frozen=True)
class Condition:
    """One water condition, fully resolved (defaults filled in)."""

    id: str
    family: str
    split: str
    description: str
    start_depth_m: float  # robot depth below the surface (z = 0) at the clip start
    arena: ArenaSpec
    objects: tuple[ObjectSpec, ...]
    hydro: HydroSpec
    visibility: VisibilitySpec
    robot: RobotLook
    light: LightSpec
    camera: CameraSpec
    sensor: SensorSpec
    quality: QualitySpec
    source: str  # the YAML file (relative to the repository), or "sampled"

    @property
    def floor_z_m(self) -> float:
        return -self.arena.floor_depth_m

    @property
    def start_pos_m(self) -> tuple[float, float, float]:
        """Where the speaker starts: above the arena centre, at ``start_depth_m``."""
        return (0.0, 0.0, -self.start_depth_m)

    @property
    def current_m_s(self) -> tuple[float, float, float]:
        return _direction(self.hydro, self.hydro.current_speed_m_s)

    @property
    def water(self) -> WaterParams:
        h = self.hydro
        return WaterParams(
            density_kg_m3=h.density_kg_m3,
            viscosity_pa_s=h.viscosity_pa_s,
            current_m_s=self.current_m_s,
            current_gust_m_s=_direction(h, h.current_gust_m_s),
            current_period_s=h.current_period_s,
            drag_scale=h.drag_scale,
        )

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as plain JSON types, with the derived WaterParams."""
        out = _plain(dataclasses.asdict(self))
        out["objects"] = [_plain(dataclasses.asdict(o)) for o in self.objects]
        out["water"] = out.pop("hydro")
        out["water_params"] = _plain(dataclasses.asdict(self.water))
        return out


def _direction(h: HydroSpec, speed: float) -> tuple[float, float, float]:
    az, el = math.radians(h.current_azimuth_deg), math.radians(h.current_elevation_deg)
    v = speed * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return tuple(round(float(c), 12) for c in v)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
