"""Real off-screen rendering at small sizes, with simulated gestures: every condition renders
with the robot in view, the water behaves as the optics say, layers and seeds behave, and the
scenes keep their promises (no collisions, clear swimming volume, no compiler warnings)."""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import shlex
import shutil
import subprocess
import sys
import warnings

import mujoco
import numpy as np
import pytest

from aqua_sim import ENVIRONMENTS_DIR
from aqua_sim.conditions import (
    CLEAR_RADIUS_M,
    FLOOR_OBJECT_MAX_HEIGHT_M,
    TEXTURES,
    VIEWPOINTS,
    RobotLook,
    load_conditions,
)
from aqua_sim.render import gl
from aqua_sim.render.camera import plan_camera
from aqua_sim.render.optics import srgb_to_linear
from aqua_sim.render.props import make_texture
from aqua_sim.render.renderer import ClipRenderer
from aqua_sim.render.scene import compose_scene
from aqua_sim.sim.gestures import load_gestures
from aqua_sim.sim.simulate import simulate_gesture

pytestmark = pytest.mark.slow

FILES = sorted(ENVIRONMENTS_DIR.glob("*.yaml"))
CONDITIONS = load_conditions()
GESTURES = load_gestures()
W, H = 64, 48


@functools.cache
def _trajectory(gesture: str, condition_id: str, fps: float, seed: int = 0):
    c = CONDITIONS[condition_id]
    return simulate_gesture(
        GESTURES[gesture], rng=np.random.default_rng(seed), water=c.water, fps=fps,
        start_pos_m=c.start_pos_m,
    )  # fmt: skip


def _head(traj, n: int):
    """The first ``n`` frames of a trajectory."""
    cut = {
        f.name: getattr(traj, f.name)[:n]
        for f in dataclasses.fields(traj)
        if isinstance(getattr(traj, f.name), np.ndarray)
    }
    return dataclasses.replace(traj, **cut)


def _render(condition, traj, *, size=(W, H), scene_seed=1, clip_seed=2, layers=("mask",)):
    with ClipRenderer(
        condition, *size, scene_rng=np.random.default_rng(scene_seed), layers=frozenset(layers)
    ) as r:
        return list(r.render_clip(traj, np.random.default_rng(clip_seed)))


def _in_view(frame) -> bool:
    x0, y0, x1, y1 = frame.bbox_xyxy
    h, w = frame.rgb.shape[:2]
    return bool(
        np.isfinite(frame.bbox_xyxy).all() and 0 <= (x0 + x1) / 2 <= w and 0 <= (y0 + y1) / 2 <= h
    )


def test_gl_backend_is_chosen_and_exported():
    backend = gl.ensure_backend()
    assert backend in gl.BACKENDS
    assert os.environ["MUJOCO_GL"] == backend


