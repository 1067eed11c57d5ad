"""Visibility as ground truth: the per-frame measure on images whose answer is known, its CPU
silhouette against the exact robot-only GL pass, and the range a water lets a robot be seen at."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aqua_sim.render.optics import srgb_to_linear
from aqua_sim.render.visibility import (
    CONTRAST_MIN_LEVELS,
    FrameVisibility,
    _contrast,
    predicted_contrast_levels,
    visible_range_m,
)


def _scene(robot_rgb, water_rgb, hidden_rows=0, size=(40, 60)):
    """A 10 x 20 px robot in the middle of a plain background; its top rows hidden."""
    h, w = size
    image = np.empty((h, w, 3), np.uint8)
    image[:] = water_rgb
    silhouette = np.zeros((h, w), bool)
    silhouette[15:25, 20:40] = True
    seen = silhouette.copy()
    seen[15 : 15 + hidden_rows] = False
    image[seen] = robot_rgb
    return image, seen, silhouette & ~seen


def test_contrast_is_the_colour_distance_to_the_surround():
    image, seen, hidden = _scene((200, 160, 20), (30, 90, 110))
    v = _contrast(image, seen, hidden, ring_px=3)
    assert v.contrast_levels == pytest.approx(math.dist((200, 160, 20), (30, 90, 110)))
    assert v.visible_share == 1.0 and v.visible_px == 200 and v.visible


def test_a_robot_the_colour_of_the_water_is_not_visible():
    image, seen, hidden = _scene((34, 93, 112), (30, 90, 110))
    v = _contrast(image, seen, hidden, ring_px=3)
    assert v.contrast_levels < CONTRAST_MIN_LEVELS and not v.visible


def test_sensor_noise_is_taken_out_but_a_faint_robot_stays_faint():
    rng = np.random.default_rng(0)
    water = (30, 90, 110)
    for robot in ((30, 90, 110), (36, 90, 110), (60, 130, 150)):
        image, seen, hidden = _scene(robot, water, size=(80, 120))
        noisy = np.clip(image + rng.normal(0, 6, image.shape), 0, 255).astype(np.uint8)
        v = _contrast(noisy, seen, hidden, ring_px=4)
        # Without the noise taken out, 6 levels per channel would read as 10 levels.
        assert v.contrast_levels == pytest.approx(math.dist(robot, water), abs=4.0), robot
        assert v.visible == (robot == (60, 130, 150))


def test_a_robot_of_bright_and_dark_parts_is_seen_although_its_mean_is_the_water():
    image, seen, hidden = _scene((30, 90, 110), (30, 90, 110))
    image[15:20, 20:40] = (90, 150, 170)  # bright top half
    image[20:25, 20:40] = (0, 30, 50)  # dark bottom half: the mean is the water's colour
    v = _contrast(image, seen, hidden, ring_px=3)
    bright, dark = math.dist((90, 150, 170), (30, 90, 110)), math.dist((0, 30, 50), (30, 90, 110))
    assert v.contrast_levels == pytest.approx(math.sqrt((bright**2 + dark**2) / 2), rel=0.01)


def test_a_smooth_gradient_in_the_water_is_not_noise():
    image, seen, hidden = _scene((200, 160, 20), (30, 90, 110), size=(80, 120))
    ramp = np.linspace(-40, 40, 80)[:, None, None]  # brighter towards the surface
    graded = np.clip(image + ramp * ~seen[..., None], 0, 255).astype(np.uint8)
    v = _contrast(graded, seen, hidden, ring_px=4)
    assert v.contrast_levels > 0.9 * math.dist((200, 160, 20), (30, 90, 110))


def test_a_mostly_hidden_robot_is_not_visible():
    image, seen, hidden = _scene((200, 160, 20), (30, 90, 110), hidden_rows=8)
    v = _contrast(image, seen, hidden, ring_px=3)
    assert v.visible_share == pytest.approx(0.2) and not v.visible
    image, seen, hidden = _scene((200, 160, 20), (30, 90, 110), hidden_rows=6)
    assert _contrast(image, seen, hidden, ring_px=3).visible  # 40 % seen: a surfacing robot
    assert not FrameVisibility(math.nan, 0.0, 0).visible


def test_contrast_falls_with_distance_and_murk_shortens_the_visible_range():
    yellow_lit = 0.6 * srgb_to_linear(np.array([0.95, 0.75, 0.08]))
    beta_clear = np.array([0.16, 0.04, 0.02])
    beta_murky = np.array([0.9, 1.1, 1.6])
    veil = srgb_to_linear(np.array([0.2, 0.3, 0.2]))

    def contrast(d, beta):
        return predicted_contrast_levels(d, yellow_lit, beta, beta, veil)

    assert contrast(1.0, beta_murky) > contrast(3.0, beta_murky) > contrast(6.0, beta_murky)
    kw = dict(target_levels=16.0, longest_m=5.0)
    assert visible_range_m(yellow_lit, beta_clear, beta_clear, veil, **kw) == 5.0
    murky = visible_range_m(yellow_lit, beta_murky, beta_murky, veil, **kw)
    assert 0.5 < murky < 4.0 and contrast(murky, beta_murky) == pytest.approx(16.0, rel=0.01)


# -- rendered clips -------------------------------------------------------------------------

MURKY = "lake_tannin_brown"  # the example: a robot 2.7 m away showed in no frame


def _clip(condition_id, gesture_id="u_turn", *, size=(96, 80), min_visibility=0.0, layers=()):
    from aqua_sim.conditions import load_conditions
    from aqua_sim.render.renderer import ClipRenderer
    from aqua_sim.sim.gestures import load_gestures
    from aqua_sim.sim.simulate import simulate_gesture

    c = load_conditions()[condition_id]
    traj = simulate_gesture(
        load_gestures()[gesture_id], rng=np.random.default_rng(0), water=c.water, fps=10.0,
        start_pos_m=c.start_pos_m,
    )  # fmt: skip
    with ClipRenderer(c, *size, scene_rng=np.random.default_rng(1), layers=frozenset(layers)) as r:
        frames = list(r.render_clip(traj, np.random.default_rng(2), min_visibility=min_visibility))
        return frames, r.last_path


@pytest.mark.slow
@pytest.mark.parametrize("condition_id", ["pool_training_tank", MURKY])
def test_the_cpu_silhouette_agrees_with_the_robot_only_gl_pass(condition_id):
    from aqua_sim.render.visibility import _RING_FRACTION

    frames, _ = _clip(condition_id, layers=("mask",), size=(160, 128))
    ring = max(2, round(_RING_FRACTION * 128))
    for f in frames:
        exact = _contrast(f.rgb, f.mask, np.zeros_like(f.mask), ring)
        assert f.visibility.visible_px == pytest.approx(exact.visible_px, rel=0.06)
        assert f.visibility.contrast_levels == pytest.approx(exact.contrast_levels, abs=3.0)


@pytest.mark.slow
def test_in_murky_water_the_listener_closes_in_and_the_water_stays_murky():
    far, far_path = _clip(MURKY)
    near, near_path = _clip(MURKY, min_visibility=0.95)
    assert np.mean([f.visibility.visible for f in far]) < 0.9  # what the issue found
    assert np.mean([f.visibility.visible for f in near]) >= 0.95
    assert near_path.distance_m < far_path.distance_m and near_path.distance_scale < 1.0
    assert near_path.viewpoint == far_path.viewpoint  # the same draws: only the distance differs

    # The water itself looks the same: its colour in the corners, where no robot is.
    def corners(frames):
        return np.mean([f.rgb[:8, :8].mean(axis=(0, 1)) for f in frames], axis=0)

    np.testing.assert_allclose(corners(near), corners(far), atol=6.0)


@pytest.mark.slow
def test_clear_water_keeps_the_drawn_distance_and_the_rule_is_deterministic():
    plain, plain_path = _clip("pool_training_tank")
    ruled, ruled_path = _clip("pool_training_tank", min_visibility=0.95)
    again, _ = _clip("pool_training_tank", min_visibility=0.95)
    assert ruled_path.distance_scale == 1.0 and ruled_path.distance_m == plain_path.distance_m
    for a, b, c in zip(plain, ruled, again, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and np.array_equal(b.rgb, c.rgb)


@pytest.mark.slow
def test_generate_reports_a_clip_whose_robot_cannot_be_seen_and_writes_nothing(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    from helpers import data_root_copy

    from aqua_sim import ENVIRONMENTS_DIR

    fog = (
        (ENVIRONMENTS_DIR / f"{MURKY}.yaml")
        .read_text()
        .replace("turbidity_scale: 1.8", "turbidity_scale: 4.0")
        .replace("colour: yellow", "colour: grey")
        .replace("b_inf: [0.3, 0.24, 0.1]", "b_inf: [0.45, 0.46, 0.48]")
        .replace("backscatter_ratio: 1.1", "backscatter_ratio: 2.0")
        .replace("marine_snow_per_m3: 70", "marine_snow_per_m3: 400")
    )
    root = data_root_copy(tmp_path / "root", waters={"zz_fog.yaml": fog})
    out = tmp_path / "out"
    argv = ["generate", "--out", str(out), "--gestures", "ascend", "--conditions", "zz_fog"]
    result = subprocess.run(
        [sys.executable, "-m", "aqua_sim.cli", *argv, "--size", "48x48", "--workers", "1"],
        cwd=Path(__file__).resolve().parent.parent,
        env=dict(os.environ, AQUA_SIM_ROOT=str(root)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 1, result.stderr[-2000:]
    # Its only clip refused: nothing is made, so the run is not a success.
    line = next(x for x in result.stdout.splitlines() if x.startswith("REFUSED ASCEND in zz_fog"))
    assert "RobotNotVisible" in line and "--min-visibility 0.95" in line and "0.70 m" in line
    assert "no clip made: the checks refused every planned clip" in result.stdout
    assert not list(out.rglob("*.mp4")) and not list(out.rglob("*.npz"))
