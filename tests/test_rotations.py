"""Quaternion helpers agree with each other and with finite differences."""

import math

import numpy as np
import pytest

from aqua_sim.sim import rotations


def test_euler_matches_axis_rotations():
    q = rotations.from_euler(0.3, -0.4, 1.2)
    expected = rotations.mul(
        rotations.mul(rotations.from_rotvec([0, 0, 1.2]), rotations.from_rotvec([0, -0.4, 0])),
        rotations.from_rotvec([0.3, 0, 0]),
    )
    assert rotations.angle_between(q, expected) < 1e-12


@pytest.mark.parametrize("pitch", [0.0, 0.7, math.pi / 2, -math.pi / 2])
def test_body_rates_match_finite_differences(pitch):
    angles = np.array([0.4, pitch, -1.0])
    rates = np.array([0.5, -0.3, 0.8])
    h = 1e-6
    q0, q1 = rotations.from_euler(*angles), rotations.from_euler(*(angles + h * rates))
    numeric = rotations.to_rotvec(rotations.mul(rotations.conj(q0), q1)) / h
    analytic = rotations.euler_rates_to_body_rates(angles[0], angles[1], *rates)
    assert np.allclose(numeric, analytic, atol=1e-5)


def test_rotvec_round_trip_and_matrix():
    v = np.array([0.2, -1.1, 2.0])
    q = rotations.from_rotvec(v)
    assert np.allclose(rotations.to_rotvec(q), v)
    R = rotations.to_matrix(q)
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(rotations.rotate(q, [1, 0, 0]), R[:, 0])
