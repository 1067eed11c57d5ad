"""Water conditions: one YAML file per condition in ``environments/``, validated into frozen
dataclasses, and a sampler that draws more conditions from the same per-family distributions.

A condition fixes everything about the water a clip is filmed in: the arena (floor, walls,
objects), the hydrodynamics (an ``aqua_sim.sim.hydro.WaterParams``), the optics (Jerlov water type,
veiling light B_inf, marine snow), the robot's colour, the light, the listener camera and the
sensor. Angles are degrees in YAML and radians in code; colours are display (sRGB) values 0-1.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from aqua_sim import DATA_FOLDERS_HINT, ENVIRONMENTS_DIR, REPO_ROOT
from aqua_sim.config import ConfigError, Fields, load_yaml, select_by_id
from aqua_sim.sim.hydro import WaterParams

FAMILIES = ("pool", "lake", "ocean", "reef")
SPLITS = ("train", "test")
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

_ID_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_\-]*$")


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


# ------------------------------------------------------------------ parsing


def _bounded_vector(f: Fields, key: str, n: int, lo: float, hi: float, default=None) -> tuple:
    v = f.vector(key, n, default)
    for i, x in enumerate(v):
        if not lo <= x <= hi:
            raise f.error(f"{key}[{i}]", f"must be in [{lo:g}, {hi:g}], got {x:g}")
    return v


def _interval(f: Fields, key: str, lo: float, hi: float, default=None) -> tuple[float, float]:
    a, b = _bounded_vector(f, key, 2, lo, hi, default)
    if a > b:
        raise f.error(key, f"expected [min, max] with min <= max, got [{a:g}, {b:g}]")
    return (a, b)


def _int_interval(f: Fields, key: str, lo: int, hi: int) -> tuple[int, int]:
    value = f.raw(key)
    ok = isinstance(value, list) and len(value) == 2
    if not ok or any(isinstance(x, bool) or not isinstance(x, int) for x in value):
        raise f.error(key, f"expected [min, max] of two integers, got {value!r}")
    a, b = value
    if not (lo <= a <= b <= hi):
        raise f.error(key, f"expected {lo} <= min <= max <= {hi}, got {value!r}")
    return (a, b)


def _int_choice(f: Fields, key: str, choices: tuple[int, ...], default: int) -> int:
    value = f.integer(key, default)
    if value not in choices:
        valid = ", ".join(str(c) for c in choices)
        raise f.error(key, f"unknown value {value!r}; valid choices: {valid}")
    return value


def _colour(f: Fields, key: str, default=None) -> tuple[float, float, float]:
    return _bounded_vector(f, key, 3, 0.0, 1.0, default)


def _arena(f: Fields) -> ArenaSpec:
    keys = {
        "floor_depth_m", "half_size_m", "walls", "floor_texture", "floor_tint",
        "floor_texture_size_m", "wall_texture", "wall_tint", "wall_texture_size_m",
    }  # fmt: skip
    f.check_keys(keys, required=("floor_depth_m", "floor_texture"))
    return ArenaSpec(
        floor_depth_m=f.number("floor_depth_m", minimum=3.5, maximum=80.0),
        half_size_m=_bounded_vector(f, "half_size_m", 2, CLEAR_RADIUS_M + 1.0, 150.0, (40, 40)),
        walls=f.boolean("walls", False),
        floor_texture=f.choice("floor_texture", TEXTURES),
        floor_tint=_colour(f, "floor_tint", (1.0, 1.0, 1.0)),
        floor_texture_size_m=f.number("floor_texture_size_m", 4.0, minimum=0.5, maximum=40.0),
        wall_texture=f.choice("wall_texture", TEXTURES, "concrete"),
        wall_tint=_colour(f, "wall_tint", (1.0, 1.0, 1.0)),
        wall_texture_size_m=f.number("wall_texture_size_m", 4.0, minimum=0.5, maximum=40.0),
    )


def _object(f: Fields) -> ObjectSpec:
    f.check_keys({"kind", "count", "size_m", "colour", "colour_jitter"}, required=("kind",))
    return ObjectSpec(
        kind=f.choice("kind", OBJECT_KINDS),
        count=_int_interval(f, "count", 0, 300),
        size_m=_interval(f, "size_m", 0.02, 25.0),
        colour=_colour(f, "colour", (0.5, 0.5, 0.5)),
        colour_jitter=f.number("colour_jitter", 0.15, minimum=0.0, maximum=0.5),
    )


def _hydro(f: Fields) -> HydroSpec:
    keys = {
        "density_kg_m3", "viscosity_pa_s", "current_speed_m_s", "current_azimuth_deg",
        "current_elevation_deg", "current_gust_m_s", "current_period_s", "drag_scale",
    }  # fmt: skip
    f.check_keys(keys, required=("density_kg_m3",))
    speed = f.number("current_speed_m_s", 0.0, minimum=0.0, maximum=MAX_CURRENT_M_S)
    gust = f.number("current_gust_m_s", 0.0, minimum=0.0, maximum=MAX_CURRENT_M_S)
    if speed + gust > MAX_CURRENT_M_S + 1e-9:
        raise f.error(
            "current_gust_m_s",
            f"current_speed_m_s + current_gust_m_s = {speed + gust:g} m/s exceeds "
            f"{MAX_CURRENT_M_S} m/s",
        )
    return HydroSpec(
        density_kg_m3=f.number("density_kg_m3", minimum=997.0, maximum=1028.0),
        viscosity_pa_s=f.number("viscosity_pa_s", 1.0e-3, minimum=0.7e-3, maximum=1.9e-3),
        current_speed_m_s=speed,
        current_azimuth_deg=f.number("current_azimuth_deg", 0.0, minimum=-180.0, maximum=360.0),
        current_elevation_deg=f.number("current_elevation_deg", 0.0, minimum=-90.0, maximum=90.0),
        current_gust_m_s=gust,
        current_period_s=f.number("current_period_s", 20.0, minimum=2.0, maximum=600.0),
        drag_scale=f.number("drag_scale", 1.0, minimum=0.5, maximum=2.0),
    )


def _visibility(f: Fields) -> VisibilitySpec:
    keys = {
        "jerlov_type", "turbidity_scale", "b_inf", "backscatter_ratio", "veil_gradient",
        "marine_snow_per_m3", "snow_size_mm",
    }  # fmt: skip
    f.check_keys(keys, required=("jerlov_type", "b_inf"))
    return VisibilitySpec(
        jerlov_type=f.choice("jerlov_type", JERLOV_TYPES),
        turbidity_scale=f.number("turbidity_scale", 1.0, minimum=0.25, maximum=4.0),
        b_inf=_colour(f, "b_inf"),
        backscatter_ratio=f.number("backscatter_ratio", 1.0, minimum=0.3, maximum=2.0),
        veil_gradient=f.number("veil_gradient", 0.3, minimum=0.0, maximum=0.9),
        marine_snow_per_m3=f.number("marine_snow_per_m3", 0.0, minimum=0.0, maximum=400.0),
        snow_size_mm=_interval(f, "snow_size_mm", 0.3, 20.0, (1.0, 4.0)),
    )


def _robot(f: Fields) -> RobotLook:
    f.check_keys({"colour"})
    return RobotLook(colour=f.choice("colour", tuple(ROBOT_COLOURS), "yellow"))


def _light(f: Fields) -> LightSpec:
    keys = {
        "sun_azimuth_deg", "sun_elevation_deg", "intensity", "ambient", "caustics",
        "caustic_size_m",
    }  # fmt: skip
    f.check_keys(keys)
    return LightSpec(
        sun_azimuth_deg=f.number("sun_azimuth_deg", 0.0, minimum=-180.0, maximum=360.0),
        sun_elevation_deg=f.number("sun_elevation_deg", 70.0, minimum=10.0, maximum=90.0),
        intensity=f.number("intensity", 0.8, minimum=0.0, maximum=2.0),
        ambient=f.number("ambient", 0.3, minimum=0.0, maximum=1.0),
        caustics=f.number("caustics", 0.0, minimum=0.0, maximum=1.0),
        caustic_size_m=f.number("caustic_size_m", 0.8, minimum=0.1, maximum=5.0),
    )


def _camera(f: Fields) -> CameraSpec:
    f.check_keys({"distance_m", "viewpoints", "fovy_deg", "drift_m", "bob_m", "jitter_deg"})
    views = f.raw("viewpoints", list(VIEWPOINTS))
    if not isinstance(views, list) or not views:
        raise f.error("viewpoints", f"expected a non-empty list of: {', '.join(VIEWPOINTS)}")
    for i, v in enumerate(views):
        if v not in VIEWPOINTS:
            raise f.error(
                f"viewpoints[{i}]", f"unknown value {v!r}; valid choices: {', '.join(VIEWPOINTS)}"
            )
    if len(set(views)) != len(views):
        raise f.error("viewpoints", f"repeated entries in {views!r}")
    return CameraSpec(
        distance_m=_interval(f, "distance_m", *CAMERA_DISTANCE_LIMITS_M, (2.0, 4.0)),
        viewpoints=tuple(views),
        fovy_deg=f.number("fovy_deg", 44.0, minimum=20.0, maximum=100.0),
        drift_m=f.number("drift_m", 0.1, minimum=0.0, maximum=0.5),
        bob_m=f.number("bob_m", 0.05, minimum=0.0, maximum=0.3),
        jitter_deg=f.number("jitter_deg", 0.5, minimum=0.0, maximum=5.0),
    )


def _sensor(f: Fields) -> SensorSpec:
    f.check_keys({"read_noise", "shot_noise", "blur_px"})
    return SensorSpec(
        read_noise=f.number("read_noise", 0.01, minimum=0.0, maximum=0.1),
        shot_noise=f.number("shot_noise", 0.02, minimum=0.0, maximum=0.1),
        blur_px=f.number("blur_px", 0.6, minimum=0.0, maximum=3.0),
    )


def _quality(f: Fields) -> QualitySpec:
    f.check_keys({"shadow_size_px", "msaa_samples"})
    return QualitySpec(
        shadow_size_px=_int_choice(f, "shadow_size_px", SHADOW_SIZES_PX, 0),
        msaa_samples=_int_choice(f, "msaa_samples", MSAA_SAMPLES, 0),
    )


_SECTIONS = {
    "arena": _arena,
    "water": _hydro,
    "visibility": _visibility,
    "robot": _robot,
    "light": _light,
    "camera": _camera,
    "sensor": _sensor,
    "quality": _quality,
}
_OPTIONAL_SECTIONS = ("robot", "light", "camera", "sensor", "quality")


def parse_condition(root: Fields, condition_id: str, source: str) -> Condition:
    """Validates one condition mapping; errors name ``root.path`` and the field."""
    if not _ID_PATTERN.match(condition_id):
        raise ConfigError(root.path, "", f"condition id {condition_id!r} must match [a-z0-9_-]+")
    root.check_keys(
        {"family", "split", "description", "start_depth_m", "objects", *_SECTIONS},
        required=("family", "split", "start_depth_m", "arena", "water", "visibility"),
    )
    sections = {}
    for key, parse in _SECTIONS.items():
        if key in _OPTIONAL_SECTIONS and not root.has(key):
            sections[key] = parse(Fields({}, root.path, key))
        else:
            sections[key] = parse(root.sub(key))
    objects = ()
    if root.has("objects") and root.raw("objects") != []:
        objects = tuple(_object(f) for f in root.list_of_fields("objects"))
    arena = sections["arena"]
    start_depth = root.number("start_depth_m", minimum=1.0, maximum=40.0)
    if arena.floor_depth_m < start_depth + MIN_FLOOR_CLEARANCE_M:
        raise root.error(
            "arena.floor_depth_m",
            f"{arena.floor_depth_m:g} m leaves less than {MIN_FLOOR_CLEARANCE_M:g} m under the "
            f"robot's start depth ({start_depth:g} m); the robot would meet the floor",
        )
    return Condition(
        id=condition_id,
        family=root.choice("family", FAMILIES),
        split=root.choice("split", SPLITS),
        description=root.string("description", condition_id),
        start_depth_m=start_depth,
        arena=arena,
        objects=objects,
        hydro=sections["water"],
        visibility=sections["visibility"],
        robot=sections["robot"],
        light=sections["light"],
        camera=sections["camera"],
        sensor=sections["sensor"],
        quality=sections["quality"],
        source=source,
    )


def load_condition(path: Path | str) -> Condition:
    """Reads and validates ``environments/<id>.yaml``; the id is the file stem."""
    path = Path(path)
    try:  # relative to the repository, so resolved configs do not depend on the checkout
        source = str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        source = str(path)
    return parse_condition(load_yaml(path), path.stem, source)


def load_conditions(directory: Path | str = ENVIRONMENTS_DIR) -> dict[str, Condition]:
    """Every condition in ``directory``, sorted by id."""
    directory = Path(directory)
    paths = sorted(directory.glob("*.yaml"))
    if not paths:
        raise ConfigError(directory, "", f"no condition files (*.yaml) found; {DATA_FOLDERS_HINT}")
    return {c.id: c for c in (load_condition(p) for p in paths)}


def resolve_conditions(ids: list[str] | None, available: dict[str, Condition]) -> list[Condition]:
    """The conditions named by ``ids`` (all when None); unknown names list the valid ones."""
    return select_by_id(ids, available, "condition")


# ------------------------------------------------------------------ sampling


@dataclasses.dataclass(frozen=True)
class Uniform:
    lo: float
    hi: float

    def sample(self, rng: np.random.Generator) -> float:
        return round(float(rng.uniform(self.lo, self.hi)), 4)

    def contains(self, value) -> bool:
        return self.lo - 1e-9 <= value <= self.hi + 1e-9


@dataclasses.dataclass(frozen=True)
class Choice:
    options: tuple

    def sample(self, rng: np.random.Generator):
        return self.options[int(rng.integers(len(self.options)))]

    def contains(self, value) -> bool:
        return value in self.options


@dataclasses.dataclass(frozen=True)
class Interval:
    """A [min, max] pair with both ends in [lo, hi], at least ``min_width`` apart."""

    lo: float
    hi: float
    min_width: float = 0.0
    integer: bool = False

    def sample(self, rng: np.random.Generator) -> list:
        if self.integer:
            a, b = sorted(int(x) for x in rng.integers(self.lo, self.hi + 1, size=2))
            return [a, max(b, a + int(self.min_width))]
        a = float(rng.uniform(self.lo, self.hi - self.min_width))
        b = float(rng.uniform(a + self.min_width, self.hi))
        return [round(a, 3), round(b, 3)]

    def contains(self, value) -> bool:
        a, b = value
        return self.lo - 1e-9 <= a <= b <= self.hi + 1e-9


@dataclasses.dataclass(frozen=True)
class Box:
    """A vector (colour, sizes) with each component uniform in [lo[i], hi[i]]."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def sample(self, rng: np.random.Generator) -> list:
        return [round(float(x), 3) for x in rng.uniform(self.lo, self.hi)]

    def contains(self, value) -> bool:
        if len(value) != len(self.lo):
            return False
        pairs = zip(value, self.lo, self.hi, strict=True)
        return all(lo - 1e-9 <= v <= hi + 1e-9 for v, lo, hi in pairs)


