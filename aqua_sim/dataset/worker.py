"""One clip, top to bottom: seeds, simulate, render, encode, ground truth; and the worker state.

:func:`render_clip` is the whole recipe for a clip and is what ``preview`` runs too, so a
preview is exactly the dataset's clip. It gives the clip's files as bytes (:class:`ClipFiles`);
:func:`write_clip_files` puts them into ``OUT``. The two are apart so that a worker needs no
access to ``OUT``: the local pool and the Ray engine both hand the bytes to the driver, which
writes them. :class:`ClipHandler` lives in a worker process and keeps one renderer, for the
condition it is working on (renderers are made per condition because fog and other visual
settings are read when a renderer is made; never in the parent process).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from aqua_sim.dataset import faults, files, video
from aqua_sim.dataset.faults import FAULT_ENV  # noqa: F401 - where the tests look for it
from aqua_sim.dataset.plan import DEFAULT_MIN_VISIBILITY, ClipJob, clip_generators, jsonable
from aqua_sim.io import write_bytes

# "writing" is the worker's serialization of the files plus the driver's atomic writes.
STAGES = ("simulation", "rendering", "image_formation", "encoding", "writing")


@dataclasses.dataclass(frozen=True)
class ClipFiles:
    """A finished clip's files, as the bytes that go to disk (``layers`` None without layers)."""

    video: bytes
    ground_truth: bytes
    layers: bytes | None = None


@dataclasses.dataclass(frozen=True)
class ClipOutput:
    """What rendering one clip gave: its files, and what its record and the run's timing need."""

    files: ClipFiles
    frames: int
    full_frames: int  # before max_duration_s truncation
    variation: dict
    sim_warnings: int
    timings_s: dict
    flight: dict  # sim.flight.FlightCheck.to_record(): segment-end errors, duration
    visible_frames: float  # share of frames in which the robot is visible (render.visibility)
    camera: dict  # the listener's distance (m) and how much it closed in to see the speaker


def truncate(traj, max_frames: int):
    """The first ``max_frames`` frames of a trajectory (a cut gesture; for quick test clips)."""
    if traj.num_frames <= max_frames:
        return traj
    arrays = {
        f.name: getattr(traj, f.name)[:max_frames]
        for f in dataclasses.fields(traj)
        if isinstance(getattr(traj, f.name), np.ndarray)
    }
    t_last = float(traj.t_s[max_frames - 1])
    segments = tuple(s for s in traj.segments if s.t_end_s <= t_last + 1e-9)
    return dataclasses.replace(traj, **arrays, segments=segments)


def make_renderer(condition, *, width: int, height: int, layers: Sequence[str], seed: int):
    """The condition's renderer; its scene (objects, textures) comes from the scene seed only."""
    from aqua_sim.render.renderer import ClipRenderer  # imports MuJoCo with the GL back end chosen

    scene_rng = np.random.default_rng(np.random.SeedSequence(seed))
    return ClipRenderer(
        condition, width=width, height=height, scene_rng=scene_rng, layers=frozenset(layers)
    )


