"""Gesture files with bad values are refused with the file and the field named."""

import pytest

from aqua_sim.config import ConfigError
from aqua_sim.sim.gestures import Variation, load_gesture, load_gestures, vary

GOOD = """\
name: TEST
index: 1
type: CC
description: A test gesture.
segments:
  - {duration: 1.0, yaw: 30}
  - repeat: 2
    segments:
      - {duration: 1.0, roll_rate: 360}
"""


def write(tmp_path, text, name="test_gesture.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_good_file_loads_and_unrolls_repeats(tmp_path):
    g = load_gesture(write(tmp_path, GOOD))
    segments = g.segments()
    assert g.id == "test_gesture" and len(segments) == 3
    assert g.duration_s == pytest.approx(3.0)
    assert segments[1].rotation_rad[0] == pytest.approx(2 * 3.141592653589793)  # 360 deg/s x 1 s


@pytest.mark.parametrize(
    "old, new, field, words",
    [
        ("yaw: 30}", "yaw: 30, wobble: 3}", "segments[0].wobble", "unknown key"),
        ("yaw: 30}", "yaw: thirty}", "segments[0].yaw", "expected a number"),
        ("duration: 1.0", "duration: 0", "segments[0].duration", "positive"),
        ("duration: 1.0", "duration: -2", "segments[0].duration", "positive"),
        ("yaw: 30}", "yaw: .nan}", "segments[0].yaw", "finite"),
        ("type: CC", "type: XX", "type", "valid choices: D, I/C, CC"),
        ("index: 1", "index: one", "index", "integer"),
        (
            "roll_rate: 360",
            "roll_rate: 360, roll: 5",
            "segments[1].segments[0].roll_rate",
            "either",
        ),
        ("repeat: 2", "repeat: 0", "segments[1].repeat", ">= 1"),
        ("name: TEST\n", "", "name", "missing"),
    ],
)
def test_bad_values_are_refused_with_file_and_field(tmp_path, old, new, field, words):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError) as info:
        load_gesture(path)
    message = str(info.value)
    assert str(path) in message and f"'{field}'" in message and words in message, message


def test_a_folder_without_gestures_says_where_they_are_read_from(tmp_path):
    with pytest.raises(ConfigError, match=r"no gesture files .*pip install -e.*AQUA_SIM_ROOT"):
        load_gestures(tmp_path)


def test_duplicate_class_index_is_refused(tmp_path):
    write(tmp_path, GOOD, "a.yaml")
    write(tmp_path, GOOD, "b.yaml")
    with pytest.raises(ConfigError, match="index 1 is also that of") as info:
        load_gestures(tmp_path)
    assert "a.yaml" in str(info.value) and "b.yaml" in str(info.value)  # both files named


def test_variation_keeps_whole_turns_and_scales_the_rest(tmp_path):
    g = load_gesture(write(tmp_path, GOOD))
    varied = vary(g.segments(), Variation(time_scale=1.1, amplitude=1.05))
    assert varied[0].duration_s == pytest.approx(1.1)
    assert varied[0].rotation_rad[2] == pytest.approx(g.segments()[0].rotation_rad[2] * 1.05)
    assert varied[1].rotation_rad[0] == g.segments()[1].rotation_rad[0]  # 360 deg stays 360


def test_autopilot_file_is_validated(tmp_path):
    from aqua_sim.sim.autopilot import AUTOPILOT_YAML, load_sim_config

    config = load_sim_config()
    assert config.control_period_max_s <= 0.02 and config.attitude.torque_limit_n_m[1] > 0
    text = AUTOPILOT_YAML.read_text()
    edits = {
        "attitude.rate_p_n_m_s": ("rate_p_n_m_s: [2.4, 12.0, 8.0]", "rate_p_n_m_s: [1, 2]"),
        "flippers.wobble": ("max_thrust_n:", "wobble: 1\n  max_thrust_n:"),
        "depth.p_n_m": ("p_n_m: 40.0", "p_n_m: -40.0"),
        "control_period_max_s": ("control_period_max_s: 0.02", "control_period_max_s: 0.05"),
    }
    for field, (old, new) in edits.items():
        content = text.replace(old, new, 1)
        assert content != text, field
        path = tmp_path / f"{field}.yaml"
        path.write_text(content)
        with pytest.raises(ConfigError) as info:
            load_sim_config(path)
        assert str(path) in str(info.value) and f"'{field}'" in str(info.value), str(info.value)


def test_duplicate_label_is_refused_naming_both_files(tmp_path):
    write(tmp_path, GOOD, "a.yaml")
    write(tmp_path, GOOD.replace("index: 1", "index: 2"), "b.yaml")
    with pytest.raises(ConfigError, match="label TEST is also that of") as info:
        load_gestures(tmp_path)
    assert "a.yaml" in str(info.value) and "b.yaml" in str(info.value)
    assert "'name'" in str(info.value)
