"""Extending without breaking: a user's 16th message file and 26th water load, fly and pass the
tests of the shipped set, which check that the paper's 15 messages and the 25 waters are there,
not that nothing else is."""

import os
import subprocess
import sys
from pathlib import Path

from helpers import data_root_copy

from aqua_sim import ENVIRONMENTS_DIR

REPO = Path(__file__).resolve().parent.parent
WAVE = """\
name: WAVE
index: 16
type: CC
description: A message a user added (rock the hull twice).
segments:
  - repeat: 2
    segments:
      - {duration: 0.8, roll: 30}
      - {duration: 0.8, roll: -30}
"""


def test_a_16th_message_and_a_26th_water_pass_the_shipped_set_tests(tmp_path):
    water = (ENVIRONMENTS_DIR / "lake_quarry_clear.yaml").read_text()
    root = data_root_copy(
        tmp_path / "root",
        gestures={"extra_wave.yaml": WAVE},
        waters={"zz_extra_quarry.yaml": water},
    )
    # The tests of the shipped set, and every per-file test of the two new files.
    select = "fifteen or shipped or extra or duplicate or folder_without"
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-k", select]
        + ["tests/test_gestures.py", "tests/test_conditions.py", "tests/test_gesture_config.py"],
        cwd=REPO,
        env=dict(os.environ, AQUA_SIM_ROOT=str(root)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    summary = result.stdout.strip().splitlines()[-1]
    # fifteen, shipped, 2 x extra_wave flights + multi-turn, extra quarry load + prior, ...
    assert "failed" not in summary and int(summary.split(" passed")[0].split()[-1]) >= 7, summary


def test_the_extra_files_really_are_loaded(tmp_path):
    root = data_root_copy(tmp_path / "root", gestures={"extra_wave.yaml": WAVE})
    code = (
        "from aqua_sim.sim.gestures import load_gestures; from aqua_sim.conditions import "
        "load_conditions; g = load_gestures(); print(len(g), g['extra_wave'].label, "
        "len(load_conditions()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO,
        env=dict(os.environ, AQUA_SIM_ROOT=str(root)),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert out == ["16", "WAVE", "25"]