def render_clip(
    job: ClipJob,
    gesture,
    condition,
    renderer,
    *,
    fps: float,
    layers: bool = False,
    max_duration_s: float | None = None,
    allow_infeasible: bool = False,
    min_visibility: float = DEFAULT_MIN_VISIBILITY,
) -> ClipOutput:
    """Simulate, render and encode one clip; its files come back as bytes (nothing is written).

    ``layers``: also give the depth and mask layers (the renderer must make them). A gesture
    that was not flown as written (``sim.flight``) raises ``GestureNotFlown`` before anything
    is rendered, unless ``allow_infeasible``: the clip would carry a label it lacks. The
    listener closes in until the robot is visible in ``min_visibility`` of the frames; a clip
    that still falls short raises ``RobotNotVisible`` (0: no rule).
    """
    from aqua_sim.conditions import ROBOT_COLOURS
    from aqua_sim.render.visibility import RobotNotVisible
    from aqua_sim.sim.flight import GestureNotFlown, check_flight
    from aqua_sim.sim.simulate import simulate_gesture

    timings = dict.fromkeys(STAGES, 0.0)
    # 1. Randomness: two streams from the clip's seed alone. The shell's colour is set for every
    # clip, since a renderer serves all the clips of its condition.
    sim_rng, render_rng = clip_generators(job.seed)
    renderer.set_robot_colour(
        ROBOT_COLOURS[job.robot_colour] if job.robot_colour else condition.robot.rgb
    )

    # 2. Simulate the gesture in this condition's water.
    t0 = time.perf_counter()
    traj = simulate_gesture(
        gesture,
        rng=sim_rng,
        water=condition.water,
        fps=fps,
        vary=True,
        start_pos_m=condition.start_pos_m,
    )
    full_frames = traj.num_frames
    flight = check_flight(gesture, traj)
    if not flight.ok and not allow_infeasible:
        raise GestureNotFlown(f"not labelled, not flown as written: {flight.message()}")
    if max_duration_s is not None:
        traj = truncate(traj, max(1, math.floor(max_duration_s * fps + 1e-9)))
    timings["simulation"] = time.perf_counter() - t0

    # 3. Render every frame and encode it; keep camera, box and the extra layers.
    camera_pos, camera_quat, boxes, depth, mask = [], [], [], [], []
    contrast, share, visible = [], [], []
    before = dict(getattr(renderer, "stage_seconds", {}))
    t_render = time.perf_counter()
    with video.VideoEncoder(width=renderer.width, height=renderer.height, fps=fps) as writer:
        for frame in renderer.render_clip(traj, rng=render_rng, min_visibility=min_visibility):
            t_enc = time.perf_counter()
            writer.write(frame.rgb)
            timings["encoding"] += time.perf_counter() - t_enc
            if writer.num_frames == 2:
                faults.inject(job.clip_id)
            camera_pos.append(frame.camera_pos_m)
            camera_quat.append(frame.camera_quat)
            boxes.append(np.full(4, np.nan) if frame.bbox_xyxy is None else frame.bbox_xyxy)
            contrast.append(frame.visibility.contrast_levels)
            share.append(frame.visibility.visible_share)
            visible.append(frame.visibility.visible)
            if layers:
                depth.append(frame.depth_m)
                mask.append(frame.mask)
        if writer.num_frames != traj.num_frames:
            raise RuntimeError(
                f"renderer gave {writer.num_frames} frames for a trajectory of {traj.num_frames}"
            )
        path = renderer.last_path
        if np.mean(visible) < min_visibility:
            raise RobotNotVisible(
                f"not labelled, the robot is visible in {np.mean(visible):.0%} of the frames "
                f"(--min-visibility {min_visibility:g}) with the listener at "
                f"{path.distance_m:.2f} m (closed in to {path.distance_scale:.2f} of the drawn "
                "distance)",
                float(np.mean(visible)),
            )
        t_enc = time.perf_counter()
        video_bytes = writer.close()
        timings["encoding"] += time.perf_counter() - t_enc

    # 4. Ground truth and layers, as the bytes of their files.
    t_write = time.perf_counter()
    truth = {key: np.asarray(value) for key, value in traj.ground_truth().items()}
    truth.update(
        camera_pos=np.asarray(camera_pos, float),
        camera_quat=np.asarray(camera_quat, float),
        bbox_xyxy=np.asarray(boxes, float),
        robot_contrast_levels=np.asarray(contrast, np.float32),
        robot_visible_share=np.asarray(share, np.float32),
        robot_visible=np.asarray(visible, bool),
    )
    truth_bytes = files.npz_bytes(truth)
    layers_bytes = None
    if layers:
        layers_bytes = files.npz_bytes(
            files.encode_layers(
                depth if depth and depth[0] is not None else None,
                mask if mask and mask[0] is not None else None,
            )
        )
    timings["writing"] += time.perf_counter() - t_write
    # The renderer's generator does GL and the underwater image formation; it times the latter.
    in_renderer = t_write - t_render - timings["encoding"]
    after = getattr(renderer, "stage_seconds", {})
    timings["image_formation"] = after.get("optics", 0.0) - before.get("optics", 0.0)
    timings["rendering"] = in_renderer - timings["image_formation"]
    return ClipOutput(
        files=ClipFiles(video_bytes, truth_bytes, layers_bytes),
        frames=writer.num_frames,
        full_frames=full_frames,
        variation=jsonable(traj.info.get("variation", {})),
        sim_warnings=int(traj.info.get("warnings", 0)),
        timings_s=timings,
        flight=flight.to_record(),
        visible_frames=float(np.mean(visible)),
        camera={
            "distance_m": round(path.distance_m, 4),
            "distance_scale": round(path.distance_scale, 4),
        },
    )


