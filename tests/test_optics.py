"""Underwater image formation on synthetic arrays: the cited coefficients, the revised model,
the fast implementation against the reference formula, and the seeded extras."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aqua_sim.conditions import JERLOV_TYPES
from aqua_sim.render import optics
from aqua_sim.render.optics import (
    ImageFormation,
    MarineSnow,
    PinholeCamera,
    WaterOptics,
    jerlov_attenuation_per_m,
    linear_to_srgb,
    srgb_to_linear,
    underwater_image,
)

H, W = 48, 64
CAMERA = PinholeCamera(W, H, math.radians(60))
LEVEL = 1 / 255


def _optics(water_type: str, b_inf=(0.1, 0.35, 0.5), ratio: float = 1.0) -> WaterOptics:
    beta = jerlov_attenuation_per_m(water_type)
    return WaterOptics(
        beta_d_per_m=beta,
        beta_b_per_m=(beta * ratio).astype(np.float32),
        b_inf=srgb_to_linear(b_inf).astype(np.float32),
    )


def _frame(value=200, depth_m=3.0):
    rgb = np.full((H, W, 3), value, np.uint8)
    return rgb, np.full((H, W), depth_m, np.float32)


LEVEL_CAM = (np.zeros(3), np.eye(3))  # camera at the surface looking along -z (down)


def test_jerlov_coefficients_match_li_et_al_2020():
    np.testing.assert_allclose(jerlov_attenuation_per_m("I"), [0.163, 0.040, 0.018], atol=1e-3)
    np.testing.assert_allclose(jerlov_attenuation_per_m("9C"), [0.598, 0.777, 1.238], atol=1e-3)
    table = np.array([jerlov_attenuation_per_m(t) for t in JERLOV_TYPES])
    assert set(optics.JERLOV_RESIDUAL_PER_M) == set(JERLOV_TYPES)
    assert (np.diff(table, axis=0) >= 0).all(), "water types are ordered clearest first"
    assert table[0].argmax() == 0, "clear ocean: red is absorbed fastest"
    assert table[-1].argmax() == 2, "turbid coastal: blue is absorbed fastest"


def test_srgb_round_trip():
    x = np.linspace(0, 1, 101)
    np.testing.assert_allclose(linear_to_srgb(srgb_to_linear(x)), x, atol=1e-9)


def test_revised_model_limits_and_value():
    o = _optics("II", ratio=0.8)
    j = np.full((1, 3, 3), 0.6, np.float32)
    d = np.array([[0.0, 4.0, np.inf]], np.float32)
    out = underwater_image(j, d, o)
    np.testing.assert_allclose(out[0, 0], 0.6, rtol=1e-6)  # no water in between
    np.testing.assert_allclose(out[0, 2], o.b_inf, rtol=1e-6)  # infinity shows B_inf
    expected = 0.6 * np.exp(-o.beta_d_per_m * 4.0) + o.b_inf * (1 - np.exp(-o.beta_b_per_m * 4.0))
    np.testing.assert_allclose(out[0, 1], expected, rtol=1e-5)


def test_red_fades_first_with_distance_in_ocean_water():
    """Contrast of a white target against the water, per channel, falls fastest in red."""
    o = _optics("II")
    j = np.ones((1, 1, 3), np.float32)
    contrast = []
    for d in (1.0, 3.0, 6.0, 10.0):
        out = underwater_image(j, np.full((1, 1), d, np.float32), o)[0, 0]
        contrast.append(np.abs(out - o.b_inf))
    contrast = np.array(contrast)
    kept = contrast[-1] / contrast[0]
    assert kept[0] < kept[1] and kept[0] < kept[2]
    assert (np.diff(contrast[:, 0]) < 0).all()


def test_fast_path_matches_the_reference_formula():
    """ImageFormation without extras equals underwater_image, to an 8-bit level."""
    o = _optics("3C", ratio=1.2)
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 12.0, (H, W)).astype(np.float32)
    depth[:5] = np.inf  # nothing there
    f = ImageFormation(CAMERA, o, rng)
    out = f.apply(rgb, depth, *LEVEL_CAM, 0.0, rng, far_m=100.0)
    xs, ys = CAMERA.ray_slopes()
    range_m = depth * np.sqrt(1 + xs[None, :] ** 2 + ys[:, None] ** 2)
    ref = underwater_image(srgb_to_linear(rgb / 255.0), range_m, o)
    ref_u8 = np.round(255 * linear_to_srgb(ref))
    assert np.abs(out.astype(float) - ref_u8).max() <= 2
    np.testing.assert_allclose(
        out[:5].reshape(-1, 3).mean(0), 255 * linear_to_srgb(o.b_inf), atol=1
    )


def test_downwelling_darkens_deeper_surfaces():
    o = _optics("II")
    o = WaterOptics(o.beta_d_per_m, o.beta_b_per_m, o.b_inf, 0.0, o.beta_d_per_m, 2.0)
    f = ImageFormation(CAMERA, o, np.random.default_rng(0))
    rgb, depth = _frame(220, 2.0)
    cam_pos = np.zeros(3)
    shallow = f.apply(rgb, depth, cam_pos - [0, 0, 1.0], np.eye(3), 0.0, None)
    deep = f.apply(rgb, depth, cam_pos - [0, 0, 8.0], np.eye(3), 0.0, None)
    assert (deep.reshape(-1, 3).mean(0) < shallow.reshape(-1, 3).mean(0)).all()
    # red loses most of its light on the way down
    ratio = deep.reshape(-1, 3).mean(0) / shallow.reshape(-1, 3).mean(0)
    assert ratio[0] < ratio[2]


def _formation(seed: int, **kwargs) -> ImageFormation:
    return ImageFormation(CAMERA, _optics("IB"), np.random.default_rng(seed), **kwargs)


def test_seeded_noise_is_reproducible_and_scales():
    rgb, depth = _frame(120, 2.0)
    outs = []
    for seed in (1, 1, 2):
        f = _formation(seed, read_noise=0.02, shot_noise=0.02)
        outs.append(f.apply(rgb, depth, *LEVEL_CAM, 0.0, np.random.default_rng(seed + 10)))
    assert np.array_equal(outs[0], outs[1])
    assert not np.array_equal(outs[0], outs[2])
    quiet = _formation(1).apply(rgb, depth, *LEVEL_CAM, 0.0, np.random.default_rng(0))
    assert outs[0].astype(float).std() > quiet.astype(float).std() + 1.0


def test_caustics_pattern_the_floor_and_fade_with_depth():
    rgb, depth = _frame(180, 1.5)
    down = np.eye(3)
    f = _formation(3, caustics=0.8, caustic_size_m=0.5)
    shallow = f.apply(rgb, depth, np.array([0, 0, -0.5]), down, 0.0, None).astype(float)
    deep = f.apply(rgb, depth, np.array([0, 0, -14.0]), down, 0.0, None).astype(float)
    plain = _formation(3).apply(rgb, depth, np.array([0, 0, -0.5]), down, 0.0, None).astype(float)
    assert shallow[..., 1].std() > 5 * max(plain[..., 1].std(), 0.5)
    assert deep[..., 1].std() < 0.5 * shallow[..., 1].std()
    later = f.apply(rgb, depth, np.array([0, 0, -0.5]), down, 2.0, None).astype(float)
    assert np.abs(later - shallow).mean() > 1.0, "caustics move with time"


def test_marine_snow_drifts_consistently_and_is_seeded():
    current = np.array([0.1, 0.0, 0.0])
    snow = MarineSnow(np.random.default_rng(5), 50.0, (2.0, 6.0), current, np.zeros(3))
    assert snow.count > 100
    a = snow.in_camera(0.0, np.zeros(3), np.eye(3))
    b = snow.in_camera(0.5, np.zeros(3), np.eye(3))
    step = b - a
    wrapped = np.abs(step).max(axis=1) > snow.box_half_m  # crossed the wrap-around box
    np.testing.assert_allclose(
        step[~wrapped], snow.vel_m_s[~wrapped] * 0.5, atol=1e-4
    )  # same particles, moved by their drift (current + sinking), nothing redrawn
    assert (snow.vel_m_s[:, 2] < current[2] + 0.05).mean() > 0.9  # mostly sinking
    same = MarineSnow(np.random.default_rng(5), 50.0, (2.0, 6.0), current, np.zeros(3))
    np.testing.assert_array_equal(same.pos0_m, snow.pos0_m)

    rgb, depth = _frame(60, 6.0)
    look = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # looking along +y, level
    clean = _formation(5).apply(rgb, depth, np.array([0, 0, -3.0]), look, 0.0, None)
    snowy = _formation(5, snow=snow).apply(rgb, depth, np.array([0, 0, -3.0]), look, 0.0, None)
    brighter = (snowy.astype(int) - clean.astype(int)).max(axis=2) > 3
    assert 0 < brighter.mean() < 0.3, "snow is specks, not a veil"


def test_background_is_pure_veiling_light():
    rgb = np.zeros((H, W, 3), np.uint8)
    depth = np.full((H, W), np.inf, np.float32)
    o = _optics("I", b_inf=(0.05, 0.4, 0.6))
    out = ImageFormation(CAMERA, o, np.random.default_rng(0)).apply(
        rgb, depth, np.array([0, 0, -5.0]), np.eye(3), 0.0, None, far_m=100.0
    )
    np.testing.assert_allclose(out.reshape(-1, 3), [[13, 102, 153]] * (H * W), atol=1)


@pytest.mark.parametrize("blur", [0.0, 1.0])
def test_output_is_uint8_image(blur):
    rgb, depth = _frame()
    out = _formation(0, blur_px=blur).apply(rgb, depth, *LEVEL_CAM, 0.0, None)
    assert out.shape == (H, W, 3) and out.dtype == np.uint8
