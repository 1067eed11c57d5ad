"""Added mass: Lamb's ellipsoid coefficients against his tables, the real MuJoCo model's heave
and surge step responses and free roll decay against their solutions with added mass, and a
scheme that stays stable far beyond the hull's added-mass ratio."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aqua_sim.sim import hydro, robot, rotations
from aqua_sim.sim.added_mass import ellipsoid_added_mass, ellipsoid_integrals
from aqua_sim.sim.simulate import AquaPhysics, Clocks, load_sim_config

RHO = 1000.0


def test_a_sphere_carries_half_its_displaced_mass_and_no_added_inertia():
    assert ellipsoid_integrals(1.0, 1.0, 1.0) == pytest.approx((2 / 3, 2 / 3, 2 / 3), rel=1e-6)
    added = ellipsoid_added_mass((0.1, 0.1, 0.1), RHO)
    displaced = RHO * 4 / 3 * math.pi * 0.1**3
    assert added.mass_kg == pytest.approx((0.5 * displaced,) * 3, rel=1e-6)
    assert added.inertia_kg_m2 == (0.0, 0.0, 0.0)


def test_a_prolate_spheroid_matches_lambs_table():
    """Lamb (1932) section 115, length/diameter 5: k1 = 0.059, k2 = 0.895, k' = 0.699."""
    a, b = 0.5, 0.1
    added = ellipsoid_added_mass((a, b, b), RHO)
    displaced = RHO * 4 / 3 * math.pi * a * b * b
    k1, k2, k3 = (m / displaced for m in added.mass_kg)
    assert (k1, k2, k3) == pytest.approx((0.059, 0.895, 0.895), abs=1e-3)
    k_moment = added.inertia_kg_m2[1] / (displaced * (a * a + b * b) / 5)
    assert k_moment == pytest.approx(0.699, abs=1e-3)
    assert added.inertia_kg_m2[0] == 0.0 and added.inertia_kg_m2[2] == added.inertia_kg_m2[1]


def test_the_hulls_added_mass_is_the_readmes():
    added = robot.hull_added_mass(RHO)
    assert added.mass_kg == pytest.approx((1.12, 7.04, 21.07), abs=0.01)
    assert added.inertia_kg_m2 == pytest.approx((0.0167, 0.477, 0.140), abs=1e-3)
    denser = robot.hull_added_mass(1025.0)
    assert denser.mass_kg[2] == pytest.approx(1.025 * added.mass_kg[2])


def _passive(scale=1.0, quat=(1, 0, 0, 0)):
    config = dataclasses.replace(load_sim_config(), net_buoyancy_n=0.0, added_mass_scale=scale)
    sim = AquaPhysics(hydro.WaterParams(), config, Clocks.for_fps(30.0, 0.02, 0.002))
    sim.reset((0.0, 0.0, -3.0), quat)
    return sim


def _step_velocity(force_n, times_s, mass_kg, quad, lin):
    """m dv/dt = F - lin v - quad v |v| from rest: v(t) = v+ (1 - e) / (1 - v+/v- e), with
    v+ and v- the roots of quad v^2 + lin v - F and e = exp(-quad (v+ - v-) t / m)."""
    root = math.sqrt(lin * lin + 4 * quad * force_n)
    vp, vm = (-lin + root) / (2 * quad), (-lin - root) / (2 * quad)
    e = np.exp(-quad * (vp - vm) * np.asarray(times_s) / mass_kg)
    return vp * (1 - e) / (1 - vp / vm * e)


@pytest.mark.parametrize("axis", [0, 2], ids=["surge", "heave"])
def test_step_response_follows_the_solution_with_added_mass(axis):
    force, times = 10.0, np.array([0.1, 0.25, 0.5, 1.0, 2.0])
    sim = _passive()
    sim.thrust_body[:, 1 if axis == 2 else 0] = force / 6  # six flippers, no net torque
    measured, t = [], 0.0
    for target in times:
        while t < target - 1e-9:
            sim.step()
            t += sim.clocks.physics_dt_s
        measured.append(sim.state.lin_vel(sim.data)[axis])
    drag = sim.drag
    quad, lin = drag.quad_n_s2_m2[axis], drag.lin_n_s_m[axis]
    with_added = _step_velocity(force, times, sim.mass_kg + sim.added.mass_kg[axis], quad, lin)
    without = _step_velocity(force, times, sim.mass_kg, quad, lin)
    np.testing.assert_allclose(measured, with_added, rtol=0.02)
    gap = np.abs(without[:2] - with_added[:2]) / with_added[:2]
    assert (gap > (0.05 if axis == 0 else 0.5)).all()  # the test tells the two apart


