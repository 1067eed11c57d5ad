"""Gestures flown as written: a gesture that asks for more than the autopilot can give is refused
when loaded, a flight that misses a target is caught, and neither is labelled or passed."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from helpers import data_root_copy

from aqua_sim.config import ConfigError
from aqua_sim.sim.flight import check_flight
from aqua_sim.sim.gestures import load_gesture, load_gestures
from aqua_sim.sim.simulate import simulate_gesture

REPO = Path(__file__).resolve().parent.parent
HEAD = "name: {name}\nindex: {index}\ntype: CC\ndescription: A test gesture.\nsegments:\n"
# The example: two full pitch turns in a tenth of a second.
FLIP = HEAD.format(name="FAST FLIP", index=16) + "  - {duration: 0.1, pitch: 720}\n"
# Within the rate limits, but the rate steps up at once: the flippers cannot follow.
JERK = (
    HEAD.format(name="JERK", index=16)
    + "  - {duration: 0.4, pitch: 60, ramp: 0.01}\n  - {duration: 1.0}\n"
)


def _write(tmp_path, text, name="gesture.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_segment_faster_than_the_autopilot_is_refused_naming_file_and_field(tmp_path):
    path = _write(tmp_path, FLIP)
    with pytest.raises(ConfigError) as info:
        load_gesture(path)
    message = str(info.value)
    assert str(path) in message and "'segments[0]'" in message
    assert "pitch rate" in message and "limit of 229 deg/s" in message
    assert "--allow-infeasible" in message and "at least 4.36 s" in message


def test_allow_infeasible_loads_it_with_a_warning(tmp_path):
    with pytest.warns(UserWarning, match=r"segments\[0\].*cannot be flown as written"):
        gesture = load_gesture(_write(tmp_path, FLIP), allow_infeasible=True)
    assert gesture.segments()[0].duration_s == 0.1


def test_the_shipped_gestures_load_without_a_rate_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_gestures(allow_infeasible=True)


def test_a_flight_that_turns_too_little_is_caught(tmp_path):
    with pytest.warns(UserWarning):
        gesture = load_gesture(_write(tmp_path, FLIP), allow_infeasible=True)
    traj = simulate_gesture(gesture, vary=False)
    check = check_flight(gesture, traj)
    # The attitude alone looks fine (720 deg ends where it started); the turn count does not.
    assert check.worst_error_deg < 5.0 and not check.ok
    assert "turned" in check.message() and "of 720.0 deg in pitch" in check.message()
    assert check.to_record()["flown_as_written"] is False


def test_a_flight_that_ends_off_its_attitude_is_caught(tmp_path):
    gesture = load_gesture(_write(tmp_path, JERK))  # loads: its rate is within the limits
    check = check_flight(gesture, simulate_gesture(gesture, vary=False))
    assert not check.ok and check.worst_segment == 0 and check.worst_error_deg > 5.0
    message = check.message()
    assert message.startswith(f"{gesture.path}: segment 0: commanded roll 0.0 pitch 60.0")
    assert "achieved" in message and "from its target attitude (tolerance 5 deg)" in message
    record = check.to_record()
    assert record["nominal_duration_s"] == pytest.approx(1.4)
    assert record["duration_s"] == pytest.approx(1.4, abs=1 / 30)


def test_a_good_flight_passes_and_records_its_errors():
    gesture = load_gestures()["u_turn"]
    check = check_flight(gesture, simulate_gesture(gesture, vary=False))
    assert check.ok and check.message() == ""
    record = check.to_record()
    assert 0.0 < record["worst_error_deg"] < 5.0 and record["flown_as_written"] is True
    assert abs(record["duration_error_pct"]) < 5.0


def _cli(*argv, env=None):
    return subprocess.run(
        [sys.executable, "-m", "aqua_sim.cli", *argv],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )


def test_simulate_exits_non_zero_for_a_missed_or_refused_gesture(tmp_path):
    jerk, flip = _write(tmp_path, JERK, "jerk.yaml"), _write(tmp_path, FLIP, "flip.yaml")
    result = _cli("simulate", str(jerk))
    assert result.returncode == 1, result.stderr
    assert "NOT FLOWN AS WRITTEN" in result.stdout and "segment 0" in result.stdout
    result = _cli("simulate", str(flip))
    assert result.returncode == 2 and "segments[0]" in result.stderr
    result = _cli("simulate", str(flip), "--allow-infeasible")
    assert result.returncode == 0, result.stderr
    assert "warning:" in result.stderr and "pitch 720 -> " in result.stdout


def test_generate_refuses_a_missed_gesture_lists_it_and_a_rerun_skips_it(tmp_path):
    import json

    # JERK misses its target whatever the water; HOVER, one second of station keeping, does not.
    hover = HEAD.format(name="HOVER", index=17) + "  - {duration: 1.0}\n"
    root = data_root_copy(tmp_path / "root", gestures={"jerk.yaml": JERK, "hover.yaml": hover})
    env = dict(os.environ, AQUA_SIM_ROOT=str(root))
    out = tmp_path / "out"
    argv = ["generate", "--out", str(out), "--gestures", "jerk,hover", "--size", "32x32"]
    argv += ["--conditions", "pool_training_tank", "--workers", "1"]
    result = _cli(*argv, env=env)
    assert result.returncode == 0, result.stderr  # complete: one clip made, one refused
    line = next(x for x in result.stdout.splitlines() if x.startswith("REFUSED JERK"))
    assert "GestureNotFlown" in line and "jerk.yaml: segment 0: commanded" in line
    assert "achieved" in line
    assert "1 clip(s) refused by the flight or visibility check" in result.stdout

    # Nothing of JERK on disk but its line in refused.jsonl; the dataset is complete.
    assert [p.name for p in out.rglob("*.mp4")] == ["HOVER__pool_training_tank__00.mp4"]
    assert [p.name for p in out.rglob("*.npz")] == ["HOVER__pool_training_tank__00.npz"]
    metadata = (out / "train" / "metadata.jsonl").read_text().splitlines()
    assert [json.loads(x)["label"] for x in metadata] == ["HOVER"]
    (refused,) = [json.loads(x) for x in (out / "refused.jsonl").read_text().splitlines()]
    assert refused["label"] == "JERK" and refused["reason"].startswith("GestureNotFlown")
    assert (out / "SHA256SUMS").is_file()
    card = (out / "README.md").read_text()
    assert "| train | 1 |" in card and "1 planned clips are not in it" in card
    result = _cli("validate", str(out), env=env)
    assert result.returncode == 0, result.stdout
    assert "OK: 1 clips (1 refused at generation, refused.jsonl)" in result.stdout

    # A rerun renders nothing: the made clip is finished, the refused one settled by its seed.
    before = {p.name: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    result = _cli(*argv, env=env)
    assert result.returncode == 0, result.stderr
    assert "1 of 2 clips" in result.stdout and "(0 made now, 1 already there)" in result.stdout
    assert "REFUSED" not in result.stdout and "1 clip(s) refused" in result.stdout
    assert (out / "refused.jsonl").read_text().count("\n") == 1
    mp4 = next(out.rglob("*.mp4"))
    assert mp4.stat().st_mtime_ns == before[mp4.name]


@pytest.mark.slow
def test_generate_refuses_the_too_fast_file_and_allow_infeasible_labels_it_as_missed(tmp_path):
    import json

    root = data_root_copy(tmp_path / "root", gestures={"flip.yaml": FLIP})
    env = dict(os.environ, AQUA_SIM_ROOT=str(root))
    out = tmp_path / "out"
    argv = ["generate", "--out", str(out), "--gestures", "flip", "--size", "32x32"]
    argv += ["--conditions", "pool_training_tank", "--workers", "1"]
    result = _cli(*argv, env=env)
    assert (
        result.returncode == 2 and "flip.yaml" in result.stderr and "segments[0]" in result.stderr
    )
    assert not out.exists() or not list(out.rglob("*.mp4"))
    result = _cli(*argv, "--allow-infeasible", "--min-visibility", "0", env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    record = json.loads((out / "train" / "metadata.jsonl").read_text().splitlines()[0])
    assert record["label"] == "FAST_FLIP" and record["flight"]["flown_as_written"] is False
    assert json.loads((out / "dataset.json").read_text())["config"]["allow_infeasible"] is True
