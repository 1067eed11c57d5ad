"""Off-screen rendering of one condition: the GL back end, the listener camera, and the clip
renderer that replays a trajectory and applies the underwater image formation.

GL: ``MUJOCO_GL`` is chosen when this module is imported, before it imports MuJoCo: an explicit
``MUJOCO_GL=egl|osmesa`` is kept; otherwise EGL is tried, then OSMesa, each in a short-lived
subprocess (so this process makes no GL context), and the choice is written to the environment,
where worker processes started with spawn inherit it without probing again. The GL context
itself is made per ``ClipRenderer`` from the chosen back end's class, so the choice holds even
if another module imported MuJoCo first. Workers must be started with spawn (or forkserver):
a process forked from one that holds a GL context hangs. Call ``limit_render_threads(1)`` in each
worker before its first renderer: Mesa's llvmpipe otherwise spreads one renderer over ~1.5
cores.

Per frame: one GL pass gives RGB and depth together; the robot's box comes from projecting its
geometry (checked against the depth buffer for occlusion); the segmentation mask costs a second,
cheap robot-only pass and is made only when asked for.
"""

from __future__ import annotations

import os
import subprocess
import sys

_GL_PACKAGES = {
    "egl": "libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri",
    "osmesa": "libosmesa6",
}
_PROBE = "from mujoco.{0} import GLContext\nc = GLContext(8, 8)\nc.make_current()\nc.free()\n"
_probe_errors: dict[str, str] = {}


def select_gl_backend() -> str | None:
    """Chooses MUJOCO_GL (EGL first, OSMesa fallback) and exports it; None if neither works."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen in ("egl", "osmesa", "glfw"):
        return chosen
    for backend in ("egl", "osmesa"):
        env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
        try:
            probe = subprocess.run(
                [sys.executable, "-c", _PROBE.format(backend)],
                env=env, capture_output=True, text=True, timeout=120,
            )  # fmt: skip
        except (OSError, subprocess.TimeoutExpired) as exc:
            _probe_errors[backend] = str(exc)
            continue
        if probe.returncode == 0:
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
        lines = probe.stderr.strip().splitlines()
        _probe_errors[backend] = lines[-1] if lines else f"exit status {probe.returncode}"
    return None


GL_BACKEND = select_gl_backend()

# ruff: noqa: E402  (MuJoCo must be imported after MUJOCO_GL is chosen)
import dataclasses
import math
import time
from collections.abc import Iterator

import cv2
import mujoco
import numpy as np

from aqua_sim.conditions import CAMERA_DISTANCE_LIMITS_M, CameraSpec, Condition
from aqua_sim.optics import ImageFormation, MarineSnow, PinholeCamera, WaterOptics
from aqua_sim.robot import AQUA_XML
from aqua_sim.scene import ROBOT_GEOM_GROUP, ArenaScene, compose_scene
from aqua_sim.trajectory import Trajectory

LAYERS = frozenset({"depth", "mask"})
_contexts_made = 0


class GLUnavailableError(RuntimeError):
    """No OpenGL back end works in this process."""


def gl_unavailable_message(backend: str | None, error: str = "") -> str:
    tried = "; ".join(f"{b}: {e}" for b, e in _probe_errors.items()) or error
    return (
        f"no working OpenGL for MuJoCo's off-screen renderer (MUJOCO_GL={backend or 'unset'}"
        f"{'; ' + tried if tried else ''}). Install the system libraries, e.g. on Debian:\n"
        f"  EGL (preferred):  apt-get install {_GL_PACKAGES['egl']}\n"
        f"  OSMesa fallback:  apt-get install {_GL_PACKAGES['osmesa']}\n"
        "then run again (or set MUJOCO_GL=egl / MUJOCO_GL=osmesa explicitly)."
    )


def limit_render_threads(threads: int) -> None:
    """Caps this process's render threads: Mesa llvmpipe (LP_NUM_THREADS, read when the first GL
    context is made, so call this before the first ClipRenderer) and OpenCV, whose thread pool
    only adds overhead on images this small. Dataset workers call it with 1."""
    if _contexts_made and os.environ.get("LP_NUM_THREADS") != str(int(threads)):
        raise RuntimeError("limit_render_threads() must be called before the first ClipRenderer")
    os.environ["LP_NUM_THREADS"] = str(int(threads))
    cv2.setNumThreads(int(threads))


def _make_gl_context(width: int, height: int):
    global _contexts_made
    threads = os.environ.get("LP_NUM_THREADS", "")
    if threads.isdigit() and int(threads) > 0:  # a capped worker: cap OpenCV's pool the same
        cv2.setNumThreads(int(threads))
    backend = os.environ.get("MUJOCO_GL", GL_BACKEND or "").strip().lower()
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        elif backend == "glfw":
            from mujoco.glfw import GLContext
        else:
            raise GLUnavailableError(gl_unavailable_message(GL_BACKEND))
        context = GLContext(width, height)
        context.make_current()
    except GLUnavailableError:
        raise
    except Exception as exc:  # ImportError, OSError, EGL errors: all mean "no GL here"
        raise GLUnavailableError(gl_unavailable_message(backend, repr(exc))) from exc
    _contexts_made += 1
    return context


# ------------------------------------------------------------------ the listener camera


def _look_at(eye: np.ndarray, target: np.ndarray, roll_rad: float) -> np.ndarray:
    """Camera-to-world rotation (columns: right, up, backward), MuJoCo's camera convention."""
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:  # looking straight up or down
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    right, up = c * right + s * up, -s * right + c * up
    return np.stack([right, up, -forward], axis=1)


