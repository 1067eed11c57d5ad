"""Flipper propulsion: allocation of a body wrench to six vectored flippers, and their motion.

Each flipper is a plate on a hip hinge about the body's lateral (y) axis. Oscillating it about
an offset angle pushes water towards its tip, so the mean thrust points from the tip back to
the hip: with hinge angle q = 0 the plate trails aft (-x) and the thrust is forward (+x);
q = +pi/2 points the plate up and thrusts down. The offset sets the thrust direction in the
body x-z plane; the amplitude sets its magnitude, T = T_max (A / A_max)^2 (thrust of an
oscillating foil grows with the square of its tip speed).

Allocation. A flipper at hip (x_i, y_i, 0) with thrust (fx_i, 0, fz_i) contributes
surge fx_i, heave fz_i, roll y_i fz_i, pitch -x_i fz_i and yaw -y_i fx_i. The x and z
components decouple: [surge, yaw] = A_x fx and [heave, roll, pitch] = A_z fz, solved by
minimum-norm pseudo-inverses. Attitude torques have priority: they are allocated first and
scaled down only if they alone exceed a flipper's limit; surge and heave then get the remaining
thrust capacity. Sway is not controllable (no flipper thrusts along y).
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class FlipperParams:
    """Propulsion limits and gait of the six flippers; values in ``aqua_sim/sim/autopilot.yaml``."""

    max_thrust_n: float  # per flipper
    max_amplitude_rad: float  # flapping amplitude at max thrust
    flap_frequency_hz: float
    hip_rate_rad_s: float  # slew limit of the offset angle
    thrust_time_constant_s: float  # first-order lag of the flapping amplitude
    max_surge_n: float  # force for "surge: 100"
    max_heave_n: float  # force for "heave: 100"


class Allocator:
    """Maps a desired body wrench to per-flipper thrust vectors (fx, fz) with saturation."""

    def __init__(self, hip_pos_body_m: np.ndarray, max_thrust_n: float):
        hips = np.asarray(hip_pos_body_m, float)
        self.hip_pos = hips
        self.max_thrust_n = max_thrust_n
        x, y = hips[:, 0], hips[:, 1]
        self.A_x = np.vstack([np.ones(len(x)), -y])  # [surge, yaw]
        self.A_z = np.vstack([np.ones(len(x)), y, -x])  # [heave, roll, pitch]
        self.pinv_x = np.linalg.pinv(self.A_x)
        self.pinv_z = np.linalg.pinv(self.A_z)

    def wrench(self, thrust: np.ndarray) -> np.ndarray:
        """Body wrench [surge, heave, roll, pitch, yaw] produced by thrust vectors (6, 2)."""
        fx, fz = thrust[:, 0], thrust[:, 1]
        sx = self.A_x @ fx
        sz = self.A_z @ fz
        return np.array([sx[0], sz[0], sz[1], sz[2], sx[1]])

    def _split(self, surge, heave, roll, pitch, yaw) -> np.ndarray:
        fx = self.pinv_x @ np.array([surge, yaw])
        fz = self.pinv_z @ np.array([heave, roll, pitch])
        return np.stack([fx, fz], axis=1)

    def allocate(self, force_body_n: np.ndarray, torque_body_n_m: np.ndarray) -> np.ndarray:
        """Thrust vectors (6, 2), each no longer than ``max_thrust_n``.

        ``force_body_n`` is (surge, sway, heave); sway is ignored, it cannot be produced.
        """
        limit = self.max_thrust_n
        attitude = self._split(0.0, 0.0, *torque_body_n_m)
        peak = np.max(np.linalg.norm(attitude, axis=1))
        if peak > limit:
            attitude *= limit / peak
        forces = self._split(force_body_n[0], force_body_n[2], 0.0, 0.0, 0.0)
        # Largest k in [0, 1] with |attitude_i + k forces_i| <= limit for every flipper.
        k = 1.0
        for a, f in zip(attitude, forces, strict=True):
            ff = f @ f
            if ff < 1e-12:
                continue
            af, aa = a @ f, a @ a
            disc = af * af - ff * (aa - limit * limit)
            k_i = (-af + np.sqrt(max(disc, 0.0))) / ff
            k = min(k, max(k_i, 0.0))
        return attitude + k * forces


def _wrap_pi(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


class FlipperBank:
    """Offset, amplitude and phase of the six flippers; produces thrust and hinge targets."""

    def __init__(self, params: FlipperParams, n: int = 6):
        self.params = params
        # Tripod gait: neighbouring legs flap in anti-phase (front/hind left with mid right).
        self.phase = np.array([0.0, np.pi, 0.0, np.pi, 0.0, np.pi])[:n]
        self.reset()

    def reset(self) -> None:
        n = len(self.phase)
        self.offset_rad = np.zeros(n)  # continuous (unwrapped) hinge offsets
        self.thrust_n = np.zeros(n)  # magnitude being produced
        self.amplitude_rad = np.zeros(n)

    def step(self, thrust_cmd: np.ndarray, dt_s: float) -> np.ndarray:
        """Advances offsets and thrust by one control period towards the command (6, 2).

        Returns the thrust vectors (6, 2) the flippers produce over that period.
        """
        p = self.params
        fx, fz = thrust_cmd[:, 0], thrust_cmd[:, 1]
        magnitude = np.hypot(fx, fz)
        # Keep the current offset when (almost) no thrust is wanted: no direction to turn to.
        wanted = np.where(magnitude > 1e-3, np.arctan2(-fz, fx), self.offset_rad)
        turn = _wrap_pi(wanted - self.offset_rad)
        max_turn = p.hip_rate_rad_s * dt_s
        self.offset_rad = self.offset_rad + np.clip(turn, -max_turn, max_turn)
        # Flap less while the offset is still turning: thrust along the actual direction is the
        # projection of the command, never a push the wrong way.
        misalignment = _wrap_pi(wanted - self.offset_rad)
        target = magnitude * np.maximum(np.cos(misalignment), 0.0)
        alpha = dt_s / (p.thrust_time_constant_s + dt_s)
        self.thrust_n = self.thrust_n + alpha * (target - self.thrust_n)
        self.amplitude_rad = p.max_amplitude_rad * np.sqrt(
            np.clip(self.thrust_n / p.max_thrust_n, 0.0, 1.0)
        )
        thrust = np.empty((len(self.phase), 2))
        thrust[:, 0] = self.thrust_n * np.cos(self.offset_rad)
        thrust[:, 1] = -self.thrust_n * np.sin(self.offset_rad)
        return thrust

    def hinge_targets(self, t_s: float) -> np.ndarray:
        """Hip angles (rad) at time ``t_s``: flapping about the offset, tripod phases."""
        omega = 2.0 * np.pi * self.params.flap_frequency_hz
        return self.offset_rad + self.amplitude_rad * np.sin(omega * t_s + self.phase)