@dataclasses.dataclass(frozen=True)
class Subset:
    options: tuple[str, ...]
    min_size: int

    def sample(self, rng: np.random.Generator) -> list:
        k = int(rng.integers(self.min_size, len(self.options) + 1))
        picked = rng.choice(len(self.options), size=k, replace=False)
        return [self.options[i] for i in sorted(picked)]

    def contains(self, value) -> bool:
        return len(value) >= self.min_size and set(value) <= set(self.options)


@dataclasses.dataclass(frozen=True)
class Objects:
    """Per kind: count, size and colour priors; between ``min_kinds`` and all kinds appear."""

    kinds: dict  # kind -> {"count": Interval, "size_m": Interval, "colour": Box}
    min_kinds: int = 1

    def sample(self, rng: np.random.Generator) -> list:
        names = Subset(tuple(self.kinds), self.min_kinds).sample(rng)
        return [
            {"kind": k, **{key: p.sample(rng) for key, p in self.kinds[k].items()}} for k in names
        ]

    def contains(self, value) -> bool:
        for obj in value:
            prior = self.kinds.get(obj["kind"])
            if prior is None:
                return False
            if any(k in obj and not p.contains(obj[k]) for k, p in prior.items()):
                return False
        return True


def _obj(count, size, lo, hi):
    return {
        "count": Interval(*count, integer=True),
        "size_m": Interval(*size),
        "colour": Box(lo, hi),
    }


_ROCK = _obj((3, 40), (0.2, 2.5), (0.25, 0.22, 0.18), (0.6, 0.55, 0.5))
_CAMERA = {
    "distance_m": Interval(1.5, 5.0, 1.0),
    "viewpoints": Subset(VIEWPOINTS, 2),
    "fovy_deg": Uniform(38.0, 52.0),
    "drift_m": Uniform(0.02, 0.25),
    "bob_m": Uniform(0.0, 0.12),
    "jitter_deg": Uniform(0.0, 1.5),
}
_SENSOR = {
    "read_noise": Uniform(0.002, 0.02),
    "shot_noise": Uniform(0.005, 0.03),
    "blur_px": Uniform(0.3, 1.2),
}
_ROBOT = {"colour": Choice(tuple(ROBOT_COLOURS))}

#: The distributions each family's conditions come from. Every named condition in
#: ``environments/`` lies inside its family's prior (checked by tests/test_conditions.py), and
#: ``sample_conditions`` draws from these.
FAMILY_PRIORS: dict[str, dict] = {
    "pool": {
        "start_depth_m": Uniform(1.0, 3.0),
        "arena": {
            "floor_depth_m": Uniform(4.0, 8.0),
            "half_size_m": Box((10.0, 8.0), (25.0, 15.0)),
            "walls": Choice((True,)),
            "floor_texture": Choice(("pool_tiles", "mosaic_tiles", "concrete")),
            "floor_tint": Box((0.6, 0.7, 0.75), (1.0, 1.0, 1.0)),
            "floor_texture_size_m": Uniform(1.0, 4.0),
            "wall_texture": Choice(("pool_tiles", "mosaic_tiles", "concrete")),
            "wall_tint": Box((0.6, 0.7, 0.75), (1.0, 1.0, 1.0)),
            "wall_texture_size_m": Uniform(1.0, 4.0),
        },
        "objects": Objects(
            {
                "lane_line": _obj((3, 10), (0.2, 0.3), (0.02, 0.05, 0.2), (0.2, 0.2, 0.5)),
                "lane_rope": _obj((2, 8), (0.08, 0.15), (0.1, 0.1, 0.1), (0.95, 0.9, 0.9)),
                "debris": _obj((0, 6), (0.05, 0.4), (0.1, 0.1, 0.1), (0.9, 0.9, 0.9)),
            }
        ),
        "water": {
            "density_kg_m3": Uniform(997.0, 999.0),
            "current_speed_m_s": Uniform(0.0, 0.05),
            "current_azimuth_deg": Uniform(-180.0, 180.0),
            "current_elevation_deg": Uniform(-10.0, 10.0),
            "drag_scale": Uniform(0.8, 1.2),
        },
        "visibility": {
            "jerlov_type": Choice(("I", "IA", "IB")),
            "turbidity_scale": Uniform(0.4, 1.5),
            "b_inf": Box((0.2, 0.5, 0.55), (0.5, 0.8, 0.85)),
            "backscatter_ratio": Uniform(0.6, 1.2),
            "marine_snow_per_m3": Uniform(0.0, 5.0),
        },
        "robot": _ROBOT,
        "light": {
            "sun_azimuth_deg": Uniform(-180.0, 180.0),
            "sun_elevation_deg": Uniform(40.0, 90.0),
            "intensity": Uniform(0.2, 1.1),
            "ambient": Uniform(0.1, 0.5),
            "caustics": Uniform(0.0, 0.8),
            "caustic_size_m": Uniform(0.4, 1.5),
        },
        "camera": _CAMERA,
        "sensor": _SENSOR,
    },
    "lake": {
        "start_depth_m": Uniform(1.5, 6.0),
        "arena": {
            "floor_depth_m": Uniform(5.0, 20.0),
            "half_size_m": Box((40.0, 40.0), (80.0, 80.0)),
            "walls": Choice((False,)),
            "floor_texture": Choice(("mud", "gravel", "pebbles", "rock", "sand", "algae_rock")),
            "floor_tint": Box((0.5, 0.45, 0.35), (1.0, 1.0, 0.9)),
            "floor_texture_size_m": Uniform(2.0, 8.0),
        },
        "objects": Objects(
            {
                "rock": _ROCK,
                "plant": _obj((5, 60), (0.3, 1.5), (0.1, 0.25, 0.05), (0.4, 0.6, 0.25)),
                "pipe": _obj((1, 6), (0.2, 0.8), (0.2, 0.2, 0.2), (0.7, 0.6, 0.5)),
                "debris": _obj((2, 20), (0.1, 1.0), (0.1, 0.1, 0.1), (0.7, 0.6, 0.5)),
            }
        ),
        "water": {
            "density_kg_m3": Uniform(997.0, 1000.0),
            "current_speed_m_s": Uniform(0.0, 0.15),
            "current_azimuth_deg": Uniform(-180.0, 180.0),
            "current_elevation_deg": Uniform(-10.0, 10.0),
            "drag_scale": Uniform(0.9, 1.4),
        },
        "visibility": {
            "jerlov_type": Choice(("1C", "3C", "5C", "7C", "9C")),
            "turbidity_scale": Uniform(0.7, 2.5),
            "b_inf": Box((0.1, 0.15, 0.05), (0.45, 0.5, 0.35)),
            "backscatter_ratio": Uniform(0.8, 1.5),
            "marine_snow_per_m3": Uniform(5.0, 120.0),
        },
        "robot": _ROBOT,
        "light": {
            "sun_azimuth_deg": Uniform(-180.0, 180.0),
            "sun_elevation_deg": Uniform(20.0, 85.0),
            "intensity": Uniform(0.3, 1.0),
            "ambient": Uniform(0.15, 0.45),
            "caustics": Uniform(0.0, 0.4),
            "caustic_size_m": Uniform(0.4, 2.0),
        },
        "camera": _CAMERA,
        "sensor": _SENSOR,
    },
    "ocean": {
        "start_depth_m": Uniform(2.0, 10.0),
        "arena": {
            "floor_depth_m": Uniform(6.0, 30.0),
            "half_size_m": Box((50.0, 50.0), (100.0, 100.0)),
            "walls": Choice((False,)),
            "floor_texture": Choice(
                ("sand", "sand_ripples", "gravel", "rock", "mud", "pebbles", "algae_rock")
            ),
            "floor_tint": Box((0.5, 0.5, 0.45), (1.0, 1.0, 1.0)),
            "floor_texture_size_m": Uniform(2.0, 10.0),
        },
        "objects": Objects(
            {
                "rock": _ROCK,
                "kelp": _obj((5, 80), (3.0, 12.0), (0.2, 0.25, 0.05), (0.5, 0.45, 0.2)),
                "pipe": _obj((1, 6), (0.3, 1.2), (0.2, 0.2, 0.2), (0.7, 0.6, 0.5)),
                "debris": _obj((2, 30), (0.1, 1.5), (0.1, 0.1, 0.1), (0.7, 0.6, 0.5)),
                "plant": _obj((5, 60), (0.2, 1.0), (0.1, 0.25, 0.05), (0.5, 0.6, 0.3)),
            }
        ),
        "water": {
            "density_kg_m3": Uniform(1005.0, 1028.0),
            "current_speed_m_s": Uniform(0.0, 0.25),
            "current_azimuth_deg": Uniform(-180.0, 180.0),
            "current_elevation_deg": Uniform(-15.0, 15.0),
            "drag_scale": Uniform(0.9, 1.5),
        },
        "visibility": {
            "jerlov_type": Choice(("IB", "II", "III", "1C", "3C", "5C", "7C", "9C")),
            "turbidity_scale": Uniform(0.7, 2.5),
            "b_inf": Box((0.02, 0.15, 0.15), (0.3, 0.5, 0.55)),
            "backscatter_ratio": Uniform(0.7, 1.4),
            "marine_snow_per_m3": Uniform(10.0, 200.0),
        },
        "robot": _ROBOT,
        "light": {
            "sun_azimuth_deg": Uniform(-180.0, 180.0),
            "sun_elevation_deg": Uniform(20.0, 85.0),
            "intensity": Uniform(0.3, 1.1),
            "ambient": Uniform(0.15, 0.45),
            "caustics": Uniform(0.0, 0.5),
            "caustic_size_m": Uniform(0.5, 2.5),
        },
        "camera": _CAMERA,
        "sensor": _SENSOR,
    },
    "reef": {
        "start_depth_m": Uniform(2.0, 12.0),
        "arena": {
            "floor_depth_m": Uniform(6.0, 60.0),
            "half_size_m": Box((50.0, 50.0), (100.0, 100.0)),
            "walls": Choice((False,)),
            "floor_texture": Choice(("sand", "sand_ripples", "coral_rubble", "seagrass", "rock")),
            "floor_tint": Box((0.6, 0.6, 0.55), (1.0, 1.0, 1.0)),
            "floor_texture_size_m": Uniform(2.0, 10.0),
        },
        "objects": Objects(
            {
                "coral": _obj((5, 60), (0.3, 1.8), (0.3, 0.15, 0.15), (1.0, 0.8, 0.7)),
                "rock": _ROCK,
                "plant": _obj((5, 80), (0.2, 0.8), (0.1, 0.3, 0.05), (0.5, 0.7, 0.3)),
                "debris": _obj((0, 8), (0.1, 0.8), (0.1, 0.1, 0.1), (0.7, 0.6, 0.5)),
            },
            min_kinds=0,
        ),
        "water": {
            "density_kg_m3": Uniform(1020.0, 1028.0),
            "current_speed_m_s": Uniform(0.0, 0.3),
            "current_azimuth_deg": Uniform(-180.0, 180.0),
            "current_elevation_deg": Uniform(-20.0, 20.0),
            "drag_scale": Uniform(0.9, 1.3),
        },
        "visibility": {
            "jerlov_type": Choice(("I", "IA", "IB", "II")),
            "turbidity_scale": Uniform(0.6, 1.5),
            "b_inf": Box((0.0, 0.2, 0.35), (0.2, 0.55, 0.8)),
            "backscatter_ratio": Uniform(0.6, 1.3),
            "marine_snow_per_m3": Uniform(2.0, 80.0),
        },
        "robot": _ROBOT,
        "light": {
            "sun_azimuth_deg": Uniform(-180.0, 180.0),
            "sun_elevation_deg": Uniform(30.0, 90.0),
            "intensity": Uniform(0.5, 1.3),
            "ambient": Uniform(0.2, 0.5),
            "caustics": Uniform(0.0, 0.8),
            "caustic_size_m": Uniform(0.4, 2.0),
        },
        "camera": _CAMERA,
        "sensor": _SENSOR,
    },
}


def _sample_tree(prior, rng: np.random.Generator):
    if isinstance(prior, dict):
        return {k: _sample_tree(p, rng) for k, p in prior.items()}
    return prior.sample(rng)


def within_prior(raw: Any, prior: Any, where: str = "") -> list[str]:
    """Dotted names of the fields of ``raw`` that fall outside ``prior`` (empty when inside)."""
    if isinstance(prior, dict):
        out = []
        for key, sub in prior.items():
            if isinstance(raw, dict) and key in raw:
                out += within_prior(raw[key], sub, f"{where}.{key}" if where else key)
        return out
    return [] if prior.contains(raw) else [where]


def sample_conditions(n: int, rng: np.random.Generator) -> list[Condition]:
    """``n`` conditions ``random_000`` ... drawn from ``FAMILY_PRIORS``; family uniform, and
    every fifth one (index 4, 9, ...) is a test condition, so 20 % are test when n % 5 == 0."""
    if n < 0:
        raise ValueError(f"number of random conditions must be >= 0, got {n}")
    out = []
    for i in range(n):
        family = FAMILIES[int(rng.integers(len(FAMILIES)))]
        raw = _sample_tree(FAMILY_PRIORS[family], rng)
        raw["start_depth_m"] = round(raw["start_depth_m"], 2)
        floor = raw["arena"]["floor_depth_m"]
        raw["arena"]["floor_depth_m"] = round(
            max(floor, raw["start_depth_m"] + MIN_FLOOR_CLEARANCE_M + 0.5), 2
        )
        raw.update(
            family=family,
            split="test" if i % 5 == 4 else "train",
            description=f"sampled {family} condition {i}",
        )
        cid = f"random_{i:03d}"
        out.append(parse_condition(Fields(raw, f"<{cid}>"), cid, "sampled"))
    return out
