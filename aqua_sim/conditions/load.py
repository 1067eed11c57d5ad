"""Reading water conditions: ``environments/<id>.yaml`` validated into a
:class:`~aqua_sim.conditions.spec.Condition`, with errors that name the file and the field.
"""

from __future__ import annotations

import re
from pathlib import Path

from aqua_sim import DATA_FOLDERS_HINT, ENVIRONMENTS_DIR, REPO_ROOT
from aqua_sim.conditions.spec import (
    CAMERA_DISTANCE_LIMITS_M,
    CLEAR_RADIUS_M,
    FAMILIES,
    JERLOV_TYPES,
    MAX_CURRENT_M_S,
    MIN_FLOOR_CLEARANCE_M,
    MSAA_SAMPLES,
    OBJECT_KINDS,
    ROBOT_COLOURS,
    SHADOW_SIZES_PX,
    TEXTURES,
    VIEWPOINTS,
    ArenaSpec,
    CameraSpec,
    Condition,
    HydroSpec,
    LightSpec,
    ObjectSpec,
    QualitySpec,
    RobotLook,
    SensorSpec,
    VisibilitySpec,
)
from aqua_sim.config import ConfigError, Fields, load_yaml, select_by_id
from aqua_sim.dataset.format import SPLITS

_ID_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_\-]*$")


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
