"""The attitude controller and the allocator on toy problems, without MuJoCo."""

import math

import numpy as np
import pytest

from aqua_sim.sim import rotations
from aqua_sim.sim.control import AttitudeController, DepthController
from aqua_sim.sim.simulate import load_sim_config
from aqua_sim.sim.thrust import Allocator, FlipperBank

GAINS = load_sim_config().attitude

INERTIA = np.diag([0.11, 0.62, 0.68])
DAMPING = np.array([0.16, 2.2, 0.7])  # quadratic, N m s^2


def fly_toy(controller, target_fn, seconds, dt=1 / 60, substeps=10, disturbance=(0, 0, 0)):
    """Rigid body with quadratic damping, integrated with small Euler steps."""
    q, w = rotations.IDENTITY.copy(), np.zeros(3)
    disturbance = np.asarray(disturbance, float)
    history = []
    for k in range(round(seconds / dt)):
        tq, tw, ta = target_fn(k * dt)
        torque = controller.update(q, w, tq, tw, ta, dt)
        h = dt / substeps
        for _ in range(substeps):
            total = torque - DAMPING * np.abs(w) * w + disturbance
            w = w + h * np.linalg.solve(INERTIA, total - np.cross(w, INERTIA @ w))
            q = rotations.normalize(rotations.mul(q, rotations.from_rotvec(w * h)))
        history.append((q.copy(), w.copy(), torque.copy()))
    return history


def test_step_response_settles_without_large_overshoot():
    controller = AttitudeController(GAINS, INERTIA)
    target = rotations.from_euler(0.0, 0.0, math.radians(90.0))
    hist = fly_toy(controller, lambda t: (target, np.zeros(3), np.zeros(3)), 4.0)
    errors = [math.degrees(rotations.angle_between(q, target)) for q, _, _ in hist]
    assert errors[-1] < 0.5
    yaw = [math.degrees(rotations.to_rotvec(q)[2]) for q, _, _ in hist]
    assert max(yaw) < 90.0 * 1.15  # overshoot under 15 %
    assert min(i for i, e in enumerate(errors) if e < 5.0) * (1 / 60) < 1.5  # within 5 deg fast


def test_tracks_a_full_roll_through_the_quaternion_double_cover():
    controller = AttitudeController(GAINS, INERTIA)
    rate = 2 * math.pi / 2.0  # one roll in 2 s

    def target(t):
        angle = rate * min(t, 2.0)
        w = rate if t < 2.0 else 0.0
        return rotations.from_euler(angle, 0.0, 0.0), np.array([w, 0.0, 0.0]), np.zeros(3)

    hist = fly_toy(controller, target, 3.0)
    q_end = hist[-1][0]
    assert math.degrees(rotations.angle_between(q_end, rotations.IDENTITY)) < 2.0
    total_roll = sum(w[0] for _, w, _ in hist) / 60
    assert total_roll == pytest.approx(2 * math.pi, rel=0.05)


def test_integrator_removes_a_constant_disturbance_and_does_not_wind_up():
    gains = GAINS
    controller = AttitudeController(gains, INERTIA)
    hold = (rotations.IDENTITY, np.zeros(3), np.zeros(3))
    hist = fly_toy(controller, lambda t: hold, 6.0, disturbance=np.array([0.5, 0.0, 0.0]))
    assert math.degrees(rotations.angle_between(hist[-1][0], rotations.IDENTITY)) < 0.5
    # A disturbance far beyond the torque limit saturates; the integral stays clamped.
    controller.reset()
    fly_toy(controller, lambda t: hold, 2.0, disturbance=np.array([30.0, 0.0, 0.0]))
    assert np.all(np.abs(controller.integral) <= np.asarray(gains.integral_limit_n_m) + 1e-12)


def test_torque_limits_hold():
    gains = GAINS
    controller = AttitudeController(gains, INERTIA)
    far = rotations.from_euler(math.radians(170.0), math.radians(80.0), 0.0)
    torque = controller.update(rotations.IDENTITY, np.zeros(3), far, np.zeros(3), np.zeros(3), 0.02)
    assert np.all(np.abs(torque) <= np.asarray(gains.torque_limit_n_m) + 1e-12)


def test_depth_controller_holds_a_toy_buoyant_body():
    controller = DepthController(load_sim_config().depth)
    z, vz, mass, dt = -2.0, 0.0, 16.4, 1 / 60
    for _ in range(600):
        force = controller.update(z, -2.5, vz, dt)
        accel = (force + 0.5 - 86.0 * abs(vz) * vz - 5.2 * vz) / mass  # +0.5 N buoyant
        vz += accel * dt
        z += vz * dt
    assert z == pytest.approx(-2.5, abs=0.01) and abs(vz) < 0.005


HIPS = np.array(
    [
        [0.254, 0.15, 0],
        [0, 0.15, 0],
        [-0.254, 0.15, 0],
        [0.254, -0.15, 0],
        [0, -0.15, 0],
        [-0.254, -0.15, 0],
    ]
)


def test_allocation_reproduces_a_feasible_wrench():
    alloc = Allocator(HIPS, max_thrust_n=15.0)
    thrust = alloc.allocate(np.array([5.0, 3.0, -2.0]), np.array([1.0, -2.0, 0.5]))
    assert alloc.wrench(thrust) == pytest.approx([5.0, -2.0, 1.0, -2.0, 0.5])  # sway dropped


def test_allocation_saturates_with_attitude_first():
    alloc = Allocator(HIPS, max_thrust_n=15.0)
    torque = np.array([6.0, 0.0, 0.0])
    thrust = alloc.allocate(np.array([200.0, 0.0, 0.0]), torque)
    assert np.linalg.norm(thrust, axis=1).max() <= 15.0 + 1e-9
    wrench = alloc.wrench(thrust)
    assert wrench[2] == pytest.approx(6.0)  # roll kept in full
    assert 0.0 < wrench[0] < 200.0  # surge got what was left
    huge = alloc.allocate(np.zeros(3), np.array([100.0, 0.0, 0.0]))
    assert np.linalg.norm(huge, axis=1).max() == pytest.approx(15.0)


def test_flipper_bank_turns_and_flaps_towards_the_command():
    params = load_sim_config().flippers
    bank = FlipperBank(params)
    down = np.tile([0.0, -10.0], (6, 1))  # thrust straight down: plates point up, q = +pi/2
    for _ in range(60):
        thrust = bank.step(down, 1 / 60)
    hinge = bank.hinge_targets(0.1)
    assert np.allclose(bank.offset_rad, math.pi / 2, atol=1e-6)
    assert np.allclose(thrust, down, atol=1e-3)
    amplitude = params.max_amplitude_rad * math.sqrt(10.0 / params.max_thrust_n)
    assert np.all(np.abs(hinge - bank.offset_rad) <= amplitude + 1e-9)