def _roll_deg(sim):
    w, x, y, z = sim.state.quat(sim.data)
    return math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))


def _roll_reference(inertia, stiffness, lin, quad, roll0_rad, times_s, dt=1e-4):
    """The 1-DOF roll equation I a = -K sin(r) - (lin + quad |w|) w, by RK4 at a fine step."""

    def f(state):
        r, w = state
        return np.array([w, (-stiffness * math.sin(r) - (lin + quad * abs(w)) * w) / inertia])

    state, t, out = np.array([roll0_rad, 0.0]), 0.0, []
    for target in times_s:
        while t < target - 1e-12:
            k1 = f(state)
            k2 = f(state + 0.5 * dt * k1)
            k3 = f(state + 0.5 * dt * k2)
            k4 = f(state + dt * k3)
            state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += dt
        out.append(math.degrees(state[0]))
    return np.array(out)


def test_free_roll_decay_follows_the_solution_with_added_inertia():
    roll0 = math.radians(30.0)
    sim = _passive(quat=rotations.from_euler(roll0, 0.0, 0.0))
    times = np.arange(0.05, 6.0, 0.05)
    measured, t = [], 0.0
    for target in times:
        while t < target - 1e-9:
            sim.step()
            t += sim.clocks.physics_dt_s
        measured.append(_roll_deg(sim))
    measured = np.array(measured)
    # Righting stiffness: buoyancy times the height of the centre of buoyancy above the mass.
    com_z = (
        sim.state.rotation(sim.data).T @ (sim.data.subtree_com[sim.hull] - sim.data.xpos[sim.hull])
    )[2]
    buoyancy = RHO * sim.trim.volume_m3 * hydro.GRAVITY_M_S2
    stiffness = buoyancy * (sim.trim.cob_body_m[2] - com_z)
    inertia = sim.inertia_body()[0, 0]  # hull and flippers about the centre of mass, I_A added
    lin, quad = sim.drag.ang_lin_n_m_s[0], sim.drag.ang_quad_n_m_s2[0]
    reference = _roll_reference(inertia, stiffness, lin, quad, roll0, times)
    without = _roll_reference(
        inertia - sim.added.inertia_kg_m2[0], stiffness, lin, quad, roll0, times
    )
    error, gap = np.abs(measured - reference).max(), np.abs(without - reference).max()
    assert error < 0.6 and gap > 2.0, (error, gap)  # within 0.6 deg; without I_A, 2+ deg off
    # The late, small swings have the analytic damped period of the linearised equation.
    crossings = times[1:][np.diff(np.sign(measured)) != 0]
    period = 2 * np.diff(crossings[-4:]).mean()
    omega = math.sqrt(stiffness / inertia)
    zeta = lin / (2 * math.sqrt(stiffness * inertia))
    assert period == pytest.approx(2 * math.pi / (omega * math.sqrt(1 - zeta**2)), rel=0.03)


def test_the_scheme_is_stable_far_beyond_the_hulls_added_mass_ratio():
    """Ten times the hull's added mass (heave added mass 13 times the robot's): a lagged
    -M_A a force would diverge at once; the solved one follows the heavier body's solution."""
    sim = _passive(scale=10.0)
    sim.thrust_body[:, 1] = 10.0 / 6
    for _ in range(round(1.0 / sim.clocks.physics_dt_s)):
        sim.step()
    drag = sim.drag
    expected = _step_velocity(
        10.0, [1.0], sim.mass_kg + sim.added.mass_kg[2], drag.quad_n_s2_m2[2], drag.lin_n_s_m[2]
    )[0]
    assert sim.state.lin_vel(sim.data)[2] == pytest.approx(expected, rel=0.02)
    assert np.isfinite(sim.data.qvel).all() and np.abs(sim.data.qvel[3:6]).max() < 0.05
