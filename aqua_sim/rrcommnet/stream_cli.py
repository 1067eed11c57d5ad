"""``aqua-sim predict --stream VIDEO`` and ``aqua-sim evaluate --conversations``: the flags
they add (``add_stream_arguments``) and their handlers, hooked into ``evaluate_cli.py``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from aqua_sim.rrcommnet.cli import user_error

DEFAULT_WINDOW_S = 5.0
DEFAULT_HOP_S = 0.5
DEFAULT_THRESHOLD = 0.5
DEFAULT_MIN_WINDOWS = 2
ROBOTS = ("speaker", "listener", "all")


def add_stream_arguments(p: argparse.ArgumentParser, *, for_evaluate: bool) -> None:
    """The sliding-window flags, shared by predict --stream and evaluate --conversations."""
    title = "streaming (--conversations)" if for_evaluate else "streaming (--stream)"
    g = p.add_argument_group(title)
    if for_evaluate:
        g.add_argument(
            "--conversations",
            action="store_true",
            help="--data is a conversation dataset (generate --conversations): slide the model "
            "over every clip of --split as predict --stream does and score the transcripts "
            "against the ground truth (transcription accuracy, edit distance, mAP at tIoU "
            "0.5, latency); writes conversations.json and transcripts.jsonl into --out; "
            "windows take --window-crops (--crops, --phases, --ensemble are not used)",
        )
        g.add_argument(
            "--robot",
            choices=ROBOTS,
            default="speaker",
            help="whose messages the transcripts are scored against (default speaker, the "
            "robot the camera watches; the listener is near the camera, partly in view)",
        )
    else:
        g.add_argument(
            "--stream",
            metavar="VIDEO",
            help="a video of any length: print a transcript (message, start and end time, "
            "confidence) instead of one answer; windows take --window-crops (--crops and "
            "--phases are for single clips)",
        )
        g.add_argument("--json", metavar="FILE", help="with --stream: also write it as JSON")
    g.add_argument(
        "--window",
        type=float,
        default=DEFAULT_WINDOW_S,
        metavar="S",
        help=f"seconds of video scored at a time (default {DEFAULT_WINDOW_S:g}; the messages "
        "last 3-20 s, most 3-8)",
    )
    g.add_argument(
        "--hop",
        type=float,
        default=DEFAULT_HOP_S,
        metavar="S",
        help=f"seconds between windows (default {DEFAULT_HOP_S:g}); the work grows as 1/hop",
    )
    g.add_argument(
        "--threshold",
        type=float,
        default=DEFAULT_THRESHOLD,
        metavar="P",
        help=f"a window whose best message has a probability below P says none (default "
        f"{DEFAULT_THRESHOLD:g})",
    )
    g.add_argument(
        "--min-windows",
        type=int,
        default=DEFAULT_MIN_WINDOWS,
        metavar="K",
        help=f"a message needs K consecutive windows (default {DEFAULT_MIN_WINDOWS}); it is "
        "transcribed when the K-th is scored",
    )
    g.add_argument(
        "--window-crops",
        type=int,
        choices=(1, 5, 10),
        default=1,
        help="crops per window: 1 (centre, default: fast enough for a live camera), 5, or 10 "
        "(the paper's test protocol)",
    )


def _settings(args) -> dict:
    from aqua_sim.rrcommnet import stream

    stream.check_stream_settings(
        window_s=args.window,
        hop_s=args.hop,
        threshold=args.threshold,
        crops=args.window_crops,
        min_windows=args.min_windows,
    )
    return {"window_s": args.window, "hop_s": args.hop, "crops": args.window_crops}


def _load(args, checkpoint):
    from aqua_sim.rrcommnet import runtime, stream
    from aqua_sim.rrcommnet.export import is_onnx, load_recognizer

    runtime.set_threads(args.threads)
    model, classes = load_recognizer(checkpoint, threads=args.threads)
    device = runtime.pick_device("cpu" if is_onnx(checkpoint) else args.device)
    return stream.prepare(model, device), classes, device


def run_stream(args: argparse.Namespace) -> int:
    """``predict --stream VIDEO``: a transcript of one video."""
    from aqua_sim.io import write_json
    from aqua_sim.rrcommnet import stream

    try:
        if args.clip:
            raise ValueError("give either a clip or --stream VIDEO, not both")
        video = Path(args.stream)
        if not video.is_file():
            raise FileNotFoundError(f"video not found: {video}")
        settings = _settings(args)
        model, classes, device = _load(args, args.checkpoint)

        def progress(seconds: float) -> None:
            print(f"\r{seconds:7.1f} s of video", end="", file=sys.stderr, flush=True)

        result = stream.stream_video(
            model, video, classes=classes, device=device, progress=progress, **settings
        )
        print(file=sys.stderr)
        messages = stream.transcribe(
            result.windows,
            classes,
            threshold=args.threshold,
            min_windows=args.min_windows,
            hop_s=args.hop,
            duration_s=result.duration_s,
        )
    except (ImportError, OSError, ValueError) as exc:
        return user_error(exc)
    print(stream.transcript_text(messages), end="")
    print(
        f"({len(result.windows)} windows of {args.window:g} s every {args.hop:g} s, "
        f"{args.window_crops} crop(s); {result.duration_s:.1f} s of video in "
        f"{result.wall_s:.1f} s: {result.real_time_factor:.2f}x real time)",
        file=sys.stderr,
    )
    if args.json:
        write_json(
            args.json,
            {
                "video": str(video),
                "checkpoint": str(args.checkpoint),
                "settings": settings
                | {"threshold": args.threshold, "min_windows": args.min_windows},
                "duration_s": result.duration_s,
                "wall_s": result.wall_s,
                "real_time_factor": result.real_time_factor,
                "messages": [m.to_dict() for m in messages],
            },
        )
    return 0


def conversation_records(root: Path, split: str) -> list[dict]:
    """The records of a conversation dataset's split (those with ``segments``), by clip id."""
    from aqua_sim.dataset import format as fmt

    path = fmt.metadata_path(root, split)
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is missing: is {root} a dataset, and has it a {split} split?"
        )
    records, bad = fmt.read_records(path)
    if bad:
        raise ValueError(f"{path}: {bad} unreadable line(s); rerun the generator to repair it")
    talks = [r for r in records if isinstance(r.get("segments"), list)]
    if not talks:
        raise ValueError(
            f"{path}: no conversation clips (records with 'segments'); make them with "
            "`aqua-sim generate --conversations N`"
        )
    return sorted(talks, key=lambda r: r["clip_id"])