def _smooth(x: np.ndarray, dt_s: float, tau_s: float) -> np.ndarray:
    """Causal first-order low-pass of a (N, 3) track, starting on its first sample."""
    alpha = 1.0 - math.exp(-dt_s / tau_s)
    out = np.empty_like(x)
    out[0] = x[0]
    for k in range(1, len(x)):
        out[k] = out[k - 1] + alpha * (x[k] - out[k - 1])
    return out


def _wobble(rng: np.random.Generator, t: np.ndarray, amplitude: float, f_lo: float, f_hi: float):
    """A sum of two sinusoids of random frequency (Hz) and phase, peak about ``amplitude``."""
    out = np.zeros_like(t)
    for _ in range(2):
        f, phase = rng.uniform(f_lo, f_hi), rng.uniform(0, 2 * np.pi)
        out += 0.5 * amplitude * np.sin(2 * np.pi * f * t + phase)
    return out


#: Azimuth offset from the speaker's heading and elevation ranges (degrees) per viewpoint.
_VIEWS = {
    "head_on": ((-20.0, 20.0), (-8.0, 15.0)),
    "side": ((70.0, 110.0), (-8.0, 15.0)),
    "oblique": ((30.0, 60.0), (10.0, 35.0)),
    "behind": ((155.0, 205.0), (-5.0, 15.0)),
    "above": ((-180.0, 180.0), (45.0, 75.0)),
}
_AIM_TAU_S = 0.35  # the listener's gaze follows the speaker with this lag
_STATION_TAU_S = 2.5  # and its station-keeping follows more slowly


@dataclasses.dataclass(frozen=True)
class CameraPath:
    viewpoint: str
    distance_m: float
    pos_m: np.ndarray  # (N, 3) world
    rot: np.ndarray  # (N, 3, 3) camera to world, columns right, up, backward
    quat: np.ndarray  # (N, 4) (w, x, y, z) of ``rot``