def test_importing_the_renderer_probes_no_gl_back_end():
    """The back end is chosen when a renderer first needs it, not as a side effect of import."""
    code = (
        "import os, aqua_sim.render.renderer, aqua_sim.dataset.generate\n"
        "print(os.environ.get('MUJOCO_GL', '-'))"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "-"


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_every_condition_renders_with_the_robot_in_view(path):
    c = CONDITIONS[path.stem]
    traj = _trajectory("yes", c.id, 2.0)
    frames = _render(c, traj)
    assert len(frames) == traj.num_frames
    for f in frames:
        assert f.rgb.shape == (H, W, 3) and f.rgb.dtype == np.uint8
        assert int(f.rgb.max()) - int(f.rgb.min()) > 10, "blank frame"
        assert _in_view(f)
        assert f.mask.dtype == bool and f.mask.sum() > 0
        assert f.depth_m is None
        assert f.camera_quat.shape == (4,) and abs(np.linalg.norm(f.camera_quat) - 1) < 1e-9


@pytest.mark.parametrize("gesture", sorted(GESTURES))
def test_the_camera_keeps_the_speaker_in_frame_through_every_gesture(gesture):
    c = CONDITIONS["reef_coral_garden"]
    traj = _trajectory(gesture, c.id, 4.0)
    frames = _render(c, traj, size=(80, 64))
    seen = [_in_view(f) and f.mask.sum() > 0 for f in frames]
    assert all(seen), f"speaker out of frame at frames {np.flatnonzero(~np.array(seen))}"
    for f, pos in zip(frames, traj.pos_m, strict=True):
        assert 1.4 <= np.linalg.norm(f.camera_pos_m - pos) <= 5.1
        assert f.camera_pos_m[2] <= -0.5 + 1e-9


def test_same_seed_gives_the_same_frames():
    c = CONDITIONS["ocean_kelp_forest"]  # snow, caustics, noise, objects: every random part
    traj = _head(_trajectory("no", c.id, 4.0), 4)
    a = _render(c, traj, layers=("depth", "mask"))
    b = _render(c, traj, layers=("depth", "mask"))
    other_clip = _render(c, traj, clip_seed=3)
    other_scene = _render(c, traj, scene_seed=9)
    for fa, fb in zip(a, b, strict=True):
        assert np.array_equal(fa.rgb, fb.rgb)
        assert np.array_equal(fa.depth_m, fb.depth_m) and np.array_equal(fa.mask, fb.mask)
        assert np.array_equal(fa.bbox_xyxy, fb.bbox_xyxy)
        assert np.array_equal(fa.camera_pos_m, fb.camera_pos_m)
    assert not np.array_equal(a[0].rgb, other_clip[0].rgb)
    assert np.array_equal(a[0].camera_pos_m, other_scene[0].camera_pos_m)
    assert not np.array_equal(a[0].rgb, other_scene[0].rgb), "another arena"


def test_layers_depth_and_mask():
    c = CONDITIONS["pool_training_tank"]
    traj = _head(_trajectory("yes", c.id, 4.0), 3)
    plain = _render(c, traj, layers=())
    full = _render(c, traj, size=(96, 72), layers=("depth", "mask"))
    assert plain[0].depth_m is None and plain[0].mask is None
    for f in full:
        assert f.depth_m.dtype == np.float32 and f.depth_m.shape == (72, 96)
        robot_depth = f.depth_m[f.mask]
        distance = np.linalg.norm(f.camera_pos_m - traj.pos_m[f.index])
        assert np.isfinite(robot_depth).all()
        assert abs(np.median(robot_depth) - distance) < 0.6
        rows, cols = np.nonzero(f.mask)
        x0, y0, x1, y1 = f.bbox_xyxy
        inside = (
            (cols + 0.5 >= x0 - 1)
            & (cols + 0.5 <= x1 + 1)
            & (rows + 0.5 >= y0 - 1)
            & (rows + 0.5 <= y1 + 1)
        )
        assert inside.mean() > 0.97
        box_area = (x1 - x0) * (y1 - y0)
        assert f.mask.sum() < box_area < 4 * f.mask.sum()


def test_trajectory_is_replayed_by_joint_name():
    c = CONDITIONS["pool_training_tank"]
    traj = _head(_trajectory("u_turn", c.id, 4.0), 6)
    with ClipRenderer(c, W, H, scene_rng=np.random.default_rng(0)) as r:
        frames = list(r.render_clip(traj, np.random.default_rng(0)))
        m, d = r.model, r.data
        hull = m.body("speaker/hull").id
        np.testing.assert_allclose(d.xpos[hull], traj.pos_m[-1], atol=1e-9)
        for i, leg in enumerate(("front_left", "mid_left", "hind_left")):
            q = d.qpos[m.joint(f"speaker/hip_{leg}").qposadr[0]]
            assert q == pytest.approx(traj.flipper_angle_rad[-1, i])
        with pytest.raises(ValueError, match="qpos"):
            next(
                r.render_clip(
                    dataclasses.replace(traj, qpos=traj.qpos[:, :7]), np.random.default_rng(0)
                )
            )
    assert len(frames) == 6


def test_bad_arguments_are_refused():
    c = CONDITIONS["pool_training_tank"]
    with pytest.raises(ValueError, match="layers"):
        ClipRenderer(c, W, H, scene_rng=np.random.default_rng(0), layers=frozenset({"normals"}))
    with pytest.raises(TypeError, match="Generator"):
        ClipRenderer(c, W, H, scene_rng=0)
    with pytest.raises(ValueError, match="size"):
        ClipRenderer(c, 8, H, scene_rng=np.random.default_rng(0))


def test_missing_gl_gives_an_error_naming_the_debian_packages():
    code = (
        "import numpy as np\n"
        "from aqua_sim.conditions import load_conditions\n"
        "from aqua_sim.render.gl import GLUnavailableError\n"
        "from aqua_sim.render.renderer import ClipRenderer\n"
        "c = load_conditions()['pool_training_tank']\n"
        "try:\n"
        "    ClipRenderer(c, 32, 24, scene_rng=np.random.default_rng(0))\n"
        "except GLUnavailableError as e:\n"
        "    print(e)\n"
    )
    # PyOpenGL pinned to OSMesa makes the EGL back end fail to load, on any machine.
    env = dict(os.environ, MUJOCO_GL="egl", PYOPENGL_PLATFORM="osmesa")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri" in out.stdout, out.stderr
    assert "libosmesa6" in out.stdout


_RENDER_IN_SUBPROCESS = (
    "import hashlib, numpy as np\n"
    "from aqua_sim.render import gl, renderer as render\n"
    "from aqua_sim.conditions import load_conditions\n"
    "from aqua_sim.sim.gestures import load_gestures\n"
    "from aqua_sim.sim.simulate import simulate_gesture\n"
    "c = load_conditions()['pool_outdoor_sunny']\n"
    "t = simulate_gesture(load_gestures()['yes'], rng=np.random.default_rng(0), water=c.water,\n"
    "                     fps=4.0, start_pos_m=c.start_pos_m)\n"
    "with render.ClipRenderer(c, 64, 48, scene_rng=np.random.default_rng(0)) as r:\n"
    "    frames = list(r.render_clip(t, np.random.default_rng(0)))[:3]\n"
    "digest = hashlib.sha256(b''.join(f.rgb.tobytes() for f in frames)).hexdigest()\n"
    "print(gl.ensure_backend(), digest, int(np.isfinite(frames[0].bbox_xyxy).all()),\n"
    "      float(frames[0].rgb.std()))\n"
)


def _egl_libraries() -> list[str]:
    """Paths of the EGL loader libraries the dynamic linker knows (``ldconfig -p``)."""
    out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    return sorted({ln.split("=>")[-1].strip() for ln in out.splitlines() if "libEGL" in ln})


def test_without_egl_rendering_falls_back_to_osmesa_with_the_same_frames():
    """A machine without EGL: the EGL libraries are hidden (bind-mounted over by /dev/null in a
    private mount namespace, which needs root), MUJOCO_GL is unset, and the renderer must pick
    OSMesa by itself and draw what an explicit MUJOCO_GL=osmesa draws."""
    libs = _egl_libraries()
    hide = "".join(f"mount --bind /dev/null {shlex.quote(lib)} && " for lib in libs)
    can_hide = (
        bool(libs and shutil.which("unshare"))
        and not subprocess.run(
            ["unshare", "-m", "sh", "-c", f"{hide}true"], capture_output=True
        ).returncode
    )
    if not can_hide:
        pytest.skip("needs the EGL libraries and a private mount namespace (unshare -m, root)")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    script = f'{hide}exec {shlex.quote(sys.executable)} -c "$AQUA_SIM_CODE"'
    env["AQUA_SIM_CODE"] = _RENDER_IN_SUBPROCESS
    fallback = subprocess.run(
        ["unshare", "-m", "sh", "-c", script], env=env, capture_output=True, text=True
    )
    assert fallback.returncode == 0, fallback.stderr
    explicit = subprocess.run(
        [sys.executable, "-c", _RENDER_IN_SUBPROCESS],
        env=dict(env, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa"),
        capture_output=True, text=True,
    )  # fmt: skip
    assert explicit.returncode == 0, explicit.stderr
    backend, digest, in_view, spread = fallback.stdout.split()
    assert backend == "osmesa", f"EGL still found with {libs} hidden"
    assert in_view == "1" and float(spread) > 5.0, "the robot in view on a non-blank frame"
    assert explicit.stdout.split() == ["osmesa", digest, in_view, spread]


# ------------------------------------------------------------------ the water, rendered


def _staged(condition_id: str, distance_m: float, colour: str | None = None, **visibility):
    """A condition with the listener at a fixed distance and no noise, snow or blur."""
    c = CONDITIONS[condition_id]
    return dataclasses.replace(
        c,
        robot=RobotLook(colour or c.robot.colour),
        camera=dataclasses.replace(
            c.camera,
            distance_m=(distance_m, distance_m),
            viewpoints=("side",),
            drift_m=0.0,
            bob_m=0.0,
            jitter_deg=0.0,
        ),  # fmt: skip
        sensor=dataclasses.replace(c.sensor, read_noise=0.0, shot_noise=0.0, blur_px=0.0),
        visibility=dataclasses.replace(c.visibility, marine_snow_per_m3=0.0, **visibility),
        light=dataclasses.replace(c.light, caustics=0.0),
    )


def _contrast(condition, gesture="yes") -> np.ndarray:
    """Per-channel |robot - surrounding water| (8-bit levels) on the first frame."""
    traj = _head(_trajectory(gesture, condition.id, 4.0), 1)
    f = _render(condition, traj, size=(160, 128))[0]
    assert f.mask.sum() > 10
    x0, y0, x1, y1 = f.bbox_xyxy
    wx, wy = x1 - x0, y1 - y0
    ring = np.zeros_like(f.mask)
    ring[max(0, int(y0 - wy)) : int(y1 + wy), max(0, int(x0 - wx)) : int(x1 + wx)] = True
    ring &= ~f.mask
    rgb = f.rgb.astype(float)
    return np.abs(rgb[f.mask].mean(0) - rgb[ring].mean(0))


def test_more_turbid_water_lowers_the_robot_contrast():
    clear = _contrast(_staged("reef_open_blue", 3.0, jerlov_type="I"))
    murky = _contrast(_staged("reef_open_blue", 3.0, jerlov_type="7C"))
    turbid = _contrast(_staged("reef_open_blue", 3.0, jerlov_type="9C", turbidity_scale=2.0))
    assert clear.max() > 30
    assert (murky < clear).all() and (turbid < murky).all()


def _robot_signal(condition) -> np.ndarray:
    """Per-channel light that comes from the robot itself (linear): a white shell minus a black
    one at the same pose, so the water's own light (backscatter) cancels out."""
    traj = _head(_trajectory("yes", condition.id, 4.0), 1)
    renders = []
    with ClipRenderer(
        condition, 160, 128, scene_rng=np.random.default_rng(0), layers=frozenset({"mask"})
    ) as r:
        for rgb in ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)):
            r.set_robot_colour(rgb)
            renders.append(next(r.render_clip(traj, np.random.default_rng(0))))
    white, black = renders
    shell = white.mask & black.mask & (np.abs(white.rgb.astype(int) - black.rgb).max(axis=2) > 0)
    assert shell.sum() > 20
    return srgb_to_linear(white.rgb[shell] / 255.0).mean(0) - srgb_to_linear(
        black.rgb[shell] / 255.0
    ).mean(0)