def truth_messages(record: dict, robot: str) -> list[dict]:
    """The ground-truth messages of a conversation record for ``robot`` (or all), by start."""
    chosen = [s for s in record["segments"] if robot == "all" or s.get("robot") == robot]
    return sorted(chosen, key=lambda s: s["segment"][0])


def evaluate_conversations(args: argparse.Namespace) -> int:
    """``evaluate --conversations``: stream every clip of a split and score the transcripts."""
    from tqdm import tqdm

    from aqua_sim.io import write_json, write_text
    from aqua_sim.rrcommnet import stream, transcripts

    try:
        if len(args.checkpoint) != 1:
            raise ValueError("--conversations scores one --checkpoint at a time")
        checkpoint = args.checkpoint[0]
        settings = _settings(args)
        root = Path(args.data)
        records = conversation_records(root, args.split)
        model, classes, device = _load(args, checkpoint)
        missing = sorted(
            {s["label"] for r in records for s in truth_messages(r, args.robot)} - set(classes)
        )
        if missing:
            raise ValueError(f"{checkpoint} does not know the messages {', '.join(missing)}")
        out = (
            Path(args.out) if args.out else Path(checkpoint).parent / f"conversations_{args.split}"
        )
        truth, said, lines, wall, video_s = [], [], [], 0.0, 0.0
        for record in tqdm(records, desc="conversations", unit="clip", disable=args.no_progress):
            result = stream.stream_video(
                model,
                root / args.split / record["file_name"],
                classes=classes,
                device=device,
                **settings,
            )
            messages = stream.transcribe(
                result.windows,
                classes,
                threshold=args.threshold,
                min_windows=args.min_windows,
                hop_s=args.hop,
                duration_s=result.duration_s,
            )
            truth.append(truth_messages(record, args.robot))
            said.append([m.to_dict() for m in messages])
            wall, video_s = wall + result.wall_s, video_s + result.duration_s
            lines.append(json.dumps({"clip_id": record["clip_id"], "messages": said[-1]}) + "\n")
        summary = transcripts.summarize_conversations(
            truth, said, names=[r["clip_id"] for r in records]
        )
        summary |= {
            "checkpoint": str(checkpoint),
            "data": str(root),
            "split": args.split,
            "robot": args.robot,
            "settings": settings | {"threshold": args.threshold, "min_windows": args.min_windows},
            "real_time_factor": video_s / wall if wall > 0 else None,
        }
        write_text(out / "transcripts.jsonl", "".join(lines))
        write_json(out / "conversations.json", summary)
    except (ImportError, OSError, ValueError) as exc:
        return user_error(exc)
    o = summary["overall"]

    def pct(v):
        return "-" if v is None else f"{100 * v:.1f}%"

    latency = o["latency_s_median"]
    print(
        f"{o['conversations']} conversations, {o['messages']} {args.robot} messages: "
        f"transcription accuracy {pct(o['transcription_accuracy'])} (paper's human study "
        f"88.2%), edit distance {pct(o['edit_distance'])}, mAP@0.5 "
        f"{pct(o[f'map_tiou_{transcripts.MAP_TIOU}'])}, median latency "
        f"{'-' if latency is None else f'{latency:.2f} s'} after a message's end; "
        f"{summary['real_time_factor']:.2f}x real time"
    )
    print(f"report in {out}")
    return 0
