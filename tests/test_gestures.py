"""Every gesture file flies in the real simulator and hits the angles it asks for, on time."""

import math

import numpy as np
import pytest

from aqua_sim import ENVIRONMENTS_DIR, GESTURES_DIR
from aqua_sim.conditions import load_condition
from aqua_sim.sim.flight import check_flight
from aqua_sim.sim.gestures import load_gesture, load_gestures
from aqua_sim.sim.simulate import simulate_gesture

GESTURE_FILES = sorted(GESTURES_DIR.glob("*.yaml"))
TOLERANCE_DEG = 5.0

# Average durations the paper measured on the real robot (RRCommNet, IROS 2022, Table I).
PAPER_DURATIONS_S = {
    "battery_low": 4.28,
    "start_communication": 16.71,
    "ascend": 3.18,
    "descend": 3.28,
    "follow_me": 6.93,
    "danger": 7.44,
    "collect_data": 8.32,
    "start_mapping": 4.32,
    "go_to_location": 7.48,
    "u_turn": 4.22,
    "help": 19.95,
    "emergency_surfacing": 3.46,
    "stop": 6.52,
    "no": 4.31,
    "yes": 4.26,
}


PAPER_FILES = [GESTURES_DIR / f"{g}.yaml" for g in sorted(PAPER_DURATIONS_S)]


def test_the_fifteen_messages_are_there():
    gestures = load_gestures()
    assert set(PAPER_DURATIONS_S) <= set(gestures)  # a 16th message file is welcome
    assert sorted(gestures[g].index for g in PAPER_DURATIONS_S) == list(range(1, 16))
    assert gestures["u_turn"].label == "U_TURN"
    assert gestures["battery_low"].label == "BATTERY_LOW"


@pytest.fixture(scope="module")
def nominal_flights():
    cache = {}

    def fly(path):
        if path not in cache:
            g = load_gesture(path)
            cache[path] = (g, simulate_gesture(g, vary=False, fps=30.0))
        return cache[path]

    return fly


@pytest.mark.parametrize("path", PAPER_FILES, ids=lambda p: p.stem)
def test_nominal_duration_matches_paper(path):
    g = load_gesture(path)
    assert g.paper_duration_s == PAPER_DURATIONS_S[g.id]
    assert abs(g.duration_s - PAPER_DURATIONS_S[g.id]) <= 0.05 * PAPER_DURATIONS_S[g.id]


@pytest.mark.parametrize("path", GESTURE_FILES, ids=lambda p: p.stem)
def test_every_segment_ends_on_its_target_attitude(path, nominal_flights):
    g, traj = nominal_flights(path)
    assert len(traj.segments) == len(g.segments())
    for record in traj.segments:
        error = math.degrees(record.orientation_error_rad)
        assert error < TOLERANCE_DEG, f"{g.id} segment {record.index}: {error:.2f} deg off"
    paper = PAPER_DURATIONS_S.get(g.id, g.paper_duration_s)
    if paper is not None:
        assert abs(traj.duration_s - paper) <= 0.05 * paper
    assert np.isfinite(traj.qpos).all() and np.isfinite(traj.body_rate_rad_s).all()
    assert traj.info["warnings"] == 0


@pytest.mark.parametrize("path", GESTURE_FILES, ids=lambda p: p.stem)
def test_multi_turn_segments_accumulate_their_rotation(path, nominal_flights):
    g, traj = nominal_flights(path)
    for record in traj.segments:
        for cmd, achieved in zip(
            record.commanded_rotation_rad, record.accumulated_rotation_rad, strict=True
        ):
            if abs(cmd) >= 2 * math.pi - 1e-9:
                assert abs(achieved - cmd) <= 0.05 * abs(cmd), (g.id, record.index)


@pytest.mark.parametrize(
    "gesture_id, axis", [("battery_low", 0), ("stop", 2), ("emergency_surfacing", 0)]
)
def test_whole_turns_total_720_degrees(gesture_id, axis, nominal_flights):
    _, traj = nominal_flights(GESTURES_DIR / f"{gesture_id}.yaml")
    total = sum(r.accumulated_rotation_rad[axis] for r in traj.segments)
    assert abs(math.degrees(total) - 720.0) <= 0.05 * 720.0


