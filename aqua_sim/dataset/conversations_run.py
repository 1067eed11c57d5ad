"""``generate --conversations N``: render the conversation clips, resumable; and ``validate``
of such a dataset.

Crash safety and resuming are those of single-message datasets: a clip is finished when its
record is in ``<split>/metadata.jsonl``, written only after its video and ground truth are
complete; a rerun makes the missing clips; at the end metadata and the ActivityNet-style
segment lists are rewritten sorted by clip id and ``SHA256SUMS`` lists every file once every
planned clip is in.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

from aqua_sim import __version__
from aqua_sim.dataset import files, video
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.conversation import (
    KIND,
    MAX_CONVERSATIONS,
    SEGMENTS_SUFFIX,
    ConversationHandler,
    ConversationSettings,
    plan_conversations,
)
from aqua_sim.dataset.format import DatasetError
from aqua_sim.dataset.plan import (
    check_int,
    check_size,
    condition_config,
    gesture_digest,
    resolve_inputs,
)
from aqua_sim.dataset.pool import Task, run_tasks
from aqua_sim.dataset.tools import check_video
from aqua_sim.io import write_json, write_text


def segments_path(root: Path, split: str) -> Path:
    return root / fmt.ANNOTATIONS_DIR / f"{split}{SEGMENTS_SUFFIX}"


def activitynet(split: str, records: list[dict]) -> dict:
    """The split's segments in ActivityNet's JSON layout (``database/<clip>/annotations``)."""
    return {
        "version": f"aqua-sim {KIND} {fmt.FORMAT_VERSION}",
        "database": {
            r["clip_id"]: {
                "subset": split,
                "duration": r["duration_s"],
                "fps": r["fps"],
                "url": f"{split}/{r['file_name']}",
                "annotations": [
                    {"segment": s["segment"], "label": s["label"], "robot": s["robot"]}
                    for s in r["segments"]
                ],
            }
            for r in sorted(records, key=lambda r: r["clip_id"])
        },
    }


def _description(all_gestures, selected, conditions, jobs, config) -> dict:
    splits = {
        split: {
            "conditions": [c.id for c in conditions if c.split == split],
            "clips": sum(j.split == split for j in jobs),
        }
        for split in fmt.SPLITS
    }
    return {
        "name": "aqua-sim RRCommNet conversations",
        "kind": KIND,
        "format_version": fmt.FORMAT_VERSION,
        "classes": [{"index": g.index, "label_id": g.index - 1, "label": g.label, "id": g.id}
                    for g in all_gestures.values()],
        "messages_used": [g.id for g in selected],
        "num_classes": len(all_gestures),
        "fps": config["fps"], "width": config["width"], "height": config["height"],
        "generator": {"name": "aqua-sim", "version": __version__},
        "master_seed": config["seed"],
        "num_clips": len(jobs),
        "splits": splits,
        "layers": [],
        "config": config,
    }  # fmt: skip


def _prepare(out_dir: Path, description: dict, overwrite: bool) -> None:
    """Refuse an OUT made otherwise (unless ``overwrite``); write dataset.json, classInd.txt."""
    existing = out_dir / fmt.DATASET_JSON
    if existing.exists() and not overwrite:
        try:
            old = json.loads(existing.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            old = {}
        if old.get("kind") != KIND or old.get("config") != description["config"]:
            raise DatasetError(
                f"{out_dir} holds a dataset made with other settings (or of single messages); "
                "pass --overwrite to delete it and start again, or choose another --out"
            )
    elif not existing.exists() and any(p.name != fmt.LOCK_FILE for p in out_dir.iterdir()):
        if not overwrite:
            raise DatasetError(f"{out_dir} is not empty and is not an aqua-sim dataset")
    if overwrite:
        import shutil

        for name in fmt.OWNED_ENTRIES:
            path = out_dir / name
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()
    files.remove_stale_temporaries(out_dir)
    (out_dir / fmt.CHECKSUMS).unlink(missing_ok=True)
    write_json(existing, description)
    write_text(
        out_dir / fmt.CLASS_IND, fmt.class_index_text([c["label"] for c in description["classes"]])
    )


def _paths(out_dir: Path, job) -> tuple[Path, Path]:
    return out_dir / job.split / job.file_name, fmt.ground_truth_path(out_dir, job.clip_id)


def _finished(out_dir: Path, jobs) -> set[str]:
    """Clips complete on disk; each split's metadata is rewritten to exactly those."""
    by_id = {j.clip_id: j for j in jobs}
    done = set()
    for split in fmt.SPLITS:
        path = fmt.metadata_path(out_dir, split)
        records, _ = fmt.read_records(path)
        keep = [
            r for r in records
            if (job := by_id.get(r["clip_id"])) is not None and job.split == split
            and r.get("seed") == job.seed and all(p.is_file() for p in _paths(out_dir, job))
        ]  # fmt: skip
        done.update(r["clip_id"] for r in keep)
        if keep or path.exists():
            fmt.write_records(path, keep)
    return done


