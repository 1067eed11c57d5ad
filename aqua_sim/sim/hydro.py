"""Hydrostatics and hydrodynamics of the Aqua hull as pure functions of state and water.

MuJoCo has no hydrostatic buoyancy (``gravcomp`` lifts at the centre of mass and gives no
righting moment), so buoyancy is applied here at the centre of buoyancy. Drag is a per-axis
quadratic + linear model in the body frame, on the velocity relative to the water (so a current
carries a passive robot along). All vectors in SI units; ``R`` maps body to world.

Sources of the coefficients are in ``assets/aqua/README.md`` ("Hydrodynamics").
"""

from __future__ import annotations

import dataclasses

import numpy as np

GRAVITY_M_S2 = 9.81
WATER_SURFACE_Z_M = 0.0
FRESH_WATER_VISCOSITY_PA_S = 1.0e-3


@dataclasses.dataclass(frozen=True)
class WaterParams:
    """The water a robot swims in; conditions in ``environments/`` set these."""

    density_kg_m3: float = 1000.0
    viscosity_pa_s: float = FRESH_WATER_VISCOSITY_PA_S
    current_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # mean water velocity, world
    current_gust_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # amplitude of slow variation
    current_period_s: float = 20.0  # period of the slow sinusoidal variation
    drag_scale: float = 1.0  # multiplies every drag coefficient (fouling, appendages, ...)

    def __post_init__(self):
        if not 900.0 <= self.density_kg_m3 <= 1100.0:
            raise ValueError(f"density_kg_m3={self.density_kg_m3} outside 900-1100 kg/m^3")
        if not 0.0 < self.viscosity_pa_s < 0.1:
            raise ValueError(f"viscosity_pa_s={self.viscosity_pa_s} outside (0, 0.1) Pa s")
        if self.current_period_s <= 0.0:
            raise ValueError(f"current_period_s={self.current_period_s} must be positive")
        if self.drag_scale <= 0.0:
            raise ValueError(f"drag_scale={self.drag_scale} must be positive")

    def current_at(self, t_s: float) -> np.ndarray:
        """Water velocity (m/s, world) at time ``t_s``: mean plus a slow sinusoid."""
        phase = np.sin(2.0 * np.pi * t_s / self.current_period_s)
        gust = np.asarray(self.current_gust_m_s, float)
        return np.asarray(self.current_m_s, float) + phase * gust


@dataclasses.dataclass(frozen=True)
class DragParams:
    """Body-frame drag: F_i = -(lin_i * mu/mu0 + quad_i * rho/rho0 * |v_i|) * v_i, per axis.

    Quadratic terms are 0.5 * Cd * A at the reference density rho0; linear terms are given at
    the reference viscosity mu0 and scale with viscosity. Angular terms likewise, per body axis.
    """

    quad_n_s2_m2: tuple[float, float, float]  # 0.5 * rho0 * Cd * A, per body axis
    lin_n_s_m: tuple[float, float, float]
    ang_quad_n_m_s2: tuple[float, float, float]  # per body axis, N m / (rad/s)^2
    ang_lin_n_m_s: tuple[float, float, float]  # N m / (rad/s)
    reference_density_kg_m3: float = 1000.0
    reference_viscosity_pa_s: float = FRESH_WATER_VISCOSITY_PA_S


def submerged_fraction(cob_z_m: float, hull_height_m: float) -> float:
    """Fraction of the hull under the surface, from the depth of its centre of buoyancy."""
    return float(np.clip((WATER_SURFACE_Z_M - cob_z_m) / hull_height_m + 0.5, 0.0, 1.0))


def buoyancy_force(volume_m3: float, water: WaterParams, fraction: float = 1.0) -> np.ndarray:
    """Archimedes' force (N, world), to be applied at the centre of buoyancy."""
    return np.array([0.0, 0.0, water.density_kg_m3 * volume_m3 * GRAVITY_M_S2 * fraction])


def drag_wrench(
    R: np.ndarray,
    lin_vel_m_s: np.ndarray,
    ang_vel_body_rad_s: np.ndarray,
    water_vel_m_s: np.ndarray,
    water: WaterParams,
    drag: DragParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Drag force and torque (world frame) on a hull moving through the water.

    ``lin_vel_m_s`` is the world velocity of the point where the drag acts (the hull centre);
    ``ang_vel_body_rad_s`` is the body angular velocity. Returns (force_N, torque_N_m), both in
    the world frame, the torque taken about that same point.
    """
    rho = water.density_kg_m3 / drag.reference_density_kg_m3
    mu = water.viscosity_pa_s / drag.reference_viscosity_pa_s
    k = water.drag_scale
    v_rel = R.T @ (np.asarray(lin_vel_m_s) - np.asarray(water_vel_m_s))
    quad = np.asarray(drag.quad_n_s2_m2) * rho
    lin = np.asarray(drag.lin_n_s_m) * mu
    f_body = -k * (quad * np.abs(v_rel) + lin) * v_rel
    t_body = angular_drag_torque_body(ang_vel_body_rad_s, water, drag)
    return R @ f_body, R @ t_body


def angular_drag_torque_body(
    ang_vel_body_rad_s: np.ndarray, water: WaterParams, drag: DragParams
) -> np.ndarray:
    """Drag torque (N m, body frame) at a body rate in still water; the controller's feedforward."""
    rho = water.density_kg_m3 / drag.reference_density_kg_m3
    mu = water.viscosity_pa_s / drag.reference_viscosity_pa_s
    w = np.asarray(ang_vel_body_rad_s)
    ang_quad = np.asarray(drag.ang_quad_n_m_s2) * rho
    ang_lin = np.asarray(drag.ang_lin_n_m_s) * mu
    return -water.drag_scale * (ang_quad * np.abs(w) + ang_lin) * w


def terminal_velocity_m_s(net_force_n: float, quad: float, lin: float) -> float:
    """Speed at which quad * v^2 + lin * v balances a steady force (positive root)."""
    if net_force_n <= 0:
        return 0.0
    return float((-lin + np.sqrt(lin * lin + 4.0 * quad * net_force_n)) / (2.0 * quad))