def test_translations_go_the_right_way(nominal_flights):
    _, ascend = nominal_flights(GESTURES_DIR / "ascend.yaml")
    _, descend = nominal_flights(GESTURES_DIR / "descend.yaml")
    _, go = nominal_flights(GESTURES_DIR / "go_to_location.yaml")
    assert ascend.pos_m[-1, 2] - ascend.pos_m[0, 2] >= 0.3
    assert descend.pos_m[0, 2] - descend.pos_m[-1, 2] >= 0.3
    assert go.pos_m[-1, 0] - go.pos_m[0, 0] > 0.3  # started heading +x


def test_flippers_visibly_flap(nominal_flights):
    _, traj = nominal_flights(GESTURES_DIR / "no.yaml")
    # Flapping at 2.5 Hz about the offset: hip angles swing by several degrees frame to frame.
    swing = np.degrees(np.ptp(np.diff(traj.flipper_angle_rad, axis=0), axis=0))
    assert (swing > 5.0).all(), swing


@pytest.mark.parametrize("path", GESTURE_FILES, ids=lambda p: p.stem)
def test_a_varied_instance_also_hits_its_targets(path):
    g = load_gesture(path)
    traj = simulate_gesture(g, rng=np.random.default_rng(0), fps=15.0)
    worst = max(math.degrees(r.orientation_error_rad) for r in traj.segments)
    assert worst < TOLERANCE_DEG
    variation = traj.info["variation"]
    assert 0.9 <= variation["time_scale"] <= 1.1 and 0.95 <= variation["amplitude"] <= 1.05


def test_same_seed_same_trajectory_and_different_seeds_differ():
    g = load_gestures()["yes"]
    a = simulate_gesture(g, rng=np.random.default_rng(7), fps=15.0)
    b = simulate_gesture(g, rng=np.random.default_rng(7), fps=15.0)
    c = simulate_gesture(g, rng=np.random.default_rng(8), fps=15.0)
    assert np.array_equal(a.qpos, b.qpos) and np.array_equal(a.setpoint_quat, b.setpoint_quat)
    assert a.qpos.shape != c.qpos.shape or not np.allclose(a.qpos, c.qpos)


def test_trajectory_is_sampled_at_the_frame_rate():
    g = load_gestures()["ascend"]
    traj = simulate_gesture(g, vary=False, fps=25.0)
    assert traj.num_frames == round(g.duration_s * 25.0)
    assert np.allclose(np.diff(traj.t_s), 1 / 25.0)
    assert np.allclose(np.linalg.norm(traj.quat, axis=1), 1.0)
    for key, value in traj.ground_truth().items():
        assert len(value) == traj.num_frames, key


WATER_FILES = sorted(ENVIRONMENTS_DIR.glob("*.yaml"))


@pytest.mark.parametrize(
    "index, path", list(enumerate(WATER_FILES)), ids=lambda v: getattr(v, "stem", "")
)
def test_every_gesture_flies_stably_in_every_shipped_water(index, path):
    """Each water with a gesture of its own (the 15 in turn, so every gesture and every water
    is flown), a varied instance: the added-mass and drag terms stay stable at the step."""
    condition = load_condition(path)
    gestures = list(load_gestures().values())
    g = gestures[index % len(gestures)]
    traj = simulate_gesture(
        g, rng=np.random.default_rng(index), water=condition.water, fps=10.0,
        start_pos_m=condition.start_pos_m,
    )  # fmt: skip
    assert np.isfinite(traj.qpos).all() and traj.info["warnings"] == 0
    assert np.abs(traj.lin_vel_m_s).max() < 2.0 and np.abs(traj.body_rate_rad_s).max() < 12.0
    check = check_flight(g, traj)
    assert check.ok, check.message()