def _finalize(out_dir: Path, jobs) -> None:
    finished = set()
    for split in fmt.SPLITS:
        if not any(j.split == split for j in jobs):
            continue
        path = fmt.metadata_path(out_dir, split)
        records, _ = fmt.read_records(path)
        fmt.write_records(path, records)
        write_json(segments_path(out_dir, split), activitynet(split, records))
        finished.update(r["clip_id"] for r in records)
    if all(j.clip_id in finished for j in jobs):
        paths = [p for j in jobs for p in _paths(out_dir, j)]
        write_text(out_dir / fmt.CHECKSUMS, files.checksums_text(out_dir, paths))


def generate_conversations(
    out_dir,
    *,
    count: int,
    gestures=None,
    conditions=None,
    random_conditions: int = 0,
    seed: int = 0,
    workers: int = 1,
    size=(320, 256),
    fps: float = 30.0,
    overwrite: bool = False,
    progress: bool = True,
) -> dict:
    """Render ``count`` conversations per condition into ``out_dir``, resuming an earlier run.
    ``gestures`` are the message ids the conversations draw from (None: all). Returns counts:
    planned, already there, made, failed (with their errors)."""  # fmt: skip
    from tqdm import tqdm

    count = check_int("conversations", count, 1, MAX_CONVERSATIONS)
    size = check_size(size)
    fps = float(video.frame_rate(float(fps)))
    out_dir = Path(out_dir)
    all_gestures, selected, chosen = resolve_inputs(gestures, conditions, random_conditions, seed)
    pool = {g.id: g for g in selected}
    jobs = plan_conversations(chosen, count=count, seed=seed)
    config = {
        "format_version": fmt.FORMAT_VERSION, "kind": KIND, "seed": seed,
        "conversations_per_condition": count,
        "messages": {g.id: gesture_digest(g) for g in selected},
        "conditions": {c.id: condition_config(c) for c in chosen},
        "random_conditions": random_conditions,
        "width": size[0], "height": size[1], "fps": fps,
        "video": {"encoder": video.CODEC, "pix_fmt": video.PIX_FMT, "preset": video.PRESET,
                  "crf": video.CRF},
    }  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    report = {"planned": len(jobs), "already_done": 0, "made": 0, "failed": []}
    with files.OutputLock(out_dir):
        _prepare(out_dir, _description(all_gestures, selected, chosen, jobs, config), overwrite)
        done = _finished(out_dir, jobs)
        todo = [j for j in jobs if j.clip_id not in done]
        report["already_done"] = len(done)
        try:
            if todo:
                from aqua_sim.render import gl

                if gl.ensure_backend() is None:
                    raise DatasetError(gl.gl_unavailable_message(None))
                conds = {c.id: c for c in chosen}
                tasks = [
                    Task(j.clip_id, j.condition_id, (j, pool, conds[j.condition_id], seed))
                    for j in todo
                ]
                settings = ConversationSettings(str(out_dir), size[0], size[1], fps)
                env = {"LP_NUM_THREADS": "1"} if workers > 1 else {}
                by_id = {j.clip_id: j for j in todo}
                bar = tqdm(
                    total=len(jobs),
                    initial=len(done),
                    unit="clip",
                    desc="conversations",
                    disable=not progress,
                    file=sys.stderr,
                )
                start = time.perf_counter()
                results = run_tasks(tasks, handler_factory=functools.partial(
                    ConversationHandler, settings), workers=max(1, min(workers, len(todo))),
                    env=env)  # fmt: skip
                try:
                    for result in results:
                        job = by_id[result.key]
                        if result.ok:
                            fmt.append_record(
                                fmt.metadata_path(out_dir, job.split), result.value["record"]
                            )
                            report["made"] += 1
                        else:
                            report["failed"].append(f"{job.clip_id}: {result.error}")
                            bar.write(f"FAILED {job.clip_id}: {result.error}", file=sys.stderr)
                        bar.update(1)
                finally:
                    results.close()
                    bar.close()
                report["wall_s"] = time.perf_counter() - start
        finally:
            _finalize(out_dir, jobs)
    return report


