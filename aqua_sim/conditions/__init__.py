"""Water conditions: one YAML file per condition in ``environments/``, validated into frozen
dataclasses (``spec``, read by ``load``), and a sampler that draws more conditions from the same
per-family distributions (``distributions``, ``priors``). Every public name is importable from
this package: ``from aqua_sim.conditions import load_conditions, Condition``.
"""

from __future__ import annotations

from aqua_sim.conditions.distributions import (
    Box,
    Choice,
    Interval,
    Objects,
    Subset,
    Uniform,
)
from aqua_sim.conditions.load import (
    SPLITS,
    load_condition,
    load_conditions,
    parse_condition,
    resolve_conditions,
)
from aqua_sim.conditions.priors import (
    FAMILY_PRIORS,
    sample_conditions,
    within_prior,
)
from aqua_sim.conditions.spec import (
    CAMERA_DISTANCE_LIMITS_M,
    CLEAR_RADIUS_M,
    FAMILIES,
    FLOOR_OBJECT_MAX_HEIGHT_M,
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

__all__ = [
    "ArenaSpec",
    "Box",
    "CAMERA_DISTANCE_LIMITS_M",
    "CLEAR_RADIUS_M",
    "CameraSpec",
    "Choice",
    "Condition",
    "FAMILIES",
    "FAMILY_PRIORS",
    "FLOOR_OBJECT_MAX_HEIGHT_M",
    "HydroSpec",
    "Interval",
    "JERLOV_TYPES",
    "LightSpec",
    "MAX_CURRENT_M_S",
    "MIN_FLOOR_CLEARANCE_M",
    "MSAA_SAMPLES",
    "OBJECT_KINDS",
    "ObjectSpec",
    "Objects",
    "QualitySpec",
    "ROBOT_COLOURS",
    "RobotLook",
    "SHADOW_SIZES_PX",
    "SPLITS",
    "SensorSpec",
    "Subset",
    "TEXTURES",
    "Uniform",
    "VIEWPOINTS",
    "VisibilitySpec",
    "load_condition",
    "load_conditions",
    "parse_condition",
    "resolve_conditions",
    "sample_conditions",
    "within_prior",
]