def plan_camera(
    cam: CameraSpec,
    speaker_pos_m: np.ndarray,
    speaker_quat: np.ndarray,
    fps: float,
    z_limits_m: tuple[float, float],
    rng: np.random.Generator,
    xy_limits_m: tuple[float, float] = (np.inf, np.inf),
) -> CameraPath:
    """Where the listener hovers and looks, every frame: at a distance and viewpoint drawn from
    ``cam``, station-keeping on a smoothed track of the speaker with slow drift and bob, and
    aiming at a faster-smoothed track so the speaker stays in frame. The camera stays within
    ``z_limits_m`` (lowest, highest) and within +-``xy_limits_m`` (pool walls)."""
    n = len(speaker_pos_m)
    t = np.arange(n) / fps
    distance = float(rng.uniform(*cam.distance_m))
    view = cam.viewpoints[int(rng.integers(len(cam.viewpoints)))]
    (az_lo, az_hi), (el_lo, el_hi) = _VIEWS[view]
    az = math.radians(rng.uniform(az_lo, az_hi)) * (1 if rng.random() < 0.5 else -1)
    el = math.radians(rng.uniform(el_lo, el_hi))
    z0 = speaker_pos_m[0, 2]
    lo, hi = z_limits_m
    el_min = math.asin(float(np.clip((lo - z0) / distance, -1, 1)))
    el_max = math.asin(float(np.clip((hi - z0) / distance, -1, 1)))
    el = float(np.clip(el, el_min, el_max))
    w, x, y, z = speaker_quat[0]
    heading = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    yaw = heading + az
    offset = distance * np.array(
        [math.cos(el) * math.cos(yaw), math.cos(el) * math.sin(yaw), math.sin(el)]
    )
    station = _smooth(speaker_pos_m, 1 / fps, _STATION_TAU_S)
    aim = _smooth(speaker_pos_m, 1 / fps, _AIM_TAU_S)
    pos = station + offset
    for axis in range(3):
        pos[:, axis] += _wobble(rng, t, cam.drift_m, 0.03, 0.15)
    pos[:, 2] += _wobble(rng, t, cam.bob_m, 0.2, 0.5)
    # Back off if the speaker swims at the camera, close in if it swims away; stay in the water
    # column (and inside pool walls).
    rel = pos - speaker_pos_m
    rng_m = np.linalg.norm(rel, axis=1, keepdims=True)
    pos = speaker_pos_m + rel / rng_m * np.clip(rng_m, *CAMERA_DISTANCE_LIMITS_M)
    pos[:, 2] = np.clip(pos[:, 2], lo, hi)
    pos[:, :2] = np.clip(pos[:, :2], -np.asarray(xy_limits_m), np.asarray(xy_limits_m))
    jitter = math.radians(cam.jitter_deg)
    yaw_j, pitch_j, roll_j = (_wobble(rng, t, jitter, 0.2, 0.8) for _ in range(3))
    rot = np.empty((n, 3, 3))
    quat = np.empty((n, 4))
    for k in range(n):
        r = _look_at(pos[k], aim[k], roll_j[k])
        cy, sy, cp, sp = (
            math.cos(yaw_j[k]),
            math.sin(yaw_j[k]),
            math.cos(pitch_j[k]),
            math.sin(pitch_j[k]),
        )
        wobble = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]]) @ np.array(
            [[1, 0, 0], [0, cp, -sp], [0, sp, cp]]
        )
        rot[k] = r @ wobble
        mujoco.mju_mat2Quat(quat[k], rot[k].ravel())
    return CameraPath(view, distance, pos, rot, quat)


# ------------------------------------------------------------------ the clip renderer


@dataclasses.dataclass(frozen=True)
class RenderedFrame:
    index: int
    t_s: float
    rgb: np.ndarray  # (H, W, 3) uint8, after underwater image formation
    depth_m: np.ndarray | None  # (H, W) float32 depth along the optical axis, inf = no geometry
    mask: np.ndarray | None  # (H, W) bool, robot pixels that are visible
    camera_pos_m: np.ndarray  # (3,) world
    camera_quat: np.ndarray  # (4,) (w, x, y, z), camera frame x right, y up, looking along -z
    bbox_xyxy: np.ndarray  # (4,) robot box in pixels (x0, y0, x1, y1); NaN when not visible


def _robot_qpos_map(model: mujoco.MjModel, prefix: str) -> tuple[np.ndarray, np.ndarray, int]:
    """Indices that copy a robot-only qpos (aqua.xml's joint order) into the composed model."""
    robot = mujoco.MjModel.from_xml_path(str(AQUA_XML))
    src, dst = [], []
    for j in range(robot.njnt):
        name = robot.joint(j).name
        size = {0: 7, 1: 4}.get(int(robot.jnt_type[j]), 1)  # free, ball, hinge/slide
        a, b = int(robot.jnt_qposadr[j]), int(model.joint(prefix + name).qposadr[0])
        src += range(a, a + size)
        dst += range(b, b + size)
    return np.array(src), np.array(dst), robot.nq


