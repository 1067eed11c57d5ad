"""``aqua-sim train``: its flags in four groups, recipe files for ``--config``, the
``TrainOptions`` they make (``train_options``) and the handler.

The variant defaults shown in --help are listed here, so ``aqua-sim train --help`` needs no
torch import; the handler imports the trainer.
"""

from __future__ import annotations

import argparse
import functools
import os
from typing import NamedTuple

from aqua_sim.rrcommnet.cli import add_runtime_arguments, user_error


class VariantInputs(NamedTuple):
    """A variant's input defaults, as its ``RRCommNetConfig`` fields of the same names."""

    num_frames: int
    input_norm: str
    temporal_sampling: str
    crop_px: int


# Kept in step with model.VARIANTS, INPUT_NORMS and TEMPORAL_SAMPLINGS by tests; listed here
# so --help needs no torch import.
VARIANT_INPUTS = {
    "rrcommnet": VariantInputs(64, "dataset", "window", 112),
    "rrcommnet-skip": VariantInputs(32, "dataset", "window", 112),
    "rrcommnet-cpu": VariantInputs(32, "clip", "whole", 64),
    "rrcommnet-tiny": VariantInputs(8, "dataset", "window", 48),
}
MODEL_NAMES = tuple(VARIANT_INPUTS)
INPUT_NORMS = ("dataset", "clip")
TEMPORAL_SAMPLINGS = ("window", "whole")
_DEFAULT_MODEL = "rrcommnet-cpu"


def variant_defaults(field: str) -> str:
    """One ``VariantInputs`` field's default per variant for --help, e.g. ``"64 for rrcommnet;
    32 for rrcommnet-skip and rrcommnet-cpu; 8 for rrcommnet-tiny"``."""
    by_value: dict = {}
    for name, inputs in VARIANT_INPUTS.items():
        by_value.setdefault(getattr(inputs, field), []).append(name)
    groups = []
    for value, names in by_value.items():
        listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
        groups.append(f"{value} for {listed}")
    return "; ".join(groups)


def _scales(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected numbers like 1,0.875,0.75,0.66"
        ) from None


def register(subparsers) -> None:
    """Adds ``train``, its flags in the four groups built below."""
    p = subparsers.add_parser(
        "train",
        help="train RRCommNet on a generated dataset",
        description="Train RRCommNet on a dataset made by generate.py; checkpoints every epoch "
        "into --out (last.pt, best.pt, metrics.jsonl); --resume continues a stopped run. "
        "--config reads a recipe (recipes/*.yaml); flags given here override its values. On "
        "several processes: torchrun --standalone --nproc-per-node N -m aqua_sim.cli train ... "
        "(DistributedDataParallel; rank 0 writes the run folder).",
    )
    p.add_argument(
        "--config",
        metavar="RECIPE",
        help="a recipe file (e.g. recipes/rrcommnet-cpu.yaml): train's flags without their "
        "dashes as YAML keys (frames: 16, cache-frames: true); flags on the command line "
        "override it",
    )
    _add_run_arguments(p.add_argument_group("the run"))
    _add_optimiser_arguments(p.add_argument_group("optimisation"))
    _add_input_arguments(p.add_argument_group("network input and augmentation"))
    _add_execution_arguments(p.add_argument_group("execution"))
    p.set_defaults(handler=_train, read_config=functools.partial(_recipe_defaults, p))


