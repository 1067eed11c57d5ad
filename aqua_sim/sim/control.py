"""Cascaded quaternion attitude controller and a depth-hold loop; explicit dt, no MuJoCo.

Attitude error (quaternion, body frame) -> body-rate setpoint (P + feedforward rate) -> rate
PID -> body torque, plus a model feedforward (inertia x acceleration, gyroscopic term and the
drag torque at the feedforward rate) supplied by the caller. The integrator is clamped and
frozen while the output saturates (conditional integration), so a long saturated spin does
not wind it up. The real Aqua autopilot runs at 50 Hz; the simulation calls ``update`` every
control period (<= 20 ms).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from aqua_sim.sim import rotations


@dataclasses.dataclass(frozen=True)
class AttitudeGains:
    """Gains per body axis (roll, pitch, yaw); values in ``aqua_sim/sim/autopilot.yaml``."""

    attitude_p_1_s: tuple[float, float, float]  # rad/s of rate per rad of attitude error
    rate_p_n_m_s: tuple[float, float, float]  # N m per rad/s of rate error
    rate_i_n_m: tuple[float, float, float]  # N m per rad of integrated rate error
    rate_d_n_m_s2: tuple[float, float, float]  # N m per rad/s^2 (on the measured rate)
    rate_limit_rad_s: tuple[float, float, float]  # largest body rate the outer loop asks for
    torque_limit_n_m: tuple[float, float, float]
    integral_limit_n_m: tuple[float, float, float]


class AttitudeController:
    """Tracks a moving attitude setpoint with feedforward rate and acceleration."""

    def __init__(
        self,
        gains: AttitudeGains,
        inertia_kg_m2: np.ndarray,
        drag_torque: Callable[[np.ndarray], np.ndarray] | None = None,
    ):
        self.gains = gains
        self.inertia = np.asarray(inertia_kg_m2, float).reshape(3, 3)
        self.drag_torque = drag_torque
        self._kp_att = np.asarray(gains.attitude_p_1_s)
        self._kp = np.asarray(gains.rate_p_n_m_s)
        self._ki = np.asarray(gains.rate_i_n_m)
        self._kd = np.asarray(gains.rate_d_n_m_s2)
        self._rate_limit = np.asarray(gains.rate_limit_rad_s)
        self._torque_limit = np.asarray(gains.torque_limit_n_m)
        self._integral_limit = np.asarray(gains.integral_limit_n_m)
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(3)
        self._last_rate = None
        self.saturated = np.zeros(3, bool)

    def update(
        self,
        quat: np.ndarray,
        body_rate_rad_s: np.ndarray,
        target_quat: np.ndarray,
        target_rate_rad_s: np.ndarray,
        target_acc_rad_s2: np.ndarray,
        dt_s: float,
    ) -> np.ndarray:
        """Body torque (N m) for one control period."""
        if dt_s <= 0.0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        # Error rotation in the current body frame; the feedforward rate and acceleration are
        # expressed in the target frame and rotated into the body frame.
        q_err = rotations.mul(rotations.conj(quat), target_quat)
        error = rotations.to_rotvec(q_err)
        R_err = rotations.to_matrix(q_err)
        ff_rate = R_err @ np.asarray(target_rate_rad_s)
        ff_acc = R_err @ np.asarray(target_acc_rad_s2)
        rate_cmd = np.clip(self._kp_att * error + ff_rate, -self._rate_limit, self._rate_limit)

        w = np.asarray(body_rate_rad_s)
        rate_error = rate_cmd - w
        # Derivative on the measurement, so setpoint steps do not kick the output.
        if self._last_rate is None:
            d_rate = np.zeros(3)
        else:
            d_rate = (w - self._last_rate) / dt_s
        self._last_rate = w.copy()

        feedforward = self.inertia @ ff_acc + np.cross(w, self.inertia @ w)
        if self.drag_torque is not None:
            feedforward = feedforward - self.drag_torque(rate_cmd)
        trial_integral = np.clip(
            self.integral + self._ki * rate_error * dt_s,
            -self._integral_limit,
            self._integral_limit,
        )
        unsat = self._kp * rate_error + trial_integral - self._kd * d_rate + feedforward
        torque = np.clip(unsat, -self._torque_limit, self._torque_limit)
        self.saturated = torque != unsat
        # Conditional integration: keep the new integral only on axes that are not saturated
        # or where integrating drives the output back out of saturation.
        winding = self.saturated & (np.sign(rate_error) == np.sign(unsat))
        self.integral = np.where(winding, self.integral, trial_integral)
        return torque


@dataclasses.dataclass(frozen=True)
class DepthGains:
    """Depth-hold PID; values in ``aqua_sim/sim/autopilot.yaml``."""

    p_n_m: float  # N per m of depth error
    i_n_m_s: float  # N per m s of integrated error
    d_n_s_m: float  # N per m/s of vertical speed
    force_limit_n: float
    integral_limit_n: float
    integral_band_m: float  # integrate only this close to the target (no windup on steps)


class DepthController:
    """PID on depth -> vertical force (N, world z), with anti-windup."""

    def __init__(self, gains: DepthGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, z_m: float, z_target_m: float, vz_m_s: float, dt_s: float) -> float:
        g = self.gains
        error = z_target_m - z_m
        integral = self.integral
        if abs(error) < g.integral_band_m:
            integral += g.i_n_m_s * error * dt_s
        self.integral = float(np.clip(integral, -g.integral_limit_n, g.integral_limit_n))
        force = g.p_n_m * error + self.integral - g.d_n_s_m * vz_m_s
        return float(np.clip(force, -g.force_limit_n, g.force_limit_n))