def test_red_fades_first_with_distance_in_ocean_water():
    near = _robot_signal(_staged("reef_open_blue", 1.5, jerlov_type="II"))
    far = _robot_signal(_staged("reef_open_blue", 5.0, jerlov_type="II"))
    kept = far / near
    assert (kept < 1).all()
    assert kept[0] < 0.8 * kept[1] and kept[0] < 0.8 * kept[2], kept


def test_turbid_water_hides_a_robot_5_m_away():
    near = _contrast(_staged("ocean_turbid_estuary", 1.5))
    far = _contrast(_staged("ocean_turbid_estuary", 5.0))
    assert near.max() > 8, "visible close up"
    assert far.max() < 2.5, f"still visible at 5 m: {far}"


def test_robot_colour_changes_without_recompiling():
    c = CONDITIONS["pool_training_tank"]
    traj = _head(_trajectory("yes", c.id, 4.0), 1)
    with ClipRenderer(
        c, 96, 72, scene_rng=np.random.default_rng(0), layers=frozenset({"mask"})
    ) as r:
        yellow = next(r.render_clip(traj, np.random.default_rng(0)))
        r.set_robot_colour((0.1, 0.3, 0.9))
        blue = next(r.render_clip(traj, np.random.default_rng(0)))
    robot = yellow.mask & blue.mask
    y, b = yellow.rgb[robot].astype(float).mean(0), blue.rgb[robot].astype(float).mean(0)
    assert y[0] > b[0] + 20 and b[2] > y[2] + 20


