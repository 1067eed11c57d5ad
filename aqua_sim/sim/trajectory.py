"""The simulated motion of one gesture instance, sampled at the video frame rate.

This is the contract between the simulation (``simulate.py``) and everything downstream (the
renderer replays ``qpos``; the dataset writer stores the rest as ground truth). Arrays are
indexed by frame; positions are in the world frame (z up, water surface at z = 0), quaternions
are (w, x, y, z) and rotate body vectors into the world frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from aqua_sim.sim import rotations


@dataclasses.dataclass(frozen=True)
class SegmentRecord:
    """What the robot achieved at the end of one flattened gesture segment."""

    index: int
    t_end_s: float
    target_quat: np.ndarray  # (4,) attitude the config asks for at the segment end
    achieved_quat: np.ndarray  # (4,) body attitude at the control tick nearest t_end_s
    commanded_rotation_rad: np.ndarray  # (3,) roll, pitch, yaw increments of the segment
    accumulated_rotation_rad: np.ndarray  # (3,) achieved rotation about roll, pitch, yaw axes

    @property
    def orientation_error_rad(self) -> float:
        """Geodesic angle between the achieved and the asked-for attitude."""
        return rotations.angle_between(self.target_quat, self.achieved_quat)


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Per-frame state of the speaker robot; every array has ``len(t_s)`` rows."""

    fps: float
    t_s: np.ndarray  # (N,) frame times, starting at 0
    pos_m: np.ndarray  # (N, 3) hull frame origin, world
    quat: np.ndarray  # (N, 4) hull attitude (w, x, y, z)
    lin_vel_m_s: np.ndarray  # (N, 3) hull velocity, world frame
    body_rate_rad_s: np.ndarray  # (N, 3) angular velocity, body frame
    flipper_angle_rad: np.ndarray  # (N, 6) hip angles in LEG_NAMES order
    setpoint_quat: np.ndarray  # (N, 4) attitude setpoint
    surge_cmd: np.ndarray  # (N,) commanded surge, fraction of maximum in [-1, 1]
    heave_cmd: np.ndarray  # (N,) commanded heave, fraction of maximum in [-1, 1]
    qpos: np.ndarray  # (N, nq) full MuJoCo qpos of the robot model, for replay
    segments: tuple[SegmentRecord, ...]
    info: dict  # gesture name, seed, variation actually drawn, water parameters

    @property
    def num_frames(self) -> int:
        return len(self.t_s)

    @property
    def duration_s(self) -> float:
        return float(self.num_frames / self.fps)

    def ground_truth(self) -> dict[str, np.ndarray]:
        """Per-frame arrays for the dataset's ``ground_truth/<clip>.npz``."""
        return {
            "t": self.t_s,
            "pos": self.pos_m,
            "quat": self.quat,
            "lin_vel": self.lin_vel_m_s,
            "body_rates": self.body_rate_rad_s,
            "flipper_angles": self.flipper_angle_rad,
            "setpoint_quat": self.setpoint_quat,
            "surge_cmd": self.surge_cmd,
            "heave_cmd": self.heave_cmd,
        }