# -- validate ------------------------------------------------------------------------------


def validate_conversations(out_dir: Path, description: dict, report, *, decode: bool) -> None:
    """Every clip of a conversation dataset against its record, ground truth and segment list;
    problems go into ``report`` (a ``tools.ValidationReport``)."""
    problem = report.problems.append
    width, height, fps = description["width"], description["height"], description["fps"]
    labels = [c["label"] for c in description["classes"]]
    for split, info in description["splits"].items():
        if not info["clips"]:
            continue
        meta = fmt.metadata_path(out_dir, split)
        records, bad = fmt.read_records(meta)
        if bad:
            problem(f"{split}/{fmt.METADATA}: {bad} unreadable line(s)")
        if len(records) != info["clips"]:
            problem(
                f"{split}: {len(records)} of {info['clips']} clips in {fmt.METADATA} "
                "(incomplete run? rerun the same generate command)"
            )
        for record in records:
            _check_conversation(
                out_dir, split, record, labels, (width, height, fps), decode, report
            )
        seg_file = segments_path(out_dir, split)
        try:
            if json.loads(seg_file.read_text(encoding="utf-8")) != activitynet(split, records):
                problem(f"{seg_file.relative_to(out_dir)} does not match {split}/{fmt.METADATA}")
        except (OSError, json.JSONDecodeError) as exc:
            problem(f"{seg_file.relative_to(out_dir)}: {exc}")
        listed = {r["file_name"] for r in records}
        for mp4 in sorted((out_dir / split).glob("*/*.mp4")):
            if mp4.relative_to(out_dir / split).as_posix() not in listed:
                problem(
                    f"{split}/{mp4.relative_to(out_dir / split).as_posix()} is not in "
                    f"{fmt.METADATA} (left by an interrupted run?)"
                )


def _check_conversation(out_dir, split, record, labels, geometry, decode, report) -> None:
    problem = report.problems.append
    if not check_video(out_dir, split, record, geometry, decode, report):
        return
    name, frames = f"{split}/{record['file_name']}", record.get("frames")
    try:
        truth = files.read_npz(fmt.ground_truth_path(out_dir, record["clip_id"]))
    except Exception as exc:  # noqa: BLE001
        problem(f"ground_truth/{record['clip_id']}.npz: cannot be read ({exc})")
        return
    missing = fmt.truth_problems(truth, fmt.CONVERSATION_TRUTH_KEYS, frames)
    for line in missing:
        problem(f"ground_truth/{record['clip_id']}.npz: {line}")
    if missing:
        return
    for s in record.get("segments", []):
        first, last = s["frames"]
        ok_label = 0 <= s["label_id"] < len(labels) and labels[s["label_id"]] == s["label"]
        inside = 0 <= first <= last < frames and 0 <= s["segment"][0] < s["segment"][1]
        ids = truth.get(f"{s['robot']}_label_id")
        if (
            not ok_label
            or not inside
            or ids is None
            or np.any(ids[first : last + 1] != s["label_id"])
        ):
            problem(
                f"{name}: segment {s['label']} of the {s['robot']} at frames {first}-{last} "
                "disagrees with classInd.txt, the clip's length or the per-frame labels"
            )


def run_validate_hook(out_dir: Path, description: dict, report, *, decode: bool) -> bool:
    """``validate``'s hook: True (and the checks done) when ``out_dir`` holds conversations."""
    if description.get("kind") != KIND:
        return False
    validate_conversations(out_dir, description, report, decode=decode)
    return True