def _robot_points(model: mujoco.MjModel, geom_ids: np.ndarray, per_geom: int = 96):
    """Points on the robot's geoms for projecting its box: (N,) geom ids and (N, 3) positions in
    those geoms' frames (mesh vertices, thinned; corners of the bounding box otherwise)."""
    ids, points = [], []
    for g in geom_ids:
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = model.geom_dataid[g]
            adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            pts = model.mesh_vert[adr : adr + num][:: max(1, num // per_geom)].astype(float)
        else:  # cylinders and boxes
            half = model.geom_aabb[g, 3:]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            pts = model.geom_aabb[g, :3] + corners * half
        ids.append(np.full(len(pts), g))
        points.append(pts)
    return np.concatenate(ids), np.concatenate(points)


class ClipRenderer:
    """Renders clips of the speaker in one condition's scene, one GL context per instance."""

    def __init__(
        self,
        condition: Condition,
        width: int = 320,
        height: int = 256,
        *,
        scene_rng: np.random.Generator,
        layers: frozenset[str] = frozenset(),
    ):
        if not isinstance(scene_rng, np.random.Generator):
            raise TypeError("scene_rng must be a numpy.random.Generator")
        layers = frozenset(layers)
        if not layers <= LAYERS:
            raise ValueError(f"unknown layers {sorted(layers - LAYERS)}; valid: depth, mask")
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise ValueError(f"image size {width}x{height} outside 16-4096 px")
        self.condition, self.width, self.height, self.layers = condition, width, height, layers
        self.scene: ArenaScene = compose_scene(condition, scene_rng, width, height)
        m = self.model = self.scene.model
        self.data = mujoco.MjData(m)
        self._gl = _make_gl_context(width, height)
        self._ctx = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_50)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # reverse Z: 1 near, 0 far
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._scn = mujoco.MjvScene(m, maxgeom=m.ngeom + 50)
        flags = self._scn.flags
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        flags[mujoco.mjtRndFlag.mjRND_FOG] = 0  # the water is done in optics.py
        flags[mujoco.mjtRndFlag.mjRND_HAZE] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(condition.quality.shadow_size_px > 0)
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[:] = 0
        self._opt.geomgroup[0] = self._opt.geomgroup[ROBOT_GEOM_GROUP] = 1
        self._opt_robot = mujoco.MjvOption()
        self._opt_robot.geomgroup[:] = 0
        self._opt_robot.geomgroup[ROBOT_GEOM_GROUP] = 1
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = self._cam_id = m.camera(self.scene.camera_name).id
        prefix = self.scene.robot_prefix
        self._qpos_src, self._qpos_dst, self._robot_nq = _robot_qpos_map(m, prefix)
        self._robot_geoms = self.scene.robot_geom_ids()
        self._box_geom, self._box_pts = _robot_points(m, self._robot_geoms)
        self.camera = PinholeCamera(width, height, math.radians(condition.camera.fovy_deg))
        self.optics = WaterOptics.from_visibility(condition.visibility, condition.start_depth_m)
        extent = m.stat.extent
        near, far = m.vis.map.znear * extent, m.vis.map.zfar * extent
        # Reverse-Z depth read back (raw 1 at the near plane, 0 at the far plane and where
        # nothing was drawn): metric depth along the optical axis = d / (raw + c).
        self._depth_c = np.float32(near / (far - near))
        self._depth_d = np.float32(far * near / (far - near))
        self.far_m = float(far)
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._raw = np.empty((height, width), np.float32)
        self._raw_robot = np.empty((height, width), np.float32)
        #: Seconds spent per stage since construction (benchmarks read these; no effect on output).
        self.stage_seconds = dict.fromkeys(("gl", "mask", "box", "optics"), 0.0)
        #: The listener's path of the latest clip (viewpoint, distance, poses), for metadata.
        self.last_path: CameraPath | None = None

    # -- lifecycle -----------------------------------------------------------------------------

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
            self._ctx.free()
            self._gl.free()
            self._gl = None

    def __enter__(self) -> ClipRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: the GL library may be gone already
            pass

    def set_robot_colour(self, rgb) -> None:
        """Recolours the shell for the next clips (display RGB 0-1); no recompile."""
        self.model.mat_rgba[self.model.material(self.scene.robot_prefix + "shell").id, :3] = rgb

    # -- one frame -----------------------------------------------------------------------------

    def _metric_depth(self, raw: np.ndarray) -> np.ndarray:
        depth = self._depth_d / (raw + self._depth_c)
        depth[raw <= 0.0] = np.inf
        return depth

    def _render(self, opt: mujoco.MjvOption, rgb: np.ndarray | None, raw: np.ndarray) -> None:
        mujoco.mjv_updateScene(
            self.model, self.data, opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scn
        )
        mujoco.mjr_render(self._rect, self._scn, self._ctx)
        mujoco.mjr_readPixels(rgb, raw, self._rect, self._ctx)

    def _robot_box(self, cam_pos, cam_rot, depth) -> np.ndarray:
        d = self.data
        rot = d.geom_xmat[self._box_geom].reshape(-1, 3, 3)
        world = d.geom_xpos[self._box_geom] + np.einsum("nij,nj->ni", rot, self._box_pts)
        cam_pts = (world - cam_pos) @ cam_rot
        uv, z = self.camera.project(cam_pts)
        front = z > 0.05
        uv, z = uv[front], z[front]
        inside = (
            (uv[:, 0] >= 0) & (uv[:, 0] < self.width) & (uv[:, 1] >= 0) & (uv[:, 1] < self.height)
        )
        if not inside.any():
            return np.full(4, np.nan)
        col, row = uv[inside, 0].astype(int), uv[inside, 1].astype(int)
        if not (z[inside] <= depth[row, col] * 1.01 + 0.03).any():  # all hidden behind scenery
            return np.full(4, np.nan)
        lo = np.clip(uv.min(axis=0), 0, [self.width, self.height])
        hi = np.clip(uv.max(axis=0), 0, [self.width, self.height])
        return np.array([lo[0], lo[1], hi[0], hi[1]])

    def render_clip(self, traj: Trajectory, rng: np.random.Generator) -> Iterator[RenderedFrame]:
        """Replays ``traj`` (robot qpos per frame) and yields one frame per trajectory frame."""
        if self._gl is None:
            raise RuntimeError("render_clip() after close()")
        if traj.qpos.ndim != 2 or traj.qpos.shape[1] != self._robot_nq:
            raise ValueError(
                f"trajectory qpos has shape {traj.qpos.shape}; expected (N, {self._robot_nq}), "
                "the robot model's qpos"
            )
        cond = self.condition
        path = plan_camera(
            cond.camera, traj.pos_m, traj.quat, traj.fps, self.scene.camera_z_limits_m, rng,
            self.scene.camera_xy_limits_m,
        )  # fmt: skip
        self.last_path = path
        snow = None
        if cond.visibility.marine_snow_per_m3 > 0:
            snow = MarineSnow(
                rng, cond.visibility.marine_snow_per_m3, cond.visibility.snow_size_mm,
                np.asarray(cond.current_m_s), path.pos_m[0],
            )  # fmt: skip
        formation = ImageFormation(
            self.camera, self.optics, rng,
            caustics=cond.light.caustics, caustic_size_m=cond.light.caustic_size_m, snow=snow,
            read_noise=cond.sensor.read_noise, shot_noise=cond.sensor.shot_noise,
            blur_px=cond.sensor.blur_px,
        )  # fmt: skip
        m, d = self.model, self.data
        self._gl.make_current()
        clock = self.stage_seconds
        for k in range(traj.num_frames):
            t0 = time.perf_counter()
            self._gl.make_current()  # another renderer may have drawn since the last frame
            d.qpos[self._qpos_dst] = traj.qpos[k][self._qpos_src]
            m.cam_pos[self._cam_id] = path.pos_m[k]
            m.cam_quat[self._cam_id] = path.quat[k]
            mujoco.mj_forward(m, d)
            self._render(self._opt, self._rgb, self._raw)
            rgb = np.ascontiguousarray(self._rgb[::-1])
            depth = self._metric_depth(self._raw[::-1])
            t1 = time.perf_counter()
            mask = None
            if "mask" in self.layers:
                self._scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
                self._render(self._opt_robot, None, self._raw_robot)
                self._scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 0
                robot_depth = self._metric_depth(self._raw_robot[::-1])
                mask = np.isfinite(robot_depth) & (robot_depth <= depth * 1.001 + 0.005)
            t2 = time.perf_counter()
            box = self._robot_box(path.pos_m[k], path.rot[k], depth)
            t3 = time.perf_counter()
            t = float(traj.t_s[k])
            image = formation.apply(rgb, depth, path.pos_m[k], path.rot[k], t, rng, self.far_m)
            t4 = time.perf_counter()
            clock["gl"] += t1 - t0
            clock["mask"] += t2 - t1
            clock["box"] += t3 - t2
            clock["optics"] += t4 - t3
            yield RenderedFrame(
                index=k,
                t_s=t,
                rgb=image,
                depth_m=depth if "depth" in self.layers else None,
                mask=mask,
                camera_pos_m=path.pos_m[k].copy(),
                camera_quat=path.quat[k].copy(),
                bbox_xyxy=box,
            )
