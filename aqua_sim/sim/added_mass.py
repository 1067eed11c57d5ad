"""Added mass and added inertia of the hull: the water a moving body has to accelerate with it.

Model: the hull as the ellipsoid with the hull envelope's proportions and volume, whose added
mass follows from potential flow in closed form (Lamb, *Hydrodynamics*, 6th ed. 1932, sections
114-115). With a, b, c the semi-axes along x, y, z and the ellipsoid integrals

    alpha0 = a b c int_0^inf dl / ((a^2 + l) D),   D = sqrt((a^2 + l)(b^2 + l)(c^2 + l))

(beta0 and gamma0 likewise with b^2 and c^2 in the first factor; they sum to 2), the added
mass along x is alpha0 / (2 - alpha0) rho V, and the added inertia about x is

    rho V / 5 (b^2 - c^2)^2 (gamma0 - beta0) / (2 (b^2 - c^2) + (b^2 + c^2)(beta0 - gamma0))

and so on by cyclic permutation. The numbers for Aqua are derived in assets/aqua/README.md.
The ellipsoid is symmetric about its three axes, so both matrices are diagonal in the hull
frame. How they enter the simulation is in ``sim/physics.py`` (and docs/simulation.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class AddedMass:
    """Diagonal added mass (surge, sway, heave; kg) and inertia (roll, pitch, yaw; kg m^2)."""

    mass_kg: tuple[float, float, float]
    inertia_kg_m2: tuple[float, float, float]

    def scaled(self, factor: float) -> AddedMass:
        return AddedMass(
            tuple(factor * m for m in self.mass_kg), tuple(factor * i for i in self.inertia_kg_m2)
        )


@functools.lru_cache(maxsize=16)
def ellipsoid_integrals(a: float, b: float, c: float) -> tuple[float, float, float]:
    """Lamb's alpha0, beta0, gamma0 for semi-axes a, b, c (m), by Gauss-Legendre quadrature
    after the substitution l = L t / (1 - t), which maps [0, inf) onto [0, 1)."""
    nodes, weights = np.polynomial.legendre.leggauss(400)
    t, w = 0.5 * (nodes + 1.0), 0.5 * weights
    scale = max(a, b, c) ** 2
    lam = scale * t / (1.0 - t)
    dlam = scale / (1.0 - t) ** 2
    delta = np.sqrt((a * a + lam) * (b * b + lam) * (c * c + lam))
    return tuple(float(a * b * c * np.sum(w * dlam / ((s * s + lam) * delta))) for s in (a, b, c))


def ellipsoid_added_mass(semi_axes_m, density_kg_m3: float) -> AddedMass:
    """Added mass and inertia of an ellipsoid moving through still, unbounded water."""
    a, b, c = (float(s) for s in semi_axes_m)
    alpha, beta, gamma = ellipsoid_integrals(a, b, c)
    displaced = density_kg_m3 * 4.0 / 3.0 * math.pi * a * b * c

    def moment(p, q, p_int, q_int):  # about the axis normal to the semi-axes p and q
        if abs(p * p - q * q) < 1e-12:
            return 0.0  # a circular section turning about its own axis moves no water
        d = p * p - q * q
        return (
            displaced
            / 5.0
            * d
            * d
            * (q_int - p_int)
            / (2.0 * d + (p * p + q * q) * (p_int - q_int))
        )

    return AddedMass(
        mass_kg=tuple(k / (2.0 - k) * displaced for k in (alpha, beta, gamma)),
        inertia_kg_m2=(
            moment(b, c, beta, gamma),
            moment(c, a, gamma, alpha),
            moment(a, b, alpha, beta),
        ),
    )


def equivalent_ellipsoid(extents_m, volume_m3: float) -> tuple[float, float, float]:
    """Semi-axes of the ellipsoid with the proportions of a body's bounding box and its volume."""
    half = np.asarray(extents_m, float) / 2.0
    scale = (volume_m3 / (4.0 / 3.0 * math.pi * half.prod())) ** (1.0 / 3.0)
    return tuple(float(h * scale) for h in half)


def force_body(
    added: np.ndarray,
    mass_kg: float,
    other_force_body_n: np.ndarray,
    vel_body_m_s: np.ndarray,
    rel_vel_body_m_s: np.ndarray,
    ang_vel_body_rad_s: np.ndarray,
) -> np.ndarray:
    """The added-mass force (N, body frame) for the coming step, solved with the step's other
    forces rather than taken from the last step's acceleration.

    The hull obeys m (dv/dt + w x v) = F + F_A with F_A = -M_A dv/dt - w x (M_A v_r) (Fossen's
    C_A, v_r relative to the water). Eliminating dv/dt gives, axis by axis,
    F_A = (-(M_A / m) F + M_A (w x v) - w x (M_A v_r)) / (1 + M_A / m): no feedback through a
    lagged acceleration, so it is stable for any ratio M_A / m (the lagged form diverges once
    M_A > m, as the hull's heave added mass is). ``other_force_body_n`` is every other force
    on the robot, gravity included.
    """
    ratio = added / mass_kg
    w, v, vr = ang_vel_body_rad_s, vel_body_m_s, rel_vel_body_m_s
    return (-ratio * other_force_body_n + added * _cross(w, v) - _cross(w, added * vr)) / (
        1.0 + ratio
    )


def munk_torque_body(added: np.ndarray, rel_vel_body_m_s: np.ndarray) -> np.ndarray:
    """(M_A v_r) x v_r (N m, body frame): the Munk moment that turns a slender body broadside
    to the flow; the velocity-dependent part of added mass that acts on the attitude."""
    v = np.asarray(rel_vel_body_m_s)
    return _cross(added * v, v)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross costs ten times more on tiny arrays)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )
