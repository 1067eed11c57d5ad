"""The gesture dataset on disk: render every planned clip in parallel, crash-safe and resumable.

A clip is finished when its line is in ``<split>/metadata.jsonl``; that line is written only
after the clip's video and ground truth are complete on disk (each written under a temporary
name and renamed), so a rerun skips finished clips and redoes the rest, and killing a run at
any moment loses at most the clips in flight. At the end the metadata and annotation lists are
rewritten sorted by clip id, so their bytes do not depend on the order in which clips finished:
an interrupted and resumed run gives byte for byte the dataset of an uninterrupted one.

The plan and seeds are in :mod:`aqua_sim.dataset.plan`, one clip's recipe in
:mod:`aqua_sim.dataset.worker`, the worker processes in :mod:`aqua_sim.dataset.pool`, the
writers in :mod:`aqua_sim.dataset.files`.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from aqua_sim.dataset import card, files, video
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.format import DatasetError
from aqua_sim.dataset.plan import (
    DEFAULT_FPS,
    DEFAULT_SIZE,
    MAX_INSTANCES,
    MAX_RANDOM_CONDITIONS,
    ClipJob,
    check_int,
    check_layers,
    check_robot_colour,
    check_size,
    dataset_description,
    plan_jobs,
    resolve_inputs,
    resolved_config,
)
from aqua_sim.dataset.pool import Task, run_tasks
from aqua_sim.dataset.worker import STAGES, ClipHandler, ClipSettings, paths_for
from aqua_sim.io import write_json, write_text

# Stop scheduling when this many clips failed and none succeeded: the fault is systematic.
_GIVE_UP_AFTER_FAILURES = 5


@dataclasses.dataclass(frozen=True)
class ClipFailure:
    """A clip that could not be made, and why."""

    clip_id: str
    message: str
    condition: str
    error: str
    detail: str = ""

    def line(self) -> str:
        return f"FAILED {self.message} in {self.condition} ({self.clip_id}): {self.error}"


@dataclasses.dataclass
class GenerationReport:
    """What a run did; ``ok`` is true when every planned clip is on disk."""

    out_dir: Path
    planned: int
    already_done: int
    made: int = 0
    failures: list[ClipFailure] = dataclasses.field(default_factory=list)
    frames: int = 0
    wall_s: float = 0.0
    stage_s: dict = dataclasses.field(default_factory=dict)
    workers: int = 1
    gave_up: bool = False

    @property
    def complete(self) -> bool:
        return self.already_done + self.made == self.planned

    @property
    def ok(self) -> bool:
        return self.complete and not self.failures

    def summary(self) -> str:
        lines = [
            f"{self.already_done + self.made} of {self.planned} clips in {self.out_dir} "
            f"({self.made} made now, {self.already_done} already there)"
        ]
        if self.made:
            rate = self.frames / self.wall_s if self.wall_s > 0 else float("nan")
            lines.append(
                f"{self.frames} frames in {_hms(self.wall_s)} with {self.workers} "
                f"worker(s): {rate:.1f} frames/s"
            )
            busy = sum(self.stage_s.values())
            if busy > 0:
                names = {"setup": "renderer set-up", "image_formation": "image formation"}
                parts = ", ".join(
                    f"{names.get(k, k)} {100 * v / busy:.0f}%"
                    for k, v in self.stage_s.items()
                    if v > 0
                )
                lines.append(f"worker time: {parts}")
        for failure in self.failures:
            lines.append(failure.line())
        if self.gave_up:
            lines.append(
                f"stopped after the first {len(self.failures)} clips all failed; "
                "fix the cause and rerun (finished clips are kept)"
            )
        elif not self.complete:
            lines.append("incomplete: rerun the same command to make the missing clips")
        return "\n".join(lines)


def _hms(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _prepare_out_dir(out_dir: Path, description: dict, overwrite: bool) -> None:
    """Refuse an OUT made with another config (unless ``overwrite``); write dataset.json."""
    existing = out_dir / fmt.DATASET_JSON
    if existing.exists() and not overwrite:
        try:
            old = json.loads(existing.read_text(encoding="utf-8")).get("config")
        except (json.JSONDecodeError, AttributeError):
            old = None
        if old != description["config"]:
            if isinstance(old, dict):
                differ = [
                    k for k in description["config"] if old.get(k) != description["config"][k]
                ]
            else:
                differ = ["(unreadable dataset.json)"]
            raise DatasetError(
                f"{out_dir} holds a dataset made with a different config (differs in: "
                f"{', '.join(differ)}); pass --overwrite to delete it and start again, or "
                "choose another --out"
            )
    elif not existing.exists() and not overwrite:
        others = [
            p.name
            for p in out_dir.iterdir()
            if p.name != fmt.LOCK_FILE and not p.name.endswith(".tmp")
        ]
        if others:
            raise DatasetError(
                f"{out_dir} is not empty and is not an aqua-sim dataset (no dataset.json; holds "
                f"{', '.join(sorted(others)[:5])}); choose an empty or new folder, or pass "
                "--overwrite (it removes only the generator's own files and folders)"
            )
    if overwrite:
        for name in fmt.OWNED_ENTRIES:
            path = out_dir / name
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            elif path.exists() or path.is_symlink():
                path.unlink()
    files.remove_stale_temporaries(out_dir)
    # The listing comes back only when every planned clip is in (``_finalize``).
    (out_dir / fmt.CHECKSUMS).unlink(missing_ok=True)
    write_json(existing, description)
    labels = [c["label"] for c in description["classes"]]
    write_text(out_dir / fmt.CLASS_IND, fmt.class_index_text(labels))


def _finished_records(out_dir: Path, jobs: list[ClipJob], layers: bool) -> dict[str, dict]:
    """Records of clips already complete on disk; the metadata files are rewritten to them."""
    by_id = {j.clip_id: j for j in jobs}
    done: dict[str, dict] = {}
    for split in fmt.SPLITS:
        path = out_dir / split / fmt.METADATA
        records, _ = fmt.read_records(path)
        keep = []
        for record in records:
            job = by_id.get(record["clip_id"])
            if job is None or job.split != split or record.get("file_name") != job.file_name:
                continue
            if record.get("seed") != job.seed:
                continue
            if not all(p is None or p.is_file() for p in paths_for(out_dir, job, layers)):
                continue
            keep.append(record)
            done[job.clip_id] = record
        if keep or path.exists() or any(j.split == split for j in jobs):
            fmt.write_records(path, keep)
    return done


def _finalize(out_dir: Path, jobs: list[ClipJob], layers: bool) -> None:
    """Metadata and annotation lists, sorted by clip id, and the dataset card, written
    atomically; then, if every planned clip is in, ``SHA256SUMS`` over all their files (so its
    presence means complete)."""
    finished = set()
    for split in fmt.SPLITS:
        if not any(j.split == split for j in jobs):
            continue
        path = out_dir / split / fmt.METADATA
        records, _ = fmt.read_records(path)
        fmt.write_records(path, records)
        write_text(out_dir / "annotations" / f"{split}.txt", fmt.annotation_lines(split, records))
        finished.update(r["clip_id"] for r in records)
    description = json.loads((out_dir / fmt.DATASET_JSON).read_text(encoding="utf-8"))
    write_text(out_dir / fmt.DATASET_CARD, card.dataset_card(description))
    if all(j.clip_id in finished for j in jobs):
        paths = [p for j in jobs for p in paths_for(out_dir, j, layers) if p is not None]
        write_text(out_dir / fmt.CHECKSUMS, files.checksums_text(out_dir, paths))


def generate_dataset(
    out_dir: str | os.PathLike,
    *,
    gestures: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    random_conditions: int = 0,
    instances: int = 1,
    seed: int = 0,
    workers: int | None = None,
    size: tuple[int, int] = DEFAULT_SIZE,
    fps: float = DEFAULT_FPS,
    layers: Sequence[str] = (),
    overwrite: bool = False,
    max_duration_s: float | None = None,
    robot_colour: str = "condition",
    progress: bool = True,
) -> GenerationReport:
    """Render the dataset into ``out_dir``, resuming whatever an earlier run of it finished.

    ``gestures`` and ``conditions`` are ids (file stems; None: all). ``max_duration_s`` cuts
    every clip to its first seconds: the gesture is truncated, not sped up (for quick tests).
    ``robot_colour`` is ``"condition"`` (each condition's own) or ``"per-clip"`` (drawn per clip).
    Raises :class:`DatasetError` for bad arguments or a refused ``out_dir``; clip failures do not
    raise, they are in the report. Workers are started with ``spawn``, which re-imports the
    calling script: call this under ``if __name__ == "__main__":`` in a script.
    """
    # 1. Check the arguments before touching anything.
    size = check_size(size)
    try:
        fps = float(video.frame_rate(float(fps)))
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"fps: {exc}") from None
    layers = check_layers(layers)
    instances = check_int("instances", instances, 1, MAX_INSTANCES)
    random_conditions = check_int("random_conditions", random_conditions, 0, MAX_RANDOM_CONDITIONS)
    seed = check_int("seed", seed, 0, 2**63 - 1)
    robot_colour = check_robot_colour(robot_colour)
    workers = default_workers() if workers is None else check_int("workers", workers, 1, 512)
    if max_duration_s is not None and not (math.isfinite(max_duration_s) and max_duration_s > 0):
        raise DatasetError(f"max_duration_s={max_duration_s} must be a positive number of seconds")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise DatasetError(f"--out {out_dir} exists and is not a folder")

    # 2. Plan every clip.
    all_gestures, selected, chosen = resolve_inputs(gestures, conditions, random_conditions, seed)
    jobs = plan_jobs(
        selected,
        chosen,
        instances=instances,
        seed=seed,
        num_classes=len(all_gestures),
        robot_colour=robot_colour,
    )
    config = resolved_config(
        selected,
        chosen,
        seed=seed,
        instances=instances,
        random_conditions=random_conditions,
        size=size,
        fps=fps,
        layers=layers,
        max_duration_s=max_duration_s,
        robot_colour=robot_colour,
    )
    description = dataset_description(all_gestures, jobs, chosen, config)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DatasetError(f"--out {out_dir}: cannot create the folder ({exc})") from None

    with files.OutputLock(out_dir):
        # 3. Claim OUT, then skip what an earlier run finished.
        _prepare_out_dir(out_dir, description, overwrite)
        done = _finished_records(out_dir, jobs, bool(layers))
        todo = [j for j in jobs if j.clip_id not in done]
        workers = max(1, min(workers, len(todo))) if todo else workers
        report = GenerationReport(
            out_dir=out_dir,
            planned=len(jobs),
            already_done=len(done),
            workers=workers,
            stage_s=dict.fromkeys(("setup", *STAGES), 0.0),
        )
        # 4. Render in worker processes, recording each clip as it lands.
        try:
            _run(
                out_dir,
                todo,
                report,
                all_gestures,
                {c.id: c for c in chosen},
                seed,
                ClipSettings(str(out_dir), size[0], size[1], fps, layers, max_duration_s),
                workers,
                progress,
            )
        finally:
            # 5. Sorted metadata and annotation lists, whatever happened; SHA256SUMS if complete.
            _finalize(out_dir, jobs, bool(layers))
    return report


def _run(out_dir, todo, report, all_gestures, conditions, seed, settings, workers, progress):
    from tqdm import tqdm

    if not todo:
        return
    # Choose the GL back end here, in a probe subprocess (this process makes no GL context):
    # the workers inherit MUJOCO_GL instead of probing each, and no GL fails before any spawn.
    from aqua_sim.render import gl

    if gl.ensure_backend() is None:
        raise DatasetError(gl.gl_unavailable_message(None))
    by_id = {j.clip_id: j for j in todo}
    tasks = [
        Task(
            j.clip_id,
            j.condition_id,
            (j, all_gestures[j.gesture_id], conditions[j.condition_id], seed),
        )
        for j in todo
    ]
    # llvmpipe spreads one context over several cores; with a worker per core that oversubscribes.
    env = {"LP_NUM_THREADS": "1"} if workers > 1 and "LP_NUM_THREADS" not in os.environ else {}
    bar = tqdm(
        total=report.planned,
        initial=report.already_done,
        unit="clip",
        desc="clips",
        disable=not progress,
        file=sys.stderr,
        dynamic_ncols=True,
        smoothing=0.05,
    )
    start = time.perf_counter()
    results = run_tasks(
        tasks,
        handler_factory=functools.partial(ClipHandler, settings),
        workers=workers,
        env=env,
        should_stop=lambda: report.made == 0 and len(report.failures) >= _GIVE_UP_AFTER_FAILURES,
    )
    try:
        for result in results:
            job = by_id[result.key]
            if result.ok:
                if result.retried_after:
                    bar.write(
                        f"made {job.clip_id} on a second try: {result.retried_after} on the first",
                        file=sys.stderr,
                    )
                fmt.append_record(out_dir / job.split / fmt.METADATA, result.value["record"])
                report.made += 1
                report.frames += result.value["frames"]
                for stage, seconds in result.value["timings_s"].items():
                    report.stage_s[stage] = report.stage_s.get(stage, 0.0) + seconds
            else:
                failure = ClipFailure(
                    job.clip_id, job.label, job.condition_id, result.error, result.detail
                )
                report.failures.append(failure)
                bar.write(failure.line(), file=sys.stderr)
            report.wall_s = time.perf_counter() - start
            bar.set_postfix_str(
                f"{report.frames / max(report.wall_s, 1e-9):.0f} frames/s", refresh=False
            )
            bar.update(1)
    finally:
        results.close()
        bar.close()
        report.wall_s = time.perf_counter() - start
    report.gave_up = (
        report.made == 0
        and len(report.failures) >= _GIVE_UP_AFTER_FAILURES
        and report.already_done + len(report.failures) < report.planned
    )
