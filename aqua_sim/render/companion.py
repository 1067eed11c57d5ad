"""The listener robot of a conversation, placed in front of the camera, partly in view.

The camera is an observer hovering just behind the listener: the listener's hull sits
``LISTENER_OFFSET_M`` from the camera (in camera axes: right, up, backward), its nose along
the camera's line of sight towards the speaker, so its back and rear flippers show at the
bottom of the frame. When it answers, its own simulated motion (attitude and displacement
relative to where its flight started, flippers as flown) is applied about that anchor, so a
YES nods in front of the camera.
"""

from __future__ import annotations

import numpy as np

from aqua_sim.sim import robot, rotations
from aqua_sim.sim.trajectory import Trajectory

LISTENER_PREFIX = "listener/"
LISTENER_OFFSET_M = np.array([0.0, -0.42, -0.95])  # camera frame: x right, y up, z backward


def _camera_to_body_axes(rot: np.ndarray) -> np.ndarray:
    """Body axes (forward, left, up) of a robot looking where a camera (columns right, up,
    backward) looks."""
    return np.stack([-rot[:, 2], -rot[:, 0], rot[:, 1]], axis=1)


def listener_qpos(
    camera_pos_m: np.ndarray, camera_rot: np.ndarray, flight: Trajectory
) -> np.ndarray:
    """Per-frame robot-only qpos ``[N, nq]`` of the listener: ``flight``'s joints, its free
    joint moved to the anchor in front of the camera (module docstring)."""
    adr = robot.RobotState(robot.load_model()).qpos_adr
    qpos = np.array(flight.qpos, dtype=float, copy=True)
    start_rot = rotations.to_matrix(flight.quat[0])
    for k in range(len(qpos)):
        anchor = _camera_to_body_axes(camera_rot[k])
        relative = start_rot.T @ rotations.to_matrix(flight.quat[k])
        moved = start_rot.T @ (flight.pos_m[k] - flight.pos_m[0])
        qpos[k, adr : adr + 3] = (
            camera_pos_m[k] + camera_rot[k] @ LISTENER_OFFSET_M + anchor @ moved
        )
        quat = np.empty(4)
        _mat2quat(anchor @ relative, quat)
        qpos[k, adr + 3 : adr + 7] = quat
    return qpos


def _mat2quat(matrix: np.ndarray, out: np.ndarray) -> None:
    import mujoco

    mujoco.mju_mat2Quat(out, np.ascontiguousarray(matrix).ravel())
