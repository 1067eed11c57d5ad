"""``aqua-sim train``, ``evaluate``, ``ensemble``, ``compare`` and ``predict``.

Handlers import torch and the trainer inside the handler, so ``aqua-sim --help`` stays instant.
Bad input (a missing dataset or checkpoint, classes that differ from the checkpoint's, a
corrupt video) ends with one line naming the file and exit status 2, not a traceback.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
from pathlib import Path
from typing import NamedTuple

from aqua_sim.cli_args import comma_list
from aqua_sim.rrcommnet import stream_cli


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
TEST_CROPS = (10, 5)  # data.TEST_CROPS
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


def _phases(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 1")
    return value


def _add_phases_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--phases",
        type=_phases,
        default=1,
        metavar="K",
        help="models trained with --temporal-sampling whole: score K inputs per clip, input k "
        "taking the frame at (k + 0.5) / K of every segment, scores averaged (default 1: the "
        "middle frames only); K times the inference time",
    )


def _add_crops_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--crops",
        type=int,
        choices=TEST_CROPS,
        default=10,
        help="test crops per input: 10 (the paper's: four corners, centre and their mirror "
        "images) or 5 (without the mirror images, which a model trained with flips of the "
        "mirror-safe messages only has never seen for the others); default 10",
    )


def _add_runtime_arguments(p: argparse.ArgumentParser) -> None:
    """--bf16 / --fp32, --device and --threads, shared by train, evaluate and predict."""
    precision = p.add_mutually_exclusive_group()
    precision.add_argument(
        "--bf16",
        action="store_true",
        help="CPU: bfloat16 autocast where the CPU has native bfloat16 (x86 AVX-512 BF16 or "
        "AMX), 1.1-2.4x faster; off by default, because with torch 2.13's oneDNN it made training "
        "diverge or crash on an AVX-512 BF16 AMD EPYC (Zen 4); elsewhere float32 is used anyway. "
        "CUDA always uses AMP",
    )
    precision.add_argument(
        "--fp32",
        action="store_true",
        help="CPU: float32 (the default; kept so that older commands run unchanged)",
    )
    p.add_argument("--device", default="auto", help="auto (CUDA when present), cpu, cuda, cuda:N")
    p.add_argument(
        "--threads",
        type=int,
        default=0,
        help="torch CPU threads (default 0: one per core; 1 is faster on a busy machine)",
    )


def _check_phases(config, phases: int, checkpoint) -> None:
    """``data.check_test_phases`` before any clip is read, naming the checkpoint."""
    from aqua_sim.rrcommnet import data as rdata

    try:
        rdata.check_test_phases(config.temporal_sampling, phases)
    except ValueError as exc:
        raise ValueError(f"{checkpoint}: --{exc}") from None


def register(subparsers) -> None:
    """Adds ``train``, ``evaluate``, ``ensemble``, ``compare`` and ``predict``, one parser
    builder each."""
    for build in (
        _train_parser,
        _evaluate_parser,
        _ensemble_parser,
        _compare_parser,
        _predict_parser,
    ):
        build(subparsers)


def _train_parser(subparsers) -> None:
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
    _add_runtime_arguments(g)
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


def _evaluate_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate checkpoints with the paper's 10-crop protocol",
        description="Score every clip of a split: consecutive windows (one input over the "
        "whole clip, or --phases of them, for a model trained with --temporal-sampling whole), "
        "10 crops each, averaged scores, softmax. Writes metrics.json, confusion.json, "
        "confusion.png, conditions.md (per water) and errors.md (the misclassified clips) per "
        "checkpoint and a Table III-style table.md.",
    )
    p.add_argument(
        "--checkpoint",
        required=True,
        action="append",
        help="best.pt or last.pt of a run; repeat to compare models in one table",
    )
    p.add_argument("--data", required=True, help="dataset folder")
    p.add_argument(
        "--split", default="test", choices=("train", "test"), help="split to score (default test)"
    )
    p.add_argument(
        "--conditions",
        type=comma_list,
        metavar="IDS",
        help="comma-separated condition ids: score only the split's clips in these waters "
        "(default: all), e.g. the default dataset's five test waters in a larger dataset",
    )
    p.add_argument("--out", help="report folder (default: <first run folder>/eval_<split>)")
    _add_runtime_arguments(p)
    p.add_argument(
        "--workers",
        type=int,
        default=0,
        help="decoding processes (default 0: decoding does not disturb the timings)",
    )
    _add_phases_argument(p)
    _add_crops_argument(p)
    p.add_argument(
        "--ensemble",
        action="store_true",
        help="also score the average of the checkpoints' message probabilities per clip, "
        "reported as one more model named 'ensemble' (needs two or more --checkpoint)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    stream_cli.add_stream_arguments(p, for_evaluate=True)
    p.set_defaults(handler=_evaluate)


def _ensemble_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "ensemble",
        help="average the per-clip probabilities of saved evaluate reports",
        description="Combine models already scored by `aqua-sim evaluate` on the same clips: "
        "each clip's message probabilities, read from the members' metrics.json, are averaged, "
        "as `evaluate --ensemble` does, without decoding a clip or running a model. Writes "
        "the ensemble's report into OUT/ensemble and a table.md comparing it with its members.",
    )
    p.add_argument(
        "reports",
        nargs="+",
        metavar="REPORT",
        help="metrics.json of an `aqua-sim evaluate` report, or its folder "
        "(e.g. runs/NAME/eval_test/NAME); two or more",
    )
    p.add_argument("--out", required=True, help="report folder for the ensemble")
    p.set_defaults(handler=_ensemble)


def _compare_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "compare",
        help="clip-by-clip comparison of saved evaluate reports, with McNemar's test",
        description="Compare two models scored by `aqua-sim evaluate` on the same clips: the "
        "clips each got right, those only one of them got right (overall, per message, per "
        "water) and the exact McNemar p-value, the chance of a split of the disagreeing clips "
        "at least that uneven if each were a coin toss. Given several pairs (A1 B1 A2 B2 ..., "
        "e.g. two recipes at seeds 0, 1, 2), it prints each pair's counts and one test over "
        "their summed disagreeing clips. Reads metrics.json; runs no model.",
    )
    p.add_argument(
        "reports",
        nargs="+",
        metavar="REPORT",
        help="metrics.json files of evaluate reports, or their folders: A B, or pairs "
        "A1 B1 A2 B2 ... to pool",
    )
    p.add_argument(
        "--conditions",
        type=comma_list,
        metavar="IDS",
        help="comma-separated condition ids: compare only the clips in these waters, which "
        "must then be in every report, whatever else they hold (default: all the reports' "
        "clips, the same in each)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="also write compare.md and compare.json into DIR (with several pairs: the pooled "
        "table, and every pair's full comparison in compare.json)",
    )
    p.set_defaults(handler=_compare)


def _predict_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "predict",
        help="recognise the message in one clip, or transcribe a video (--stream)",
        description="Print the recognised message and its probability; with --stream, "
        "slide the model over a video of any length and print a transcript.",
    )
    p.add_argument("clip", nargs="?", help="an MP4 clip (or --stream VIDEO)")
    p.add_argument(
        "--checkpoint",
        required=True,
        help="best.pt or last.pt of a run, or an .onnx file of `aqua-sim export` (run by "
        "onnxruntime on the CPU)",
    )
    p.add_argument("--top", type=int, default=3, help="also list the top N messages (default 3)")
    _add_phases_argument(p)
    _add_crops_argument(p)
    _add_runtime_arguments(p)
    stream_cli.add_stream_arguments(p, for_evaluate=False)
    p.set_defaults(handler=_predict)


def _user_error(exc: Exception) -> int:
    print(f"error: {exc}", file=sys.stderr)
    return 2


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
        return _user_error(
            f"train needs {' and '.join(missing)}, on the command line or in the --config recipe"
        )
    options = train_options(args)
    try:
        summary = train(options)
    except (OSError, ValueError) as exc:
        rank = int(os.environ.get("RANK", "0") or 0)  # torchrun: every rank says why it stops
        return _user_error(exc if rank == 0 else f"(rank {rank}) {exc}")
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


def _print_overall(name: str, summary: dict) -> None:
    o = summary["overall"]
    print(
        f"{name}: accuracy {100 * o['accuracy']:.2f}%, recognition probability "
        f"{o['recognition_probability']:.3f}, top-3 {100 * o['top3_accuracy']:.2f}%, "
        f"{o['inference_time_s']:.3f} s per clip on {o['clips']} {summary.get('split')} clips"
    )


def _evaluate(args: argparse.Namespace) -> int:
    if args.conversations:
        return stream_cli.evaluate_conversations(args)
    from aqua_sim.rrcommnet import data as rdata
    from aqua_sim.rrcommnet import evaluate as reval
    from aqua_sim.rrcommnet import runtime
    from aqua_sim.rrcommnet.train import check_classes, load_checkpoint, model_from_checkpoint

    try:
        runtime.tune_glibc_malloc()
        runtime.set_threads(args.threads)
        dataset = rdata.open_dataset(args.data)
        records = dataset.split(args.split)
        if args.conditions:
            records = rdata.select_conditions(
                records, args.conditions, source=str(dataset.root / args.split / "metadata.jsonl")
            )
        conditions = sorted({r.condition for r in records})
        waters = {c: rdata.water_summary(dataset.info, c) for c in conditions}
        device = runtime.pick_device(args.device)
        amp = runtime.autocast_dtype(device, cpu_bf16=args.bf16)
        out = Path(args.out) if args.out else Path(args.checkpoint[0]).parent / f"eval_{args.split}"
        if args.ensemble and len(args.checkpoint) < 2:
            raise ValueError("--ensemble needs two or more --checkpoint")
        results, used = {}, set()

        def unique(name: str) -> str:
            name = reval.unique_name(name, used)
            used.add(name)
            return name

        def report(name: str, predictions, classes, checkpoint) -> None:
            summary = reval.summarize(predictions, classes)
            summary["checkpoint"], summary["split"] = checkpoint, args.split
            summary["phases"], summary["crops"] = args.phases, args.crops
            summary["conditions"] = conditions
            summary["waters"] = waters
            reval.write_report(summary, out / name, name=name)
            results[name] = summary
            _print_overall(name, summary)

        models, names = [], []
        folders = [Path(p).resolve().parent.name or "model" for p in args.checkpoint]
        # every checkpoint is checked before any clip is read
        for path, folder in zip(args.checkpoint, folders, strict=True):
            ckpt = load_checkpoint(path)
            check_classes(ckpt["class_names"], dataset, path)
            model, classes = model_from_checkpoint(ckpt, path)
            _check_phases(model.config, args.phases, path)
            models.append(runtime.prepare_model(model, device, channels_last=device.type == "cpu"))
            # best.pt and last.pt of one run: name them by file, not folder and folder+
            same_folder = folders.count(folder) > 1
            names.append(unique(f"{folder}-{Path(path).stem}" if same_folder else folder))
        members = reval.evaluate_records(
            models,
            records,
            classes=classes,
            device=device,
            amp_dtype=amp,
            workers=args.workers,
            progress=not args.no_progress,
            phases=args.phases,
            crops=args.crops,
        )
        for name, predictions, path in zip(names, members, args.checkpoint, strict=True):
            report(name, predictions, classes, str(path))
        if args.ensemble:
            report(unique("ensemble"), reval.ensemble(members), classes, args.checkpoint)
        table = reval.write_index(results, out)
    except (OSError, ValueError) as exc:
        return _user_error(exc)
    print(table, end="")
    print(f"report in {out}")
    return 0


def _ensemble(args: argparse.Namespace) -> int:
    from aqua_sim.rrcommnet import evaluate as reval

    try:
        members, summary = reval.ensemble_reports(args.reports)
        name = reval.unique_name("ensemble", members)
        out = Path(args.out)
        reval.write_report(summary, out / name, name=name)
        for member, report in members.items():
            _print_overall(member, report)
        _print_overall(name, summary)
        table = reval.write_index(members | {name: summary}, out)
    except (OSError, ValueError) as exc:
        return _user_error(exc)
    print(table, end="")
    print(f"report in {out}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from aqua_sim.io import write_json, write_text
    from aqua_sim.rrcommnet import compare

    try:
        if len(args.reports) % 2:
            raise ValueError(
                f"compare takes reports in pairs (A B, or A1 B1 A2 B2 ...), got "
                f"{len(args.reports)}: {' '.join(args.reports)}"
            )
        pairs = list(zip(args.reports[::2], args.reports[1::2], strict=True))
        results = [compare.compare_reports(a, b, conditions=args.conditions) for a, b in pairs]
        if len(results) == 1:
            saved, table = results[0], compare.comparison_table(results[0])
        else:
            pooled = compare.pool_comparisons(results)
            saved = {"pairs": results, "pooled": pooled}
            table = compare.pooled_table(results, pooled)
        if args.out:
            write_text(Path(args.out) / "compare.md", table)
            write_json(Path(args.out) / "compare.json", saved)
    except (OSError, ValueError) as exc:
        return _user_error(exc)
    print(table, end="")
    return 0


def _predict(args: argparse.Namespace) -> int:
    if args.stream:
        return stream_cli.run_stream(args)
    import numpy as np
    import torch

    from aqua_sim.rrcommnet import data as rdata
    from aqua_sim.rrcommnet import evaluate as reval
    from aqua_sim.rrcommnet import runtime
    from aqua_sim.rrcommnet.export import is_onnx, load_recognizer

    try:
        runtime.set_threads(args.threads)
        if not args.clip:
            raise ValueError("predict needs a clip (or --stream VIDEO)")
        clip = Path(args.clip)
        if clip.is_dir():
            raise ValueError(f"{clip} is a folder: predict takes one video file (an .mp4)")
        if not clip.is_file():
            raise FileNotFoundError(f"clip not found: {clip}")
        if args.top < 1:
            raise ValueError(f"--top must be at least 1, got {args.top}")
        model, classes = load_recognizer(args.checkpoint, threads=args.threads)
        _check_phases(model.config, args.phases, args.checkpoint)
        device = runtime.pick_device("cpu" if is_onnx(args.checkpoint) else args.device)
        if not is_onnx(args.checkpoint):
            model = runtime.prepare_model(model, device, channels_last=device.type == "cpu")
        frames = rdata.decode_all_frames(clip, crop_px=model.config.crop_px)
        probs, seconds, windows = reval.predict_frames(
            model,
            torch.from_numpy(frames),
            classes=classes,
            device=device,
            amp_dtype=runtime.autocast_dtype(device, cpu_bf16=args.bf16),
            phases=args.phases,
            crops=args.crops,
        )
    except (ImportError, OSError, ValueError) as exc:
        return _user_error(exc)
    order = np.argsort(probs.numpy())[::-1]
    print(f"{classes[order[0]]} {float(probs[order[0]]):.3f}")
    for i in order[1 : max(1, args.top)]:
        print(f"  {classes[i]} {float(probs[i]):.3f}")
    print(f"({windows} window(s), {seconds:.2f} s)", file=sys.stderr)
    return 0
