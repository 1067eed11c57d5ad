"""``aqua-sim evaluate``, ``ensemble``, ``compare`` and ``predict``: scoring trained models
on a split or one clip, and combining or comparing the reports evaluate saved.

``predict --stream`` and ``evaluate --conversations`` hand over to :mod:`stream_cli`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from aqua_sim.cli_args import comma_list
from aqua_sim.rrcommnet import stream_cli
from aqua_sim.rrcommnet.cli import add_runtime_arguments, user_error

TEST_CROPS = (10, 5)  # data.TEST_CROPS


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


def _check_phases(config, phases: int, checkpoint) -> None:
    """``data.check_test_phases`` before any clip is read, naming the checkpoint."""
    from aqua_sim.rrcommnet import data as rdata

    try:
        rdata.check_test_phases(config.temporal_sampling, phases)
    except ValueError as exc:
        raise ValueError(f"{checkpoint}: --{exc}") from None


def register(subparsers) -> None:
    """Adds ``evaluate``, ``ensemble``, ``compare`` and ``predict``, one parser builder each."""
    for build in (_evaluate_parser, _ensemble_parser, _compare_parser, _predict_parser):
        build(subparsers)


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
        action="append",
        help="best.pt or last.pt of a run; repeat to compare models in one table (default: the "
        "bundled rrcommnet-cpu model, models/rrcommnet-cpu/README.md)",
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
    p.add_argument(
        "--out",
        help="report folder (default: <first run folder>/eval_<split>, or "
        "conversations_<split> with --conversations; ./eval_<split> or "
        "./conversations_<split> for the bundled model)",
    )
    add_runtime_arguments(p)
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
        help="best.pt or last.pt of a run, or an .onnx file of `aqua-sim export` (run by "
        "onnxruntime on the CPU); default: the bundled rrcommnet-cpu model "
        "(models/rrcommnet-cpu/README.md)",
    )
    p.add_argument("--top", type=int, default=3, help="also list the top N messages (default 3)")
    _add_phases_argument(p)
    _add_crops_argument(p)
    add_runtime_arguments(p)
    stream_cli.add_stream_arguments(p, for_evaluate=False)
    p.set_defaults(handler=_predict)


def _print_overall(name: str, summary: dict) -> None:
    o = summary["overall"]
    print(
        f"{name}: accuracy {100 * o['accuracy']:.2f}%, recognition probability "
        f"{o['recognition_probability']:.3f}, top-3 {100 * o['top3_accuracy']:.2f}%, "
        f"{o['inference_time_s']:.3f} s per clip on {o['clips']} {summary.get('split')} clips"
    )


def _evaluate(args: argparse.Namespace) -> int:
    if not args.checkpoint:  # the bundled model; its report goes here, not into models/
        from aqua_sim.rrcommnet.checkpoint import checkpoint_or_bundled

        try:
            args.checkpoint = [checkpoint_or_bundled(None)]
        except FileNotFoundError as exc:
            return user_error(exc)
        kind = "conversations" if args.conversations else "eval"
        args.out = args.out or f"{kind}_{args.split}"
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
        return user_error(exc)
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
        return user_error(exc)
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
        return user_error(exc)
    print(table, end="")
    return 0


def _predict(args: argparse.Namespace) -> int:
    from aqua_sim.rrcommnet.checkpoint import checkpoint_or_bundled

    try:
        args.checkpoint = checkpoint_or_bundled(args.checkpoint)
    except FileNotFoundError as exc:
        return user_error(exc)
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
        return user_error(exc)
    order = np.argsort(probs.numpy())[::-1]
    print(f"{classes[order[0]]} {float(probs[order[0]]):.3f}")
    for i in order[1 : max(1, args.top)]:
        print(f"  {classes[i]} {float(probs[i]):.3f}")
    print(f"({windows} window(s), {seconds:.2f} s)", file=sys.stderr)
    return 0