def _add_run_arguments(g) -> None:
    """Data, run folder, variant, length, seed, validation and starting weights."""
    g.add_argument(
        "--data", help="dataset folder (holds dataset.json); required, here or in the recipe"
    )
    g.add_argument("--out", help="run folder, e.g. runs/cpu-30ep; required, here or in the recipe")
    g.add_argument(
        "--model",
        default=_DEFAULT_MODEL,
        choices=MODEL_NAMES,
        help=f"variant (default {_DEFAULT_MODEL}, sized for a CPU)",
    )
    g.add_argument(
        "--epochs",
        type=int,
        help="epochs in total (default 30; with --resume, the run's own)",
    )
    g.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seeds the initial weights, the held-out validation waters and every epoch's "
        "order, crops, flips, dropout and masks (default 0)",
    )
    g.add_argument(
        "--val",
        default="heldout",
        choices=("heldout", "test", "none"),
        help="validation set for the best checkpoint: held-out training conditions "
        "(default), the test split (optimistic test figures) or none",
    )
    g.add_argument(
        "--val-conditions",
        type=int,
        default=2,
        help="training conditions held out for --val heldout (default 2)",
    )
    g.add_argument("--pretrained", help="Kinetics 3D ResNeXt-101 weights (3D-ResNets-PyTorch .pth)")
    g.add_argument(
        "--init",
        metavar="CKPT",
        help="start from the weights of an aqua-sim checkpoint (last.pt or best.pt of a run of "
        "the same network, e.g. trained at 64 px and continued here at --crop-px 112), with a "
        "new optimizer and schedule; default lr then 1e-4",
    )
    g.add_argument("--resume", action="store_true", help="continue the run in --out from last.pt")
    g.add_argument(
        "--stop-after",
        type=int,
        metavar="EPOCH",
        help="stop after this epoch (the schedule still spans --epochs); resume later",
    )


def _add_optimiser_arguments(g) -> None:
    """Batch, accumulation and AdamW."""
    g.add_argument(
        "--batch",
        type=int,
        default=8,
        help="clips per batch (default 8); with torchrun, of all processes together: each "
        "takes BATCH / N, so the optimizer steps are those of one process",
    )
    g.add_argument(
        "--accum",
        type=int,
        default=1,
        help="batches per optimizer step (gradient accumulation, default 1)",
    )
    g.add_argument(
        "--lr",
        type=float,
        default=None,
        help="AdamW peak learning rate (default 1e-3 from scratch, 1e-4 with --pretrained or "
        "--init, the paper's fine-tuning rate)",
    )
    g.add_argument(
        "--weight-decay", type=float, default=0.01, help="AdamW weight decay (default 0.01)"
    )


def _add_input_arguments(g) -> None:
    """What one input of the network is (overriding the variant's defaults), and how training
    samples vary."""
    g.add_argument(
        "--input-norm",
        choices=INPUT_NORMS,
        help="input normalisation: dataset (one mean pixel, the paper's) or clip (each input "
        "standardised per colour channel); default: the variant's "
        f"({variant_defaults('input_norm')})",
    )
    g.add_argument(
        "--temporal-sampling",
        choices=TEMPORAL_SAMPLINGS,
        help="frames of one input: window (the paper's: num_frames from one window; at test "
        "every consecutive window) or whole (num_frames spread over the whole clip, one per "
        "equal segment; one input per clip at test); default: the variant's "
        f"({variant_defaults('temporal_sampling')})",
    )
    g.add_argument(
        "--frames",
        type=int,
        metavar="N",
        help=f"frames per input; default: the variant's ({variant_defaults('num_frames')}); with "
        "whole-clip sampling, one per each of N equal segments of the clip. Step time grows "
        "about linearly with N",
    )
    g.add_argument(
        "--crop-px",
        type=int,
        metavar="PX",
        help=f"side of the square input crops in pixels; default: the variant's "
        f"({variant_defaults('crop_px')}). Step time grows about with its square",
    )
    g.add_argument(
        "--keep-time-stages",
        type=int,
        metavar="N",
        help="the last N of the backbone's time-halving layers (stem pool, first block of "
        "stages 2-4) keep every time step, so the BERT head attends over more feature steps "
        "(rrcommnet-cpu at 16 frames: 1 step with 0, 2 with 1, 4 with 2; the later stages "
        "then cost more); default 0, Hara's ResNeXt",
    )
    g.add_argument(
        "--crop-scales",
        type=_scales,
        default=(1.0, 0.875, 0.75, 0.66),
        help="multi-scale crop sides as fractions of the short side (default 1,0.875,0.75,0.66)",
    )
    g.add_argument(
        "--colour-jitter",
        type=float,
        default=0.0,
        metavar="S",
        help="random per-clip tint (contrast, channel gains, brightness up to S, e.g. 0.4) "
        "against keying on water colour; default 0 (off, the paper's recipe)",
    )
    # The spelling of older commands, kept working and out of --help.
    g.add_argument(
        "--color-jitter",
        dest="colour_jitter",
        type=float,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
    )
    g.add_argument("--no-flip", action="store_true", help="no horizontal flips in training")


