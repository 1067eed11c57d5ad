"""Conversation clips: the plan, one clip's recipe and the worker state (``generate
--conversations N``; the run and the checks are in :mod:`aqua_sim.dataset.conversations_run`).

A conversation clip shows the speaker performing 2-6 messages and the listener, in front of the
camera, answering (turn-taking in :mod:`aqua_sim.sim.conversation`). Each is identified by its
condition and number (``TALK__pool_training_tank__03``); its seed derives from the master seed
and that identity, as a single-message clip's does. Viewpoints cycle through the paper's three
by clip number: head-on, 90 deg in yaw (side) and 90 deg in pitch (from above).

Layout (beside the single-message layout of :mod:`aqua_sim.dataset.format`)::

    {train,test}/conversations/<clip>.mp4   the clips
    {train,test}/metadata.jsonl             one record per clip, with "segments"
    annotations/{train,test}_segments.json  ActivityNet-style: database/<clip>/annotations
    ground_truth/<clip>.npz                 per frame: both robots, who gestures, which message
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from aqua_sim.dataset import files, video
from aqua_sim.dataset.plan import clip_generators, derive_seed, jsonable, scene_seed

KIND = "conversations"
FOLDER = "conversations"
CLIP_PREFIX = "TALK"
VIEWPOINTS = ("head_on", "side", "top")  # the paper's: head-on, 90 deg yaw, 90 deg pitch
MAX_CONVERSATIONS = 1000
SEGMENTS_SUFFIX = "_segments.json"


@dataclasses.dataclass(frozen=True)
class ConversationJob:
    clip_id: str
    condition_id: str
    instance: int
    split: str
    seed: int
    scene_seed: int
    viewpoint: str

    @property
    def file_name(self) -> str:
        return f"{FOLDER}/{self.clip_id}.mp4"


def plan_conversations(conditions, *, count: int, seed: int) -> list[ConversationJob]:
    """``count`` conversations per condition, in condition then number order."""
    jobs = []
    for condition in conditions:
        for k in range(count):
            jobs.append(
                ConversationJob(
                    clip_id=f"{CLIP_PREFIX}__{condition.id}__{k:02d}",
                    condition_id=condition.id,
                    instance=k,
                    split=condition.split,
                    seed=derive_seed(seed, "conversation", condition.id, str(k)),
                    scene_seed=scene_seed(seed, condition.id),
                    viewpoint=VIEWPOINTS[k % len(VIEWPOINTS)],
                )
            )
    return jobs


def listener_colour(speaker_rgb) -> tuple[float, float, float]:
    """A shell colour for the listener that differs from the speaker's: the robot colour
    farthest from it, so that a viewer (and a model) can tell the two robots apart."""
    from aqua_sim.conditions import ROBOT_COLOURS

    colours = list(ROBOT_COLOURS.values())
    far = max(colours, key=lambda c: float(np.sum((np.array(c) - np.array(speaker_rgb)) ** 2)))
    return tuple(float(v) for v in far)


def render_conversation(job, gestures, condition, renderer, *, fps, video_path, truth_path):
    """Simulate both robots, render and write one conversation clip; returns its record
    fields that the clip decides (segments, frames, timings)."""
    from aqua_sim.render.companion import LISTENER_PREFIX, listener_qpos
    from aqua_sim.sim.conversation import ROBOTS, simulate_conversation

    timings = {"simulation": 0.0, "rendering": 0.0, "writing": 0.0}
    sim_rng, render_rng = clip_generators(job.seed)
    t0 = time.perf_counter()
    messages = int(sim_rng.integers(2, 7))
    talk = simulate_conversation(
        gestures,
        messages=messages,
        rng=sim_rng,
        water=condition.water,
        fps=fps,
        start_pos_m=condition.start_pos_m,
    )
    timings["simulation"] = time.perf_counter() - t0
    speaker_rgb = condition.robot.rgb
    renderer.set_robot_colour(speaker_rgb)
    renderer.set_robot_colour(listener_colour(speaker_rgb), LISTENER_PREFIX)
    placed = {}

    def companions(path):
        placed["qpos"] = listener_qpos(path.pos_m, path.rot, talk.listener)
        return {LISTENER_PREFIX: placed["qpos"]}

    t1 = time.perf_counter()
    camera_pos, camera_quat, boxes = [], [], []
    with video.VideoWriter(video_path, width=renderer.width, height=renderer.height, fps=fps) as w:
        for frame in renderer.render_clip(talk.speaker, render_rng, companions=companions):
            w.write(frame.rgb)
            camera_pos.append(frame.camera_pos_m)
            camera_quat.append(frame.camera_quat)
            boxes.append(frame.bbox_xyxy)
        if w.num_frames != talk.num_frames:
            raise RuntimeError(f"rendered {w.num_frames} frames of {talk.num_frames}")
        timings["rendering"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        truth = {k: np.asarray(v) for k, v in talk.speaker.ground_truth().items()}
        truth.update(
            camera_pos=np.asarray(camera_pos, float),
            camera_quat=np.asarray(camera_quat, float),
            bbox_xyxy=np.asarray(boxes, float),
            listener_qpos=placed["qpos"],
            listener_flipper_angles=talk.listener.flipper_angle_rad,
            **talk.frame_labels(),
        )
        files.write_npz(truth_path, truth)
        timings["writing"] = time.perf_counter() - t2
    segments = []
    for turn in talk.turns:
        first, last = turn.frames(fps)
        segments.append(
            {
                "robot": turn.robot,
                "label": turn.label,
                "label_id": turn.label_id,
                "message": turn.gesture_id,
                "segment": [round(turn.start_s, 4), round(turn.end_s, 4)],
                "frames": [first, last],
            }
        )
    warnings = sum(int(getattr(talk, r).info.get("warnings", 0)) for r in ROBOTS)
    return {
        "frames": talk.num_frames,
        "segments": segments,
        "messages": [s["label"] for s in segments if s["robot"] == "speaker"],
        "viewpoint": renderer.last_path.viewpoint,
        "camera_distance_m": round(float(renderer.last_path.distance_m), 4),
        # Above the speaker at the start; the water column can hold "top" below 90 deg.
        "camera_elevation_deg": round(
            _elevation_deg(renderer.last_path.pos_m[0], talk.speaker.pos_m[0]), 2
        ),
        "sim_warnings": warnings,
        "timings_s": timings,
    }


def _elevation_deg(camera_m: np.ndarray, speaker_m: np.ndarray) -> float:
    offset = np.asarray(camera_m) - np.asarray(speaker_m)
    return float(np.degrees(np.arctan2(offset[2], np.linalg.norm(offset[:2]))))


@dataclasses.dataclass(frozen=True)
class ConversationSettings:
    out_dir: str
    width: int
    height: int
    fps: float


class ConversationHandler:
    """Lives in a worker: one renderer (speaker and listener) for the condition at hand."""

    def __init__(self, settings: ConversationSettings):
        self.settings = settings
        self.renderer, self.renderer_key = None, None

    def __call__(self, payload) -> dict:
        from aqua_sim.render.companion import LISTENER_PREFIX
        from aqua_sim.render.renderer import ClipRenderer

        job, gestures, condition, master_seed = payload
        s = self.settings
        # The view is the clip's: a condition whose camera offers another is given this one.
        camera = dataclasses.replace(condition.camera, viewpoints=(job.viewpoint,))
        condition = dataclasses.replace(condition, camera=camera)
        if self.renderer_key != condition.id:
            self.close()
            scene_rng = np.random.default_rng(np.random.SeedSequence(job.scene_seed))
            self.renderer = ClipRenderer(
                condition, width=s.width, height=s.height, scene_rng=scene_rng,
                extra_robots=(LISTENER_PREFIX,),
            )  # fmt: skip
            self.renderer_key = condition.id
        self.renderer.condition = condition  # this clip's viewpoint
        out = Path(s.out_dir)
        video_path = out / job.split / job.file_name
        truth_path = out / "ground_truth" / f"{job.clip_id}.npz"
        video_path.parent.mkdir(parents=True, exist_ok=True)
        truth_path.parent.mkdir(parents=True, exist_ok=True)
        made = render_conversation(
            job, gestures, condition, self.renderer, fps=s.fps, video_path=video_path,
            truth_path=truth_path,
        )  # fmt: skip
        record = {
            "file_name": job.file_name,
            "clip_id": job.clip_id,
            "kind": "conversation",
            "condition": job.condition_id,
            "family": condition.family,
            "split": job.split,
            "instance": job.instance,
            "seed": job.seed,
            "scene_seed": job.scene_seed,
            "master_seed": master_seed,
            "viewpoint": made["viewpoint"],
            "camera_distance_m": made["camera_distance_m"],
            "camera_elevation_deg": made["camera_elevation_deg"],
            "fps": s.fps,
            "frames": made["frames"],
            "duration_s": round(made["frames"] / s.fps, 6),
            "width": s.width,
            "height": s.height,
            "messages": made["messages"],
            "segments": made["segments"],
            "ground_truth": f"../ground_truth/{job.clip_id}.npz",
            "sim_warnings": made["sim_warnings"],
        }
        return {
            "record": jsonable(record),
            "frames": made["frames"],
            "timings_s": made["timings_s"],
        }

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
        self.renderer, self.renderer_key = None, None
