"""Condition configs: every shipped file loads and lies inside its family's prior, the shipped
set covers what the dataset needs, bad files are refused naming file and field, and the sampler
is deterministic."""

from __future__ import annotations

import collections
import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from aqua_sim import ENVIRONMENTS_DIR
from aqua_sim.conditions import (
    FAMILIES,
    FAMILY_PRIORS,
    JERLOV_TYPES,
    MIN_FLOOR_CLEARANCE_M,
    ROBOT_COLOURS,
    TEXTURES,
    load_condition,
    load_conditions,
    resolve_conditions,
    sample_conditions,
    within_prior,
)
from aqua_sim.config import ConfigError
from aqua_sim.sim.hydro import WaterParams

FILES = sorted(ENVIRONMENTS_DIR.glob("*.yaml"))
#: The 25 waters aqua-sim ships; a user may add more files beside them.
SHIPPED = (
    "lake_gravel_shallows", "lake_green_mud", "lake_quarry_clear", "lake_reservoir_intake",
    "lake_tannin_brown", "lake_weed_bed", "ocean_gravel_current", "ocean_harbour_silt",
    "ocean_kelp_forest", "ocean_pipeline_survey", "ocean_rocky_coast", "ocean_sandy_shelf",
    "ocean_turbid_estuary", "pool_concrete_test_tank", "pool_dive_well", "pool_night_lit",
    "pool_olympic_lanes", "pool_outdoor_sunny", "pool_training_tank", "reef_bellairs_shallow",
    "reef_coral_garden", "reef_open_blue", "reef_sand_channel", "reef_seagrass_meadow",
    "reef_wall_dropoff",
)  # fmt: skip


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_condition_file_loads(path: Path):
    c = load_condition(path)
    assert c.id == path.stem
    assert isinstance(c.water, WaterParams)
    assert 997.0 <= c.water.density_kg_m3 <= 1028.0
    speed = np.linalg.norm(c.water.current_m_s) + np.linalg.norm(c.water.current_gust_m_s)
    assert speed <= 0.3 + 1e-9
    assert c.arena.floor_depth_m >= c.start_depth_m + MIN_FLOOR_CLEARANCE_M
    assert c.start_pos_m == (0.0, 0.0, -c.start_depth_m)
    assert 1.5 <= c.camera.distance_m[0] <= c.camera.distance_m[1] <= 5.0
    resolved = c.to_dict()
    assert json.loads(json.dumps(resolved)) == resolved
    assert resolved["water_params"]["density_kg_m3"] == c.water.density_kg_m3


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_named_condition_lies_inside_its_family_prior(path: Path):
    """``--random-conditions`` draws from FAMILY_PRIORS; the named conditions come from the same
    distributions, so a recognizer trained on either sees the same kind of water."""
    raw = yaml.safe_load(path.read_text())
    assert within_prior(raw, FAMILY_PRIORS[raw["family"]]) == []


def test_shipped_set_covers_the_dataset():
    loaded = load_conditions()
    assert list(loaded) == sorted(loaded)
    assert len(SHIPPED) == 25 and set(SHIPPED) <= set(loaded)  # extra waters are welcome
    conditions = {cid: loaded[cid] for cid in SHIPPED}
    families = collections.Counter(c.family for c in conditions.values())
    assert set(families) == set(FAMILIES)
    test = [c for c in conditions.values() if c.split == "test"]
    assert len(test) == 5
    assert {c.family for c in test} == set(FAMILIES), "every family needs held-out water"
    assert len(TEXTURES) >= 8
    assert len({c.arena.floor_texture for c in conditions.values()}) >= 8
    colours = {c.robot.colour for c in conditions.values()}
    assert "yellow" in colours and len(colours) >= 5
    assert {c.visibility.jerlov_type for c in conditions.values()} == set(JERLOV_TYPES)
    kinds = {o.kind for c in conditions.values() for o in c.objects}
    assert {"rock", "pipe", "plant", "kelp", "lane_line", "debris"} <= kinds
    assert len({c.camera.viewpoints for c in conditions.values()}) > 1
    currents = [np.linalg.norm(c.water.current_m_s) for c in conditions.values()]
    assert min(currents) == 0.0 and max(currents) >= 0.2
    densities = [c.water.density_kg_m3 for c in conditions.values()]
    assert min(densities) < 1000 < 1020 < max(densities)


def test_current_direction_follows_azimuth_and_elevation():
    c = load_conditions()["ocean_sandy_shelf"]
    v = np.asarray(c.water.current_m_s)
    assert np.linalg.norm(v) == pytest.approx(c.hydro.current_speed_m_s)
    assert math.degrees(math.atan2(v[1], v[0])) == pytest.approx(c.hydro.current_azimuth_deg)


# ------------------------------------------------------------------ refusals

VALID = yaml.safe_load((ENVIRONMENTS_DIR / "ocean_kelp_forest.yaml").read_text())


def _set(path: str, value):
    def edit(raw):
        keys = path.split(".")
        node = raw
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        node[keys[-1]] = value
        return raw

    return edit


def _drop(path: str):
    def edit(raw):
        *head, last = path.split(".")
        node = raw
        for k in head:
            node = node[k]
        del node[last]
        return raw

    return edit