@dataclasses.dataclass(frozen=True)
class ClipSettings:
    """What every clip of a run shares; sent once to each worker (which needs no access to OUT)."""

    width: int
    height: int
    fps: float
    layers: tuple[str, ...]
    max_duration_s: float | None
    allow_infeasible: bool = False
    min_visibility: float = DEFAULT_MIN_VISIBILITY


def paths_for(out_dir: Path, job: ClipJob, layers: bool) -> tuple[Path, Path, Path | None]:
    """Video, ground truth and (with layers) layers file of a clip."""
    return (
        out_dir / job.split / job.file_name,
        out_dir / "ground_truth" / f"{job.clip_id}.npz",
        out_dir / "layers" / f"{job.clip_id}.npz" if layers else None,
    )


def write_clip_files(out_dir: Path, job: ClipJob, clip_files: ClipFiles) -> None:
    """Write a clip's files into ``OUT``, each atomically, the video last; the clip counts as
    finished only once its record is appended after this (so a kill here loses only this clip).
    """
    video_path, truth_path, layers_path = paths_for(out_dir, job, clip_files.layers is not None)
    write_bytes(truth_path, clip_files.ground_truth)
    if layers_path is not None:
        write_bytes(layers_path, clip_files.layers)
    write_bytes(video_path, clip_files.video)


def clip_record(
    job: ClipJob, condition, output: ClipOutput, settings: ClipSettings, master_seed: int
) -> dict:
    """The clip's ``metadata.jsonl`` line (paths relative to the split folder)."""
    record = {
        "file_name": job.file_name,
        "clip_id": job.clip_id,
        "label": job.label,
        "label_id": job.label_id,
        "message": job.gesture_id,
        "condition": job.condition_id,
        "family": condition.family,
        "split": job.split,
        "instance": job.instance,
        "seed": job.seed,
        "scene_seed": job.scene_seed,
        "master_seed": master_seed,
        "variation": output.variation,
        "fps": settings.fps,
        "frames": output.frames,
        "duration_s": round(output.frames / settings.fps, 6),
        "width": settings.width,
        "height": settings.height,
        "truncated": output.frames < output.full_frames,
        "ground_truth": f"../ground_truth/{job.clip_id}.npz",
        "sim_warnings": output.sim_warnings,
        "flight": output.flight,
        "visible_frames": round(output.visible_frames, 4),
        "camera_distance_m": output.camera["distance_m"],
        "camera_distance_scale": output.camera["distance_scale"],
    }
    if settings.layers:
        record["layers"] = f"../layers/{job.clip_id}.npz"
    if job.robot_colour is not None:
        record["robot_colour"] = job.robot_colour
    return record


class ClipHandler:
    """Lives in a worker: keeps one renderer, for the condition it is working on, and turns a
    clip's payload into its record and files (the driver writes them)."""

    def __init__(self, settings: ClipSettings):
        self.settings = settings
        self.renderer = None
        self.renderer_condition: str | None = None

    def __call__(self, payload) -> dict:
        job, gesture, condition, master_seed = payload
        s = self.settings
        t0 = time.perf_counter()
        if self.renderer_condition != condition.id:
            self.close()
            self.renderer = make_renderer(
                condition, width=s.width, height=s.height, layers=s.layers, seed=job.scene_seed
            )
            self.renderer_condition = condition.id
        setup_s = time.perf_counter() - t0
        output = render_clip(
            job,
            gesture,
            condition,
            self.renderer,
            fps=s.fps,
            layers=bool(s.layers),
            max_duration_s=s.max_duration_s,
            allow_infeasible=s.allow_infeasible,
            min_visibility=s.min_visibility,
        )
        timings = dict(output.timings_s, setup=setup_s)
        return {
            "record": clip_record(job, condition, output, s, master_seed),
            "files": output.files,
            "frames": output.frames,
            "timings_s": timings,
        }

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
        self.renderer, self.renderer_condition = None, None