def _add_execution_arguments(g) -> None:
    """Where and how fast it runs: precision, device, threads, decoding, memory layout."""
    add_runtime_arguments(g)
    g.add_argument("--no-channels-last", action="store_true", help="keep the default memory layout")
    g.add_argument(
        "--workers", type=int, default=1, help="DataLoader decoding processes (default 1)"
    )
    g.add_argument(
        "--cache-frames",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="keep decoded clips in memory after the first epoch (with --workers 0; about "
        "1.3 GB for 300 clips at the CPU variant's 64 px, 4 GB at 112 px); said at start, "
        "and refused there when it exceeds the memory available",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")


def _recipe_defaults(parser: argparse.ArgumentParser, path: str) -> None:
    """Make a recipe's values the defaults of train's flags (``aqua_sim.cli.parse_args`` then
    parses the command line again, so the flags given there win). A value the trainer would
    refuse is refused here, naming the file and the key."""
    from aqua_sim.config import ConfigError
    from aqua_sim.rrcommnet import recipes
    from aqua_sim.rrcommnet.train import check_model_flags

    values = recipes.read_recipe(path, parser)
    parser.set_defaults(**values, recipe_values=values)
    keys = [k for k, a in recipes.recipe_keys(parser).items() if a.dest in values]
    try:
        options = train_options(parser.parse_args([]))
        options.validate()
        check_model_flags(options)
    except ValueError as exc:
        raise ConfigError(path, recipes.config_error_key(str(exc), keys), str(exc)) from None


def train_options(args: argparse.Namespace):
    """The ``TrainOptions`` that the parsed ``train`` command line (and its recipe) ask for."""
    from aqua_sim.rrcommnet.train import CONFIG_FLAGS, TrainOptions

    flag_values = {
        name: getattr(args, flag.removeprefix("--").replace("-", "_"))
        for name, flag in CONFIG_FLAGS.items()
    }
    # --bf16 and --fp32 exclude each other: one given on the command line beats the recipe's.
    recipe = getattr(args, "recipe_values", None) or {}
    bf16 = args.bf16 and not (args.fp32 and not recipe.get("fp32"))
    return TrainOptions(
        data=args.data,
        out=args.out,
        model=args.model,
        epochs=args.epochs,
        batch_size=args.batch,
        accum_steps=args.accum,
        lr=args.lr,
        weight_decay=args.weight_decay,
        seed=args.seed,
        val=args.val,
        val_conditions=args.val_conditions,
        flip=not args.no_flip,
        crop_scales=args.crop_scales,
        colour_jitter=args.colour_jitter,
        bf16=bf16,
        channels_last=not args.no_channels_last,
        device=args.device,
        workers=args.workers,
        threads=args.threads,
        cache_frames=args.cache_frames,
        pretrained=args.pretrained,
        init=args.init,
        resume=args.resume,
        stop_after=args.stop_after,
        progress=not args.no_progress,
        model_overrides={name: v for name, v in flag_values.items() if v is not None},
        recipe=args.config,
    )


def _train(args: argparse.Namespace) -> int:
    from aqua_sim.rrcommnet.train import train

    missing = [f"--{name}" for name in ("data", "out") if getattr(args, name) is None]
    if missing:
        return user_error(
            f"train needs {' and '.join(missing)}, on the command line or in the --config recipe"
        )
    options = train_options(args)
    try:
        summary = train(options)
    except (OSError, ValueError) as exc:
        rank = int(os.environ.get("RANK", "0") or 0)  # torchrun: every rank says why it stops
        return user_error(exc if rank == 0 else f"(rank {rank}) {exc}")
    if summary["rank"] != 0:
        return 0  # rank 0 reports for all processes
    best = summary["best_val_accuracy"]
    selected = (
        f"best validation accuracy {best:.3f}"
        if best >= 0
        else "no validation set (best.pt is the last epoch)"
    )
    print(f"{summary['out']}: {summary['epochs_done']} epochs, {selected}")
    return 0
