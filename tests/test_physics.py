"""Hydrostatics and drag of the Aqua model against analytic values (real MuJoCo, no control)."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from aqua_sim.sim import hydro, robot, rotations
from aqua_sim.sim.simulate import AquaPhysics, Clocks, load_sim_config


def passive(water=None, net_buoyancy_n=0.0, quat=(1, 0, 0, 0), depth_m=3.0):
    water = water or hydro.WaterParams()
    config = dataclasses.replace(load_sim_config(), net_buoyancy_n=net_buoyancy_n)
    clocks = Clocks.for_fps(30.0, config.control_period_max_s, 0.002)
    sim = AquaPhysics(water, config, clocks)
    sim.reset((0.0, 0.0, -depth_m), quat)
    return sim


def run(sim, seconds):
    for _ in range(round(seconds / sim.clocks.physics_dt_s)):
        sim.step()


def test_trim_sets_the_net_buoyancy_in_every_water():
    for rho in (997.0, 1000.0, 1028.0):
        water = hydro.WaterParams(density_kg_m3=rho)
        sim = passive(water, net_buoyancy_n=0.5)
        mass = robot.dry_mass_kg(sim.model)
        buoyancy = rho * sim.trim.volume_m3 * hydro.GRAVITY_M_S2
        assert buoyancy - mass * hydro.GRAVITY_M_S2 == pytest.approx(0.5, abs=1e-6)
        assert sim.trim.cob_body_m[2] > sim.state.com_body_m[2]  # buoyancy above mass: righting


def test_neutral_robot_hovers():
    sim = passive(net_buoyancy_n=0.0)
    run(sim, 5.0)
    speed = np.linalg.norm(sim.state.lin_vel(sim.data))
    assert speed < 0.01, f"drifting at {speed * 100:.2f} cm/s"


def test_buoyant_robot_rises_at_the_predicted_terminal_velocity():
    net = 5.0
    sim = passive(net_buoyancy_n=net, depth_m=4.0)
    drag = sim.drag
    expected = hydro.terminal_velocity_m_s(net, drag.quad_n_s2_m2[2], drag.lin_n_s_m[2])
    run(sim, 4.0)
    vz = sim.state.lin_vel(sim.data)[2]
    assert vz == pytest.approx(expected, rel=0.05), (vz, expected)


def test_tilted_robot_rights_itself():
    start = rotations.from_euler(math.radians(30.0), 0.0, 0.0)
    sim = passive(quat=start)
    run(sim, 1.0)
    roll_1s = _roll_deg(sim)
    run(sim, 14.0)
    assert abs(roll_1s) < 30.0  # it has started coming back
    assert abs(_roll_deg(sim)) < 3.0


def _roll_deg(sim):
    q = sim.state.quat(sim.data)
    w, x, y, z = q
    return math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))


def test_current_carries_a_passive_robot_along():
    current = (0.2, -0.1, 0.0)
    sim = passive(hydro.WaterParams(current_m_s=current))
    run(sim, 20.0)
    v = sim.state.lin_vel(sim.data)
    assert np.allclose(v[:2], current[:2], atol=0.05 * np.linalg.norm(current)), v


def test_drag_opposes_motion_relative_to_water():
    drag = robot.hull_drag_params()
    water = hydro.WaterParams()
    f, t = hydro.drag_wrench(
        np.eye(3), np.array([1.0, 0, 0]), np.array([0, 0, 2.0]), np.zeros(3), water, drag
    )
    assert f[0] < 0 and abs(f[1]) < 1e-12 and t[2] < 0
    # Quadratic term is 0.5 rho Cd A of the front face: Cd 0.9 on 0.21 x 0.12 m.
    assert drag.quad_n_s2_m2[0] == pytest.approx(0.5 * 1000 * 0.9 * 0.21 * 0.12, rel=1e-3)
    denser = hydro.WaterParams(density_kg_m3=1025.0)
    f2, _ = hydro.drag_wrench(
        np.eye(3), np.array([1.0, 0, 0]), np.zeros(3), np.zeros(3), denser, drag
    )
    assert f2[0] < f[0]


def test_model_steps_under_control_noise_without_warnings():
    model = robot.load_model(robot.SCENE_XML)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        data.ctrl[:] = rng.uniform(-3.0, 3.0, model.nu)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.isfinite(data.qpos).all()