# ------------------------------------------------------------------ scenes and cameras


@pytest.mark.parametrize(
    "condition_id",
    ["pool_olympic_lanes", "ocean_kelp_forest", "reef_coral_garden", "lake_weed_bed"],
)
def test_scene_objects_leave_the_swimming_volume_clear(condition_id):
    c = CONDITIONS[condition_id]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # MuJoCo compiler warnings surface as UserWarning
        scene = compose_scene(c, np.random.default_rng(4), W, H)
    m = scene.model
    assert (m.geom_contype == 0).all() and (m.geom_conaffinity == 0).all()
    assert len(scene.placements) > 0
    for p in scene.placements:
        if p.kind in ("lane_line", "lane_rope"):
            assert p.height_m < 0.5
            continue
        r = math.hypot(p.pos_m[0], p.pos_m[1])
        assert p.height_m <= FLOOR_OBJECT_MAX_HEIGHT_M or r > CLEAR_RADIUS_M, p
    lo, hi = scene.camera_z_limits_m
    assert c.floor_z_m + FLOOR_OBJECT_MAX_HEIGHT_M < lo < -c.start_depth_m < hi < 0.0


def test_textures_are_distinct_and_tile():
    images = {
        name: make_texture(name, np.random.default_rng(0), 128).astype(float) for name in TEXTURES
    }
    names = list(images)
    for i, a in enumerate(names):
        img = images[a]
        assert img.shape == (128, 128, 3) and img.std() > 2
        for axis in (0, 1):  # the wrap-around step is no bigger than the steps inside
            steps = np.abs(np.diff(img, axis=axis)).mean(axis=(1 - axis, 2))
            first, last = np.take(img, 0, axis=axis), np.take(img, -1, axis=axis)
            assert np.abs(first - last).mean() <= 1.1 * steps.max() + 1, f"{a} does not tile"
        for b in names[i + 1 :]:
            assert (
                np.abs(img.mean((0, 1)) - images[b].mean((0, 1))).max() > 2
                or np.abs(img - images[b]).mean() > 10
            )


