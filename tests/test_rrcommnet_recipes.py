"""Training recipes as files: every shipped recipe is a valid run, its values reach
``TrainOptions``, flags on the command line override them, and bad files are refused by name."""

from __future__ import annotations

from pathlib import Path

import pytest

from aqua_sim.cli import main, parse_args
from aqua_sim.rrcommnet.train import check_model_flags
from aqua_sim.rrcommnet.train_cli import train_options

RECIPES = sorted((Path(__file__).resolve().parents[1] / "recipes").glob("*.yaml"))


def _options(*argv):
    return train_options(parse_args(["train", *argv]))


def test_the_recipes_folder_holds_the_recommended_recipe():
    assert "rrcommnet-cpu.yaml" in [p.name for p in RECIPES]


@pytest.mark.parametrize("path", RECIPES, ids=[p.name for p in RECIPES])
def test_every_shipped_recipe_is_a_run_the_trainer_accepts(path):
    options = _options("--config", str(path))
    options.validate()
    check_model_flags(options)
    assert options.data and options.out and options.recipe == str(path)
    assert not options.resume


def test_a_recipes_values_reach_the_options_and_flags_override_them():
    recipe = str(RECIPES[0].parent / "rrcommnet-cpu.yaml")
    options = _options("--config", recipe)
    assert (options.data, options.out, options.model) == (
        "data-big",
        "runs/cpu-80waters",
        "rrcommnet-cpu",
    )
    assert (options.epochs, options.batch_size, options.workers, options.val) == (110, 8, 0, "none")
    assert options.cache_frames and not options.bf16 and options.seed == 0
    assert options.model_overrides == {"num_frames": 16}
    # Flags win wherever they are on the command line, before --config or after it.
    options = _options("--seed", "3", "--config", recipe, "--epochs", "5", "--frames", "8",
                       "--no-cache-frames", "--workers", "1", "--bf16",
                       "--out", "runs/x")  # fmt: skip
    assert (options.seed, options.epochs, options.out, options.workers) == (3, 5, "runs/x", 1)
    assert options.model_overrides == {"num_frames": 8}
    assert options.bf16 and not options.cache_frames
    assert options.data == "data-big"  # what no flag overrides stays the recipe's


def test_a_precision_flag_beats_the_recipes_other_one(tmp_path):
    recipe = tmp_path / "bf16.yaml"
    recipe.write_text("data: d\nout: o\nbf16: true\ncrop-scales: [1, 0.75]\n")
    assert _options("--config", str(recipe)).bf16
    assert not _options("--config", str(recipe), "--fp32").bf16
    assert _options("--config", str(recipe)).crop_scales == (1.0, 0.75)


@pytest.mark.parametrize(
    "text, field, message",
    [
        ("batchsize: 4\n", "batchsize", "unknown key; valid keys: accum, batch, "),
        ("resume: true\n", "resume", "unknown key"),
        ("color-jitter: 0.4\n", "color-jitter", "unknown key"),  # one spelling in recipes
        ("model: resnet\n", "model", "unknown value 'resnet'; valid choices: rrcommnet, "),
        ("epochs: 0\n", "epochs", "--epochs must be at least 1"),
        ("frames: 16.5\n", "frames", "expected a whole number, got 16.5"),
        ("lr: fast\n", "lr", "expected a number"),
        ("cache-frames: 1\n", "cache-frames", "expected true or false"),
        ("bf16: true\nfp32: true\n", "fp32", "bf16 and fp32 exclude each other"),
        ("cache-frames: true\nworkers: 2\n", "cache-frames", "--cache-frames needs --workers 0"),
        ("- a list\n", "", "expected a mapping"),
    ],
)
def test_a_bad_recipe_is_refused_naming_the_file_and_the_field(
    tmp_path, capsys, text, field, message
):
    recipe = tmp_path / "bad.yaml"
    recipe.write_text(text)
    assert main(["train", "--config", str(recipe), "--data", "d", "--out", "o"]) == 2
    err = capsys.readouterr().err
    where = f"{recipe}: field '{field}'" if field else f"{recipe}: "
    assert err.startswith(f"error: {where}") and message in err, err


def test_data_and_out_are_needed_from_the_recipe_or_the_command_line(tmp_path, capsys):
    recipe = tmp_path / "r.yaml"
    recipe.write_text("epochs: 3\n")
    assert main(["train", "--config", str(recipe), "--out", "o"]) == 2
    assert "train needs --data, on the command line or in the --config recipe" in (
        capsys.readouterr().err
    )
