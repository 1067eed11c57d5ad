"""The command line: generate.py routes to the subcommands, and bad input gets a clear refusal."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from aqua_sim.cli import main

REPO = Path(__file__).resolve().parent.parent


def _run(capsys, *argv):
    """Exit code and stderr of ``aqua-sim argv`` (argparse errors exit through SystemExit)."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_generate_py_without_a_subcommand_is_generate():
    out = subprocess.run(
        [sys.executable, str(REPO / "generate.py"), "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert out.startswith("usage: aqua-sim generate")
    for flag in (
        "--out",
        "--gestures",
        "--conditions",
        "--random-conditions",
        "--instances",
        "--seed",
        "--workers",
        "--size",
        "--fps",
        "--layers",
        "--min-visibility",
        "--allow-infeasible",
        "--overwrite",
        "--engine",
        "--ray-address",
    ):
        assert flag in out
    assert "./data" in out and "320x256" in out and "resum" in out


def test_generate_py_routes_subcommands():
    result = subprocess.run(
        [sys.executable, str(REPO / "generate.py"), "validate", "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    assert result.stdout.startswith("usage: aqua-sim validate")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--size", "321x256"], "argument --size: size 321x256: width must be an even number"),
        (["--size", "big"], "expected WIDTHxHEIGHT"),
        (["--size", "320x0"], "height must be an even number"),
        (["--fps", "0"], "argument --fps: 0: frames per second must be in (0, 240]"),
        (["--fps", "fast"], "'fast' is not a number"),
        (["--workers", "-1"], "argument --workers: -1 must be from 0 to 512"),
        (["--instances", "0"], "argument --instances: 0 must be from 1 to 1000"),
        (["--seed", "x"], "argument --seed: 'x' is not an integer"),
        (["--layers", "depth,normals"], "unknown layer(s) normals; valid: depth, mask"),
        (["--gestures", ","], "expected a comma-separated list"),
        (["--min-visibility", "1.5"], "argument --min-visibility: 1.5 must be a share from 0 to 1"),
        (["--min-visibility", "most"], "'most' is not a number"),
        (["--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_flags_are_refused(capsys, tmp_path, argv, message):
    code, _, err = _run(capsys, "generate", "--out", str(tmp_path / "o"), *argv)
    assert code == 2
    assert message in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--engine", "ray"], "needs Ray, which is not installed: pip install 'aqua_sim[ray]'"),
        (["--ray-address", "auto"], "--ray-address is for --engine ray"),
        (["--engine", "dask"], "argument --engine: invalid choice: 'dask'"),
    ],
)
def test_engine_flags_are_checked_before_anything_is_written(capsys, tmp_path, argv, message):
    from unittest import mock

    with mock.patch.dict(sys.modules, {"ray": None}):  # as if Ray were not installed
        code, _, err = _run(capsys, "generate", "--out", str(tmp_path / "o"), *argv)
    assert code == 2
    assert message in err
    assert not (tmp_path / "o").exists()


def test_an_unknown_message_lists_the_valid_ones(capsys, tmp_path):
    code, _, err = _run(
        capsys, "generate", "--out", str(tmp_path / "o"), "--gestures", "battery_low,batery_low"
    )
    assert code == 2
    assert "unknown message(s) batery_low; valid: " in err
    assert "battery_low" in err.split("valid:")[1] and "u_turn" in err
    assert not (tmp_path / "o").exists()


def test_an_unknown_condition_lists_the_valid_ones(capsys, tmp_path):
    from aqua_sim.conditions import load_conditions

    code, _, err = _run(
        capsys, "generate", "--out", str(tmp_path / "o"), "--conditions", "no_such_water"
    )
    assert code == 2
    assert "unknown condition(s) no_such_water; valid: " in err
    for cid in load_conditions():
        assert cid in err
    assert not (tmp_path / "o").exists()


def test_preview_of_an_unknown_message(capsys, tmp_path):
    code, _, err = _run(capsys, "preview", "hello", "--out", str(tmp_path))
    assert code == 2 and "unknown message(s) hello; valid:" in err


def test_an_out_that_is_a_file(capsys, tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("x")
    code, _, err = _run(capsys, "generate", "--out", str(target))
    assert code == 2 and "exists and is not a folder" in err


def test_validate_refuses_what_is_not_a_dataset(capsys, tmp_path):
    code, _, err = _run(capsys, "validate", str(tmp_path / "missing"))
    assert code == 2 and "no such folder" in err
    code, _, err = _run(capsys, "validate", str(tmp_path))
    assert code == 2 and "not an aqua-sim dataset" in err
    code, _, err = _run(capsys, "export-frames", str(tmp_path), str(tmp_path / "frames"))
    assert code == 2 and "not an aqua-sim dataset" in err


def test_list_names_every_message_and_condition(capsys):
    from aqua_sim.conditions import load_conditions
    from aqua_sim.sim.gestures import load_gestures

    code, out, _ = _run(capsys, "list")
    assert code == 0
    for gid in load_gestures():
        assert f" {gid} " in out
    for cid in load_conditions():
        assert f"  {cid} " in out


def test_simulate_save_writes_the_trajectory_whole(capsys, tmp_path):
    import numpy as np

    code, out, _ = _run(capsys, "simulate", "yes", "--save", str(tmp_path / "yes"))
    assert code == 0 and "yes" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["yes.npz"]  # no temporary left
    with np.load(tmp_path / "yes.npz") as saved:
        assert saved["qpos"].ndim == 2 and saved["qpos"].shape[1] == 7 + 6
        assert len(saved["qpos"]) == len(saved[sorted(k for k in saved if k != "qpos")[0]])


def test_a_closed_stdout_ends_quietly():
    """``aqua-sim list | head -1``: the reader goes away; no traceback, the SIGPIPE status."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # every write to the pipe now fails with EPIPE
    try:
        result = subprocess.run(
            [sys.executable, "-m", "aqua_sim.cli", "list"],
            cwd=REPO,
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    finally:
        os.close(write_end)
    assert result.stderr == ""
    assert result.returncode == 141