@pytest.mark.parametrize("view", VIEWPOINTS)
def test_viewpoints(view):
    c = CONDITIONS["reef_wall_dropoff"]  # deep start: every viewpoint is feasible
    cam = dataclasses.replace(c.camera, viewpoints=(view,), distance_m=(3.0, 3.0))
    n = 30
    speaker = np.tile(np.array(c.start_pos_m), (n, 1))
    quat = np.tile([1.0, 0, 0, 0], (n, 1))  # heading +x
    path = plan_camera(cam, speaker, quat, 10.0, (-40.0, -0.5), np.random.default_rng(1))
    rel = path.pos_m[0] - speaker[0]
    assert np.linalg.norm(rel) == pytest.approx(3.0, abs=0.35)
    elevation = math.degrees(math.asin(rel[2] / np.linalg.norm(rel)))
    azimuth = abs(math.degrees(math.atan2(rel[1], rel[0])))
    if view == "above":
        assert elevation > 40
    else:
        assert elevation < 40
        expected = {"head_on": 0, "side": 90, "oblique": 45, "behind": 180}[view]
        assert abs(azimuth - expected) <= 30
    # the camera looks at the speaker: its -z axis points at it
    forward = -path.rot[0][:, 2]
    assert forward @ (-rel / np.linalg.norm(rel)) > math.cos(math.radians(5))
    q = np.zeros(9)
    mujoco.mju_quat2Mat(q, path.quat[0])
    np.testing.assert_allclose(q.reshape(3, 3), path.rot[0], atol=1e-9)


def test_two_renderers_interleaved_give_the_same_frames_as_one_at_a_time():
    a_cond, b_cond = CONDITIONS["pool_dive_well"], CONDITIONS["lake_weed_bed"]
    a_traj = _head(_trajectory("yes", a_cond.id, 4.0), 3)
    b_traj = _head(_trajectory("yes", b_cond.id, 4.0), 3)
    alone_a, alone_b = _render(a_cond, a_traj), _render(b_cond, b_traj)
    with (
        ClipRenderer(a_cond, W, H, scene_rng=np.random.default_rng(1), layers={"mask"}) as ra,
        ClipRenderer(b_cond, W, H, scene_rng=np.random.default_rng(1), layers={"mask"}) as rb,
    ):
        pairs = zip(
            ra.render_clip(a_traj, np.random.default_rng(2)),
            rb.render_clip(b_traj, np.random.default_rng(2)),
            strict=True,
        )
        for k, (fa, fb) in enumerate(pairs):
            assert np.array_equal(fa.rgb, alone_a[k].rgb)
            assert np.array_equal(fb.rgb, alone_b[k].rgb)
        assert ra.last_path.viewpoint in a_cond.camera.viewpoints


def test_the_listener_stays_inside_the_pool():
    c = CONDITIONS["pool_night_lit"]
    scene = compose_scene(c, np.random.default_rng(0), W, H)
    limits = np.array(scene.camera_xy_limits_m)
    assert (limits < np.array(c.arena.half_size_m)).all()
    n = 20  # the speaker hovering by the side wall; a side view would put the camera behind it
    speaker = np.tile([0.0, limits[1] - 0.5, -c.start_depth_m], (n, 1))
    quat = np.tile([1.0, 0, 0, 0], (n, 1))
    cam = dataclasses.replace(c.camera, viewpoints=("side",), distance_m=(3.0, 3.0))
    for seed in range(6):
        rng = np.random.default_rng(seed)
        path = plan_camera(cam, speaker, quat, 10.0, scene.camera_z_limits_m, rng, tuple(limits))
        assert (np.abs(path.pos_m[:, :2]) <= limits + 1e-9).all()
        forward = -path.rot[:, :, 2]
        to_speaker = speaker - path.pos_m
        to_speaker /= np.linalg.norm(to_speaker, axis=1, keepdims=True)
        assert (np.einsum("ni,ni->n", forward, to_speaker) > math.cos(math.radians(5))).all()