BAD = {
    "unknown_top_key": (_set("colour", "red"), "colour", "unknown key"),
    "unknown_nested_key": (_set("water.salinity", 35), "water.salinity", "valid keys"),
    "wrong_type": (_set("water.density_kg_m3", "salty"), "water.density_kg_m3", "number"),
    "nan": (_set("start_depth_m", float("nan")), "start_depth_m", "finite"),
    "density_too_high": (_set("water.density_kg_m3", 1100), "water.density_kg_m3", "<= 1028"),
    "density_too_low": (_set("water.density_kg_m3", 990), "water.density_kg_m3", ">= 997"),
    "current_too_fast": (_set("water.current_speed_m_s", 0.5), "water.current_speed_m_s", "0.3"),
    "current_plus_gust": (_set("water.current_gust_m_s", 0.25), "water.current_gust_m_s", "0.3"),
    "jerlov_unknown": (
        _set("visibility.jerlov_type", "XI"),
        "visibility.jerlov_type",
        "valid choices: I, IA, IB, II, III, 1C, 3C, 5C, 7C, 9C",
    ),
    "texture_unknown": (_set("arena.floor_texture", "lava"), "arena.floor_texture", "pool_tiles"),
    "colour_unknown": (_set("robot.colour", "purple"), "robot.colour", "yellow"),
    "family_unknown": (_set("family", "river"), "family", "pool, lake, ocean, reef"),
    "split_unknown": (_set("split", "val"), "split", "train, test"),
    "b_inf_out_of_range": (
        _set("visibility.b_inf", [0.1, 1.4, 0.2]),
        "visibility.b_inf[1]",
        "[0, 1]",
    ),
    "b_inf_wrong_length": (_set("visibility.b_inf", [0.1, 0.2]), "visibility.b_inf", "3 numbers"),
    "camera_too_close": (_set("camera.distance_m", [0.5, 3.0]), "camera.distance_m[0]", "1.5"),
    "camera_reversed": (_set("camera.distance_m", [4.0, 2.0]), "camera.distance_m", "min <= max"),
    "viewpoint_unknown": (
        _set("camera.viewpoints", ["head_on", "below"]),
        "camera.viewpoints[1]",
        "above",
    ),
    "object_kind_unknown": (_set("objects.0.kind", "shipwreck"), "objects[0].kind", "kelp"),
    "object_count_float": (_set("objects.0.count", [1.5, 3]), "objects[0].count", "integers"),
    "floor_meets_robot": (
        _set("arena.floor_depth_m", 6.0),
        "arena.floor_depth_m",
        "meet the floor",
    ),
    "missing_visibility": (_drop("visibility"), "visibility", "missing"),
    "shadow_size_unknown": (
        _set("quality", {"shadow_size_px": 999}),
        "quality.shadow_size_px",
        "1024",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_condition_is_refused_naming_file_and_field(name, tmp_path):
    edit, field, message = BAD[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(edit(copy.deepcopy(VALID))))
    with pytest.raises(ConfigError) as err:
        load_condition(path)
    text = str(err.value)
    assert str(path) in text
    assert f"'{field}'" in text
    assert message in text


def test_valid_copy_loads(tmp_path):
    """The refusal tests above start from a file that does load."""
    path = tmp_path / "copy.yaml"
    path.write_text(yaml.safe_dump(VALID))
    assert load_condition(path).id == "copy"


def test_yaml_nan_is_refused(tmp_path):
    path = tmp_path / "nan.yaml"
    path.write_text((ENVIRONMENTS_DIR / "ocean_kelp_forest.yaml").read_text().replace(
        "drag_scale: 1.1", "drag_scale: .nan"
    ))  # fmt: skip
    with pytest.raises(ConfigError, match=r"nan.yaml: field 'water.drag_scale'"):
        load_condition(path)


def test_empty_directory_and_unknown_names_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="no condition files"):
        load_conditions(tmp_path)
    conditions = load_conditions()
    with pytest.raises(ValueError, match="pool_training_tank"):
        resolve_conditions(["no_such_water"], conditions)
    assert [c.id for c in resolve_conditions(["reef_open_blue"], conditions)] == ["reef_open_blue"]


# ------------------------------------------------------------------ sampling


def test_sampled_conditions_are_deterministic_valid_and_inside_the_priors():
    a = sample_conditions(20, np.random.default_rng(7))
    b = sample_conditions(20, np.random.default_rng(7))
    c = sample_conditions(20, np.random.default_rng(8))
    assert [x.to_dict() for x in a] == [x.to_dict() for x in b]
    assert [x.to_dict() for x in a] != [x.to_dict() for x in c]
    assert [x.id for x in a] == [f"random_{i:03d}" for i in range(20)]
    assert sum(x.split == "test" for x in a) == 4
    assert len({x.family for x in a}) == len(FAMILIES)
    for x in a:
        assert within_prior(x.to_dict(), FAMILY_PRIORS[x.family]) == [], x.id
        assert x.arena.floor_depth_m >= x.start_depth_m + MIN_FLOOR_CLEARANCE_M
        assert x.robot.colour in ROBOT_COLOURS
    assert sample_conditions(0, np.random.default_rng(0)) == []
    with pytest.raises(ValueError):
        sample_conditions(-1, np.random.default_rng(0))


def test_resolved_config_does_not_depend_on_the_checkout():
    c = load_conditions()["reef_open_blue"]
    assert c.to_dict()["source"] == "environments/reef_open_blue.yaml"
