"""The clip renderer: replays a trajectory in one condition's scene, seen by the listener
camera, and applies the underwater image formation.

Per frame: one GL pass gives RGB and depth together; the robot's box comes from projecting its
geometry (checked against the depth buffer for occlusion), and so do its silhouette and visible
pixels, from which the robot's visibility in the final image is measured for every frame
(``render.visibility``); the segmentation mask costs a second, robot-only GL pass and is made
only when asked for.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Iterator

import mujoco
import numpy as np

from aqua_sim.conditions import Condition
from aqua_sim.render import gl
from aqua_sim.render.camera import NEAREST_M, CameraPath, plan_camera
from aqua_sim.render.optics import (
    ImageFormation,
    MarineSnow,
    PinholeCamera,
    WaterOptics,
    srgb_to_linear,
)
from aqua_sim.render.scene import ROBOT_GEOM_GROUP, ArenaScene, compose_scene
from aqua_sim.render.visibility import (
    CONTRAST_MIN_LEVELS,
    FrameVisibility,
    RobotSilhouette,
    predicted_contrast_levels,
    visible_range_m,
)
from aqua_sim.sim.robot import AQUA_XML
from aqua_sim.sim.trajectory import Trajectory

LAYERS = frozenset({"depth", "mask"})
_PROBE_FRAMES = 8  # frames spread over a clip, made in full to see whether the robot shows
_PROBE_MARGIN = 1.5  # a probe frame counts when its contrast clears the threshold by this much
_CLOSE_IN = 0.8  # each failed probe brings the listener this much closer
_MAX_PROBES = 8  # 0.8 ** 7 = 0.21: from 5 m to the nearest approach
_CLEAR = 3.0  # no probes where the optics predict this many times the probe's contrast far out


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
    visibility: FrameVisibility  # the robot's contrast against its surround in ``rgb``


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
        extra_robots: tuple[str, ...] = (),
    ):
        if not isinstance(scene_rng, np.random.Generator):
            raise TypeError("scene_rng must be a numpy.random.Generator")
        layers = frozenset(layers)
        if not layers <= LAYERS:
            raise ValueError(f"unknown layers {sorted(layers - LAYERS)}; valid: depth, mask")
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise ValueError(f"image size {width}x{height} outside 16-4096 px")
        self.condition, self.width, self.height, self.layers = condition, width, height, layers
        self.scene: ArenaScene = compose_scene(
            condition, scene_rng, width, height, extra_robots=extra_robots
        )
        m = self.model = self.scene.model
        self.data = mujoco.MjData(m)
        self._gl = gl.make_context(width, height)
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
        # More robots (a conversation's listener): prefix -> (src, dst) qpos indices.
        self._extra_qpos_maps = {p: _robot_qpos_map(m, p)[:2] for p in extra_robots}
        self._robot_geoms = self.scene.robot_geom_ids()
        self._box_geom, self._box_pts = _robot_points(m, self._robot_geoms)
        self.camera = PinholeCamera(width, height, math.radians(condition.camera.fovy_deg))
        self._silhouette = RobotSilhouette(m, self._robot_geoms, self.camera)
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
        self.stage_seconds = dict.fromkeys(
            ("gl", "mask", "box", "optics", "visibility", "probe"), 0.0
        )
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

    def set_robot_colour(self, rgb, prefix: str | None = None) -> None:
        """Recolours the speaker's shell (or that of the robot ``prefix``) for the next clips
        (display RGB 0-1); no recompile."""
        prefix = self.scene.robot_prefix if prefix is None else prefix
        self.model.mat_rgba[self.model.material(prefix + "shell").id, :3] = rgb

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

    def _plan(self, traj: Trajectory, rng: np.random.Generator, distance_scale: float):
        return plan_camera(
            self.condition.camera, traj.pos_m, traj.quat, traj.fps,
            self.scene.camera_z_limits_m, rng, self.scene.camera_xy_limits_m, distance_scale,
        )  # fmt: skip

    def _start_clip(self, traj: Trajectory, rng: np.random.Generator, distance_scale: float):
        """The listener's path and the clip's image formation (snow, caustics, noise), drawn
        from ``rng`` in that order."""
        cond = self.condition
        path = self._plan(traj, rng, distance_scale)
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
        return path, formation

    def _draw(
        self, traj: Trajectory, path: CameraPath, k: int, extra: dict | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """GL RGB (uint8, top row first) and metric depth of frame ``k``; ``extra``: the qpos
        per frame of other robots, by prefix."""
        m, d = self.model, self.data
        self._gl.make_current()  # another renderer may have drawn since the last frame
        d.qpos[self._qpos_dst] = traj.qpos[k][self._qpos_src]
        for prefix, qpos in (extra or {}).items():
            src, dst = self._extra_qpos_maps[prefix]
            d.qpos[dst] = qpos[k][src]
        m.cam_pos[self._cam_id] = path.pos_m[k]
        m.cam_quat[self._cam_id] = path.quat[k]
        mujoco.mj_forward(m, d)
        self._render(self._opt, self._rgb, self._raw)
        return np.ascontiguousarray(self._rgb[::-1]), self._metric_depth(self._raw[::-1])

    def _visible_scale(
        self, traj: Trajectory, rng: np.random.Generator, share: float, companions=None
    ) -> float:
        """How much closer than drawn the listener must be for probe frames to show the robot.

        A first guess comes from the optics (``visibility.visible_range_m``) with the robot's
        radiance as the GL pass lights it in the first frame; where that predicts a contrast
        far above the threshold even at the condition's farthest distance, that is all. Else a
        few frames spread over the clip are made in full (optics, snow, noise) on copies of
        ``rng`` and measured, and the listener closes in until ``share`` of them clear the
        contrast threshold with a margin.
        Copies of the generator leave the clip's own draws untouched: the clip made afterwards
        at the chosen scale is the one that was probed.
        """
        lo, hi = self.condition.camera.distance_m
        path = self._plan(traj, copy.deepcopy(rng), 1.0)
        rgb, depth = self._draw(traj, path, 0, None if companions is None else companions(path))
        pixels = self._silhouette.robot_pixels(self.data, path.pos_m[0], path.rot[0], depth)
        scale = 1.0
        target = _PROBE_MARGIN * CONTRAST_MIN_LEVELS
        if pixels is not None and pixels[1].any():
            crop, seen, _ = pixels
            radiance = srgb_to_linear(rgb[crop][seen] / 255.0).mean(axis=0)
            o = self.optics
            reach = visible_range_m(
                radiance, o.beta_d_per_m, o.beta_b_per_m, o.b_inf, target_levels=target,
                longest_m=hi,
            )  # fmt: skip
            scale = min(1.0, reach / hi)
            far = predicted_contrast_levels(hi, radiance, o.beta_d_per_m, o.beta_b_per_m, o.b_inf)
            if far >= _CLEAR * target:  # clear water: the robot stands out even at the far end
                return 1.0
        frames = np.unique(np.linspace(0, traj.num_frames - 1, _PROBE_FRAMES).round().astype(int))
        for _ in range(_MAX_PROBES):
            probe_rng = copy.deepcopy(rng)
            path, formation = self._start_clip(traj, probe_rng, scale)
            extra = {} if companions is None else companions(path)
            passed = 0
            for k in frames:
                rgb, depth = self._draw(traj, path, k, extra)
                t = float(traj.t_s[k])
                image = formation.apply(
                    rgb, depth, path.pos_m[k], path.rot[k], t, probe_rng, self.far_m
                )
                v = self._silhouette.measure(self.data, path.pos_m[k], path.rot[k], depth, image)
                passed += v.visible and v.contrast_levels >= target
            if passed >= share * len(frames) or path.distance_m <= NEAREST_M:
                break
            scale *= _CLOSE_IN
        return scale

    def render_clip(
        self,
        traj: Trajectory,
        rng: np.random.Generator,
        *,
        companions=None,
        min_visibility: float = 0.0,
    ) -> Iterator[RenderedFrame]:
        """Replays ``traj`` (robot qpos per frame) and yields one frame per trajectory frame.

        ``companions(camera_path)``, when given, returns the qpos per frame (robot-only layout,
        ``[N, nq]``) of each extra robot by prefix, placed once the camera's path is known.
        With ``min_visibility`` > 0 the listener first closes in as far as probe frames say it
        must for the robot to be visible in that share of the frames (``_visible_scale``); the
        frames' ``visibility`` says whether it was.
        """
        if self._gl is None:
            raise RuntimeError("render_clip() after close()")
        if traj.qpos.ndim != 2 or traj.qpos.shape[1] != self._robot_nq:
            raise ValueError(
                f"trajectory qpos has shape {traj.qpos.shape}; expected (N, {self._robot_nq}), "
                "the robot model's qpos"
            )
        scale = 1.0
        if min_visibility > 0.0:
            t0 = time.perf_counter()
            scale = self._visible_scale(traj, rng, min_visibility, companions)
            self.stage_seconds["probe"] += time.perf_counter() - t0
        path, formation = self._start_clip(traj, rng, scale)
        self.last_path = path
        extra = {} if companions is None else companions(path)
        d = self.data
        clock = self.stage_seconds
        for k in range(traj.num_frames):
            t0 = time.perf_counter()
            rgb, depth = self._draw(traj, path, k, extra)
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
            visibility = self._silhouette.measure(d, path.pos_m[k], path.rot[k], depth, image)
            t5 = time.perf_counter()
            clock["gl"] += t1 - t0
            clock["mask"] += t2 - t1
            clock["box"] += t3 - t2
            clock["optics"] += t4 - t3
            clock["visibility"] += t5 - t4
            yield RenderedFrame(
                index=k,
                t_s=t,
                rgb=image,
                depth_m=depth if "depth" in self.layers else None,
                mask=mask,
                camera_pos_m=path.pos_m[k].copy(),
                camera_quat=path.quat[k].copy(),
                bbox_xyxy=box,
                visibility=visibility,
            )
