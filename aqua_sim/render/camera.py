"""The listener camera: where the listening robot hovers and looks in every frame of a clip.

The listener keeps station on a smoothed track of the speaker at a distance and viewpoint drawn
from the condition's :class:`~aqua_sim.conditions.CameraSpec`, with slow drift, bob and aim
jitter, and aims at a faster-smoothed track so that the speaker stays in frame. In water too
murky to see the speaker from there, the renderer asks for a ``distance_scale`` below 1: the
listener closes in (never nearer than ``NEAREST_M``), as a diver or robot would.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from aqua_sim.conditions import CAMERA_DISTANCE_LIMITS_M, CameraSpec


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
    # Straight down on the speaker, the paper's 90 deg pitch view of conversations; not a
    # condition file's choice (conditions.VIEWPOINTS), conversations set it per clip.
    "top": ((-180.0, 180.0), (84.0, 88.0)),
}
_AIM_TAU_S = 0.35  # the listener's gaze follows the speaker with this lag
_STATION_TAU_S = 2.5  # and its station-keeping follows more slowly
#: The closest the listener comes to see the speaker in murky water (m). Seen from the side from
#: here, the hull (0.68 m with its dome) spans about 60 deg, more than the 54 deg width of a 44 deg
#: camera, so its ends may leave the frame; only the murkiest shipped water needs this close.
NEAREST_M = 0.7
_FOLLOW_SLACK = 1.25  # and lets it get at most this much farther than its station distance


@dataclasses.dataclass(frozen=True)
class CameraPath:
    viewpoint: str
    distance_m: float  # station-keeping distance: the drawn one times the scale
    distance_scale: float  # distance / the drawn one: < 1 where the listener closed in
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
    distance_scale: float = 1.0,
) -> CameraPath:
    """Where the listener hovers and looks, every frame: at a distance and viewpoint drawn from
    ``cam``, station-keeping on a smoothed track of the speaker with slow drift and bob, and
    aiming at a faster-smoothed track so the speaker stays in frame. The camera stays within
    ``z_limits_m`` (lowest, highest) and within +-``xy_limits_m`` (pool walls). The drawn
    distance is multiplied by ``distance_scale`` (at least ``NEAREST_M``); the random draws do
    not depend on it, so a closer path of the same clip differs from it in distance only."""
    n = len(speaker_pos_m)
    t = np.arange(n) / fps
    drawn = distance = float(rng.uniform(*cam.distance_m))
    if distance_scale != 1.0:
        distance = max(NEAREST_M, distance * distance_scale)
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
    # A listener that had to close in to see the speaker also keeps it from swimming off.
    nearest = min(CAMERA_DISTANCE_LIMITS_M[0], 0.85 * distance)
    farthest = CAMERA_DISTANCE_LIMITS_M[1]
    if distance_scale < 1.0:
        farthest = min(farthest, _FOLLOW_SLACK * distance)
    pos = speaker_pos_m + rel / rng_m * np.clip(rng_m, nearest, farthest)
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
    return CameraPath(view, distance, distance / drawn, pos, rot, quat)
