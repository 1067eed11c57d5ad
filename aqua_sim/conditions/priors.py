"""The family priors (pool, lake, ocean, reef) that conditions are drawn from, the check that a
named condition lies inside its family's prior, and the sampler of random conditions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from aqua_sim.conditions.distributions import Box, Choice, Interval, Objects, Subset, Uniform
from aqua_sim.conditions.load import parse_condition
from aqua_sim.conditions.spec import (
    FAMILIES,
    MIN_FLOOR_CLEARANCE_M,
    ROBOT_COLOURS,
    VIEWPOINTS,
    Condition,
)
from aqua_sim.config import Fields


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
