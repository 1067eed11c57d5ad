"""The gesture dataset on disk: render every planned clip in parallel, crash-safe and resumable.

A run has four steps: check the arguments, plan every clip, render the ones ``OUT`` lacks, and
finalize the listings. A clip is finished when its line is in ``<split>/metadata.jsonl``; that
line is written only after the clip's video and ground truth are complete on disk (each written
under a temporary name and renamed), so a rerun skips finished clips and redoes the rest, and
killing a run at any moment loses at most the clips in flight. At the end the metadata and
annotation lists are rewritten sorted by clip id, so their bytes do not depend on the order in
which clips finished: an interrupted and resumed run gives byte for byte the dataset of an
uninterrupted one.

Workers (local processes, :mod:`aqua_sim.dataset.pool`, or Ray actors,
:mod:`aqua_sim.dataset.ray_engine`) render a clip to bytes; this process writes them, so the
two engines make the same files. The plan and seeds are in :mod:`aqua_sim.dataset.plan`, one
clip's recipe in :mod:`aqua_sim.dataset.worker`, what ``OUT`` holds in
:mod:`aqua_sim.dataset.outdir`.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from aqua_sim.dataset import files, outdir, video
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.format import DatasetError
from aqua_sim.dataset.plan import (
    DEFAULT_FPS,
    DEFAULT_MIN_VISIBILITY,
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
from aqua_sim.dataset.pool import Task, TaskResult, run_tasks
from aqua_sim.dataset.report import ClipFailure, GenerationReport
from aqua_sim.dataset.worker import STAGES, ClipHandler, ClipSettings, write_clip_files

__all__ = ["ENGINES", "ClipFailure", "GenerationReport", "default_workers", "generate_dataset"]

ENGINES = ("local", "ray")
RAY_INSTALL = "pip install 'aqua_sim[ray]'"
# Stop scheduling when this many clips failed and none succeeded: the fault is systematic.
_GIVE_UP_AFTER_FAILURES = 5


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@dataclasses.dataclass(frozen=True)
class _Request:
    """The arguments of a run, checked."""

    gestures: Sequence[str] | None
    conditions: Sequence[str] | None
    random_conditions: int
    instances: int
    seed: int
    workers: int | None  # None: one per core (local) or per CPU of the cluster (Ray)
    size: tuple[int, int]
    fps: float
    layers: tuple[str, ...]
    max_duration_s: float | None
    robot_colour: str
    engine: str
    ray_address: str | None
    allow_infeasible: bool
    min_visibility: float


@dataclasses.dataclass(frozen=True)
class _Plan:
    """Every clip of the run and what they are made from; decided before OUT is touched."""

    all_gestures: dict  # the class list: every message file, by id
    conditions: dict  # the chosen conditions, by id
    jobs: list[ClipJob]
    description: dict  # dataset.json
    settings: ClipSettings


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
    engine: str = "local",
    ray_address: str | None = None,
    allow_infeasible: bool = False,
    min_visibility: float = DEFAULT_MIN_VISIBILITY,
    progress: bool = True,
) -> GenerationReport:
    """Render the dataset into ``out_dir``, resuming (or extending) what an earlier run made.

    ``gestures`` and ``conditions`` are ids (file stems; None: all). ``max_duration_s`` cuts
    every clip to its first seconds: the gesture is truncated, not sped up (for quick tests).
    ``robot_colour`` is ``"condition"`` (each condition's own) or ``"per-clip"`` (drawn per clip).
    ``engine`` is ``"local"`` (worker processes here) or ``"ray"`` (actors on a Ray cluster at
    ``ray_address``: ``"auto"``, ``"HOST:PORT"``, or None for ``RAY_ADDRESS`` or else a Ray
    started here); the dataset is the same. A clip whose gesture was not flown as written
    (``sim.flight``) is a failed clip, unless ``allow_infeasible`` (for experiments: it is then
    labelled, and its record's ``flight`` says how far off it was). The listener closes in
    until the robot is visible in ``min_visibility`` of each clip's frames; a clip still short
    of it is a failed clip (0 turns the rule off). Raises
    :class:`DatasetError` for bad arguments or a refused ``out_dir``; clip failures do not
    raise, they are in the report. Local workers are started with ``spawn``, which re-imports
    the calling script: call this under ``if __name__ == "__main__":`` in a script.
    """
    request = _check_arguments(
        gestures=gestures,
        conditions=conditions,
        random_conditions=random_conditions,
        instances=instances,
        seed=seed,
        workers=workers,
        size=size,
        fps=fps,
        layers=layers,
        max_duration_s=max_duration_s,
        robot_colour=robot_colour,
        engine=engine,
        ray_address=ray_address,
        allow_infeasible=allow_infeasible,
        min_visibility=min_visibility,
    )
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise DatasetError(f"--out {out_dir} exists and is not a folder")
    plan = _plan(request)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DatasetError(f"--out {out_dir}: cannot create the folder ({exc})") from None
    layered = bool(request.layers)
    with files.OutputLock(out_dir):
        outdir.claim(out_dir, plan.description, overwrite)
        done = outdir.finished_records(out_dir, plan.jobs, layered)
        refused = outdir.refused_records(out_dir, plan.jobs)
        todo = [j for j in plan.jobs if j.clip_id not in done and j.clip_id not in refused]
        report = GenerationReport(
            out_dir=out_dir,
            planned=len(plan.jobs),
            already_done=len(done),
            already_refused=len(refused),
            stage_s=dict.fromkeys(("setup", *STAGES), 0.0),
            engine=request.engine,
        )
        try:
            if todo:
                _run(out_dir, plan, todo, request, report, progress)
        finally:
            # Sorted metadata and annotation lists, whatever happened; SHA256SUMS if complete.
            outdir.finalize(out_dir, plan.jobs, layered)
    return report


def _check_arguments(**kw) -> _Request:
    """Every argument checked before anything is touched; DatasetError names the bad one."""
    try:
        fps = float(video.frame_rate(float(kw["fps"])))
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"fps: {exc}") from None
    max_duration_s = kw["max_duration_s"]
    if max_duration_s is not None and not (math.isfinite(max_duration_s) and max_duration_s > 0):
        raise DatasetError(f"max_duration_s={max_duration_s} must be a positive number of seconds")
    min_visibility = kw["min_visibility"]
    ok = isinstance(min_visibility, (int, float)) and not isinstance(min_visibility, bool)
    if not (ok and 0.0 <= min_visibility <= 1.0):
        raise DatasetError(f"min_visibility={min_visibility!r} must be a share from 0 to 1")
    min_visibility = float(min_visibility)
    engine = kw["engine"]
    if engine not in ENGINES:
        raise DatasetError(f"engine {engine!r}: valid choices are {', '.join(ENGINES)}")
    if engine == "ray" and importlib.util.find_spec("ray") is None:
        raise DatasetError(f"--engine ray needs Ray, which is not installed: {RAY_INSTALL}")
    if engine != "ray" and kw["ray_address"] is not None:
        raise DatasetError("--ray-address is for --engine ray")
    workers = kw["workers"]
    return _Request(
        gestures=kw["gestures"],
        conditions=kw["conditions"],
        random_conditions=check_int(
            "random_conditions", kw["random_conditions"], 0, MAX_RANDOM_CONDITIONS
        ),
        instances=check_int("instances", kw["instances"], 1, MAX_INSTANCES),
        seed=check_int("seed", kw["seed"], 0, 2**63 - 1),
        workers=None if workers is None else check_int("workers", workers, 1, 512),
        size=check_size(kw["size"]),
        fps=fps,
        layers=check_layers(kw["layers"]),
        max_duration_s=max_duration_s,
        robot_colour=check_robot_colour(kw["robot_colour"]),
        engine=engine,
        ray_address=kw["ray_address"],
        allow_infeasible=bool(kw["allow_infeasible"]),
        min_visibility=min_visibility,
    )


def _plan(r: _Request) -> _Plan:
    """Every clip, its seeds, and the config that decides the dataset's bytes."""
    all_gestures, selected, chosen = resolve_inputs(
        r.gestures, r.conditions, r.random_conditions, r.seed, r.allow_infeasible
    )
    jobs = plan_jobs(
        selected,
        chosen,
        instances=r.instances,
        seed=r.seed,
        num_classes=len(all_gestures),
        robot_colour=r.robot_colour,
    )
    config = resolved_config(
        selected,
        chosen,
        seed=r.seed,
        instances=r.instances,
        random_conditions=r.random_conditions,
        size=r.size,
        fps=r.fps,
        layers=r.layers,
        max_duration_s=r.max_duration_s,
        robot_colour=r.robot_colour,
        allow_infeasible=r.allow_infeasible,
        min_visibility=r.min_visibility,
    )
    settings = ClipSettings(
        r.size[0], r.size[1], r.fps, r.layers, r.max_duration_s, r.allow_infeasible,
        r.min_visibility,
    )  # fmt: skip
    return _Plan(
        all_gestures=all_gestures,
        conditions={c.id: c for c in chosen},
        jobs=jobs,
        description=dataset_description(all_gestures, jobs, chosen, config),
        settings=settings,
    )


def _tasks(plan: _Plan, todo: list[ClipJob]) -> list[Task]:
    """One task per clip, grouped by condition (a worker keeps one renderer per condition)."""
    seed = plan.description["master_seed"]
    return [
        Task(
            j.clip_id,
            j.condition_id,
            (j, plan.all_gestures[j.gesture_id], plan.conditions[j.condition_id], seed),
        )
        for j in todo
    ]


def _start_local(plan, todo, request, report, should_stop) -> Iterator[TaskResult]:
    # Choose the GL back end here, in a probe subprocess (this process makes no GL context):
    # the workers inherit MUJOCO_GL instead of probing each, and no GL fails before any spawn.
    from aqua_sim.render import gl

    if gl.ensure_backend() is None:
        raise DatasetError(gl.gl_unavailable_message(None))
    workers = max(1, min(request.workers or default_workers(), len(todo)))
    report.workers = workers
    # llvmpipe spreads one context over several cores; with a worker per core that oversubscribes.
    env = {"LP_NUM_THREADS": "1"} if workers > 1 and "LP_NUM_THREADS" not in os.environ else {}
    return run_tasks(
        _tasks(plan, todo),
        handler_factory=functools.partial(ClipHandler, plan.settings),
        workers=workers,
        env=env,
        should_stop=should_stop,
    )


def _start_ray(plan, todo, request, report, should_stop) -> Iterator[TaskResult]:
    from aqua_sim.dataset import ray_engine

    def on_start(workers: int) -> None:
        report.workers = workers

    return ray_engine.run_tasks(
        _tasks(plan, todo),
        address=request.ray_address,
        handler_factory=functools.partial(ClipHandler, plan.settings),
        workers=request.workers,
        expected_versions=plan.description["config"]["generator"],
        should_stop=should_stop,
        on_start=on_start,
    )


def _run(out_dir: Path, plan: _Plan, todo, request: _Request, report, progress: bool) -> None:
    """Render ``todo`` on the chosen engine; write and record each clip as it lands."""
    from tqdm import tqdm

    def should_stop() -> bool:
        tried = len(report.failures) + len(report.refused)
        return report.made == 0 and tried >= _GIVE_UP_AFTER_FAILURES

    start_engine = _start_ray if request.engine == "ray" else _start_local
    results = start_engine(plan, todo, request, report, should_stop)
    by_id = {j.clip_id: j for j in todo}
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
    try:
        for result in results:
            _record(out_dir, by_id[result.key], result, report, bar)
            report.wall_s = time.perf_counter() - start
            bar.set_postfix_str(
                f"{report.frames / max(report.wall_s, 1e-9):.0f} frames/s", refresh=False
            )
            bar.update(1)
    finally:
        results.close()
        bar.close()
        report.wall_s = time.perf_counter() - start
    tried = (
        report.already_done + report.already_refused + len(report.failures) + len(report.refused)
    )
    report.gave_up = should_stop() and tried < report.planned


def _record(out_dir: Path, job: ClipJob, result: TaskResult, report, bar) -> None:
    """A landed clip: its files written, then its record appended (which makes it finished);
    or its refusal recorded in ``refused.jsonl`` (which settles it too); or its fault noted."""
    if not result.ok:
        failure = ClipFailure(job.clip_id, job.label, job.condition_id, result.error, result.detail)
        if failure.refused:
            fmt.append_record(out_dir / fmt.REFUSED, outdir.refusal_record(job, result.error))
            report.refused.append(failure)
        else:
            report.failures.append(failure)
        bar.write(failure.line(), file=sys.stderr)
        return
    if result.retried_after:
        bar.write(
            f"made {job.clip_id} on a second try: {result.retried_after} on the first",
            file=sys.stderr,
        )
    t0 = time.perf_counter()
    write_clip_files(out_dir, job, result.value["files"])
    fmt.append_record(out_dir / job.split / fmt.METADATA, result.value["record"])
    report.made += 1
    report.frames += result.value["frames"]
    for stage, seconds in result.value["timings_s"].items():
        report.stage_s[stage] = report.stage_s.get(stage, 0.0) + seconds
    report.stage_s["writing"] += time.perf_counter() - t0
