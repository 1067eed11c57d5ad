"""``aqua-sim generate | list | preview | validate | export-frames``: the dataset's commands.

Arguments are checked here (types, ranges) and again by the library (names of messages and
conditions, the output folder); every refusal names the flag and the valid choices.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

from aqua_sim.cli_args import comma_list

_GENERATE_EPILOG = """\
The dataset is resumable: rerun the same command after an interruption (Ctrl-C, a crash, a
kill) and it skips the finished clips and makes the rest; the result is byte for byte the
dataset of an uninterrupted run. Rerunning with more messages, conditions, random conditions
or instances (every other setting the same) extends OUT and keeps its clips; an OUT made with
other settings is refused unless --overwrite. --engine ray makes the same bytes on a Ray
cluster; its workers need no access to OUT. Exit code 0 when every clip was made, 1 when some
failed (they are listed), 2 for bad arguments, 130 when interrupted, 141 when the reader of its
output went away (`| head`).

other commands: aqua-sim list | preview MESSAGE | validate OUT | export-frames OUT DEST
"""


def _size(text: str) -> tuple[int, int]:
    from aqua_sim.dataset.format import DatasetError
    from aqua_sim.dataset.plan import check_size

    parts = text.lower().replace("*", "x").split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 320x256") from None
    try:
        return check_size((width, height))
    except DatasetError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _fps(text: str) -> float:
    from aqua_sim.config import MAX_FPS, check_fps

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    try:
        return check_fps(value)
    except ValueError:
        msg = f"{text}: frames per second must be in (0, {MAX_FPS:g}]"
        raise argparse.ArgumentTypeError(msg) from None


def _int_in(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} must be from {lo} to {hi}")
        return value

    return parse


def _robot_colour(text: str) -> str:
    from aqua_sim.dataset.format import DatasetError
    from aqua_sim.dataset.plan import check_robot_colour

    try:
        return check_robot_colour(text)
    except DatasetError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _layers(text: str) -> list[str]:
    from aqua_sim.dataset.format import LAYERS

    items = comma_list(text)
    unknown = [i for i in items if i not in LAYERS]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"unknown layer(s) {', '.join(unknown)}; valid: {', '.join(LAYERS)}"
        )
    return items


def _share(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{value:g} must be a share from 0 to 1")
    return value


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _add_robot_colour(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot-colour",
        type=_robot_colour,
        default="condition",
        metavar="{condition,per-clip}",
        help="condition: each condition's own robot colour (default); per-clip: draw every "
        "clip's colour from the robot colours, test clips included (each clip's record "
        "names it)",
    )


def add_generate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="data", metavar="OUT", help="dataset folder (default: ./data)")
    p.add_argument(
        "--gestures",
        type=comma_list,
        action="extend",
        metavar="IDS",
        help="comma-separated message ids, e.g. battery_low,u_turn (default: all "
        "messages in gestures/; see 'aqua-sim list')",
    )
    p.add_argument(
        "--conditions",
        type=comma_list,
        action="extend",
        metavar="IDS",
        help="comma-separated condition ids (default: all conditions in "
        "environments/; see 'aqua-sim list')",
    )
    p.add_argument(
        "--random-conditions",
        type=_int_in(0, 1000),
        default=0,
        metavar="N",
        help="also sample N random conditions from the families' distributions "
        "(every fifth is a test condition; default 0)",
    )
    p.add_argument(
        "--instances",
        type=_int_in(1, 1000),
        default=1,
        metavar="K",
        help="varied instances per (message, condition) (default 1)",
    )
    p.add_argument(
        "--seed",
        type=_int_in(0, 2**63 - 1),
        default=0,
        help="master seed; every clip's seed derives from it and the clip's identity (default 0)",
    )
    p.add_argument(
        "--workers",
        type=_int_in(0, 512),
        default=0,
        metavar="N",
        help=f"worker processes; 0 = one per core (default, {_cores()} here; with --engine "
        "ray, one per CPU of the cluster)",
    )
    p.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="where the workers run: local (processes on this machine, default) or ray (actors "
        "on a Ray cluster; needs pip install 'aqua_sim[ray]'); the dataset is the same",
    )
    p.add_argument(
        "--ray-address",
        metavar="auto|HOST:PORT",
        help="the Ray cluster for --engine ray: auto (the one 'ray start' made on this "
        "machine) or its head's HOST:PORT (default: $RAY_ADDRESS, else a Ray started here)",
    )
    p.add_argument(
        "--size",
        type=_size,
        default=(320, 256),
        metavar="WxH",
        help="frame size in pixels, even sides (default 320x256)",
    )
    p.add_argument("--fps", type=_fps, default=30.0, help="frames per second (default 30)")
    p.add_argument(
        "--layers",
        type=_layers,
        action="extend",
        metavar="LIST",
        help="extra per-clip layers in layers/<clip>.npz: depth (16-bit PNG, mm), "
        "mask (robot segmentation, packed bits)",
    )
    _add_robot_colour(p)
    from aqua_sim.dataset.plan import DEFAULT_MIN_VISIBILITY

    p.add_argument(
        "--conversations",
        type=_int_in(1, 1000),
        metavar="N",
        help="instead of one message per clip: N conversation clips per condition, the "
        "speaker performing 2-6 messages (drawn from --gestures) and the listener robot in "
        "front of the camera answering; viewpoints head-on, side and from above in turn "
        "(docs/dataset.md); not with --instances, --layers or --robot-colour per-clip",
    )
    p.add_argument(
        "--min-visibility",
        type=_share,
        default=DEFAULT_MIN_VISIBILITY,
        metavar="SHARE",
        help="share of every clip's frames in which the robot must be visible (contrast >= 8 "
        "levels against its surround, see docs/rendering.md); in murky water the listener "
        "closes in until it is, and a clip still short of it is reported as failed, not "
        "written (default %(default)g; 0 turns the rule off and keeps the drawn distances)",
    )
    p.add_argument(
        "--allow-infeasible",
        action="store_true",
        help="for experiments: load gestures that ask for more than the autopilot's rate "
        "limits, and label clips whose gesture missed a segment target (by default such a "
        "clip is not written but reported as failed, naming the file, the segment and the "
        "commanded and achieved angles)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="delete the dataset in OUT (only the generator's own files) and start "
        "again; without it a run resumes an OUT made with the same settings "
        "and refuses one made with others",
    )


def register(sub: argparse._SubParsersAction) -> None:
    from aqua_sim.dataset.plan import DEFAULT_MIN_VISIBILITY

    p = sub.add_parser(
        "generate",
        help="render the labelled gesture dataset (default: every message in every "
        "condition, into ./data)",
        description="Render every (message, condition, instance) as an H.264 MP4 with its "
        "metadata, annotation lists and ground truth, in parallel worker processes.",
        epilog=_GENERATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_generate_arguments(p)
    p.set_defaults(handler=run_generate)

    p = sub.add_parser("list", help="list the messages and the water conditions")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(handler=run_list)

    p = sub.add_parser(
        "preview",
        help="render one clip and a contact sheet of its frames",
        description="Render one clip exactly as 'generate' would with the same "
        "seed, plus a PNG contact sheet of 12 of its frames.",
    )
    p.add_argument("message", metavar="MESSAGE", help="message id, e.g. battery_low")
    p.add_argument("--condition", metavar="ID", help="condition id (default: the first one)")
    p.add_argument("--out", default="preview", help="output folder (default: ./preview)")
    p.add_argument("--seed", type=_int_in(0, 2**63 - 1), default=0, help="master seed (default 0)")
    p.add_argument("--instance", type=_int_in(0, 999), default=0, help="instance (default 0)")
    p.add_argument(
        "--size", type=_size, default=(320, 256), metavar="WxH", help="frame size (default 320x256)"
    )
    p.add_argument("--fps", type=_fps, default=30.0, help="frames per second (default 30)")
    _add_robot_colour(p)
    p.add_argument(
        "--min-visibility",
        type=_share,
        default=DEFAULT_MIN_VISIBILITY,
        metavar="SHARE",
        help="as for generate (default %(default)g)",
    )
    p.set_defaults(handler=run_preview)

    p = sub.add_parser(
        "validate",
        help="check that every file of a dataset decodes and agrees with the metadata and "
        "SHA256SUMS",
    )
    p.add_argument("out", metavar="OUT", help="dataset folder")
    p.add_argument(
        "--quick", action="store_true", help="count packets instead of decoding every frame"
    )
    p.set_defaults(handler=run_validate)

    p = sub.add_parser(
        "export-frames",
        help="export to the frame folders of the RRCommNet / Late-Temporal-BERT trainers",
        description="Write DEST/rrcomm_frames/<clip>/img_00001.jpg ... and the "
        "split files DEST/settings/rrcomm/{train,val}_split1.txt "
        "(also *_rgb_split1.txt) of '<clip_dir> <num_frames> <label>'"
        " lines; test clips go to the val lists. Resumable.",
    )
    p.add_argument("out", metavar="OUT", help="dataset folder")
    p.add_argument("dest", metavar="DEST", help="export folder")
    p.add_argument("--quality", type=_int_in(1, 100), default=95, help="JPEG quality (95)")
    p.set_defaults(handler=run_export)


def _error(command: str, message: str) -> int:
    print(f"aqua-sim {command}: error: {message}", file=sys.stderr)
    return 2


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def run_generate(args: argparse.Namespace) -> int:
    from aqua_sim.dataset.generate import generate_dataset

    signal.signal(signal.SIGTERM, _raise_interrupt)  # `kill` stops as cleanly as Ctrl-C
    if getattr(args, "conversations", None):
        return run_generate_conversations(args)
    report, code = _run_generator(
        lambda: generate_dataset(
            args.out,
            gestures=args.gestures,
            conditions=args.conditions,
            random_conditions=args.random_conditions,
            instances=args.instances,
            seed=args.seed,
            workers=args.workers or None,
            size=args.size,
            fps=args.fps,
            layers=args.layers or (),
            overwrite=args.overwrite,
            robot_colour=args.robot_colour,
            engine=args.engine,
            ray_address=args.ray_address,
            allow_infeasible=args.allow_infeasible,
            min_visibility=args.min_visibility,
        )
    )
    if report is None:
        return code
    print(report.summary())
    return 0 if report.ok else 1


def _run_generator(make):
    """``(make(), None)``, or ``(None, exit status)`` when the request is refused (the error is
    printed, 2) or interrupted (finished clips are kept and the rerun resumes, 130)."""
    from aqua_sim.config import ConfigError
    from aqua_sim.dataset.format import DatasetError

    try:
        return make(), None
    except (DatasetError, ConfigError) as exc:
        return None, _error("generate", str(exc))
    except KeyboardInterrupt:
        print(
            "interrupted: finished clips are kept; rerun the same command to resume",
            file=sys.stderr,
        )
        return None, 130


def run_generate_conversations(args: argparse.Namespace) -> int:
    """``generate --conversations N`` (aqua_sim.dataset.conversations_run)."""
    from aqua_sim.dataset.conversations_run import generate_conversations

    refused = [
        flag
        for flag, given in (
            ("--instances", args.instances != 1),
            ("--layers", bool(args.layers)),
            ("--robot-colour per-clip", args.robot_colour != "condition"),
        )
        if given
    ]
    if refused:
        return _error("generate", f"--conversations does not take {', '.join(refused)}")
    report, code = _run_generator(
        lambda: generate_conversations(
            args.out,
            count=args.conversations,
            gestures=args.gestures,
            conditions=args.conditions,
            random_conditions=args.random_conditions,
            seed=args.seed,
            workers=args.workers or _cores(),
            size=args.size,
            fps=args.fps,
            overwrite=args.overwrite,
        )
    )
    if report is None:
        return code
    done = report["already_done"] + report["made"]
    print(
        f"{done} of {report['planned']} conversation clips in {args.out} ({report['made']} "
        f"made now, {report['already_done']} already there)"
    )
    for line in report["failed"]:
        print(f"FAILED {line}")
    return 0 if done == report["planned"] and not report["failed"] else 1


def run_list(args: argparse.Namespace) -> int:
    import json

    from aqua_sim.conditions import load_conditions
    from aqua_sim.config import ConfigError
    from aqua_sim.sim.gestures import load_gestures

    try:
        gestures, conditions = load_gestures(), load_conditions()
    except ConfigError as exc:
        return _error("list", str(exc))
    if args.json:
        print(
            json.dumps(
                {
                    "messages": [
                        {
                            "id": g.id,
                            "index": g.index,
                            "label": g.label,
                            "type": g.type,
                            "description": g.description,
                        }
                        for g in gestures.values()
                    ],
                    "conditions": [
                        {
                            "id": c.id,
                            "family": c.family,
                            "split": c.split,
                            "description": c.description,
                        }
                        for c in conditions.values()
                    ],
                },
                indent=2,
            )
        )
        return 0
    print(f"messages ({len(gestures)}; ids for --gestures):")
    for g in gestures.values():
        print(f"  {g.index:2d}  {g.id:22s} {g.label:22s} {g.type:4s} {g.description}")
    print(f"\nconditions ({len(conditions)}; ids for --conditions):")
    for c in conditions.values():
        print(f"  {c.id:22s} {c.family:6s} {c.split:5s} {c.description}")
    return 0


def run_preview(args: argparse.Namespace) -> int:
    from aqua_sim.config import ConfigError
    from aqua_sim.dataset.format import DatasetError
    from aqua_sim.dataset.tools import preview_clip
    from aqua_sim.render.visibility import RobotNotVisible
    from aqua_sim.sim.flight import GestureNotFlown

    try:
        paths = preview_clip(
            args.message,
            condition=args.condition,
            out_dir=args.out,
            seed=args.seed,
            instance=args.instance,
            size=args.size,
            fps=args.fps,
            robot_colour=args.robot_colour,
            min_visibility=args.min_visibility,
        )
    except (DatasetError, ConfigError, GestureNotFlown, RobotNotVisible) as exc:
        return _error("preview", str(exc))
    for kind, path in paths.items():
        print(f"{kind:13s} {path}")
    return 0


def run_validate(args: argparse.Namespace) -> int:
    from aqua_sim.dataset import format as fmt
    from aqua_sim.dataset.format import DatasetError
    from aqua_sim.dataset.tools import validate_dataset

    try:
        report = validate_dataset(args.out, decode=not args.quick)
    except DatasetError as exc:
        return _error("validate", str(exc))
    for line in report.warnings:
        print(f"warning: {line}")
    for line in report.problems:
        print(f"problem: {line}")
    verdict = "OK" if report.ok else f"{len(report.problems)} problem(s)"
    refused = f" ({report.refused} refused at generation, {fmt.REFUSED})" if report.refused else ""
    print(
        f"{verdict}: {report.clips} clips{refused}, {report.frames} frames, "
        f"{report.checksummed} checksums checked in {args.out}"
    )
    return 0 if report.ok else 1


def run_export(args: argparse.Namespace) -> int:
    from aqua_sim.dataset.format import DatasetError
    from aqua_sim.dataset.tools import export_frames

    try:
        made, total = export_frames(args.out, args.dest, quality=args.quality)
    except DatasetError as exc:
        return _error("export-frames", str(exc))
    print(f"{total} clip(s) in {args.dest}: {made} exported now, {total - made} already there")
    return 0
