"""A conversation of two robots: who gestures which message when, and both robots flown through it.

Turn-taking (docs/dataset.md, "Conversations"):

1. The speaker opens with START_COMMUNICATION (when it is among the messages drawn from) and
   the listener answers YES ("I am listening").
2. The speaker then performs its messages, 2-6 in all with the opening, drawn at random from
   the other messages; a message may come twice, never twice in a row. A message that swims
   the robot up or down (``TRAVELLING``: ASCEND, DESCEND, EMERGENCY_SURFACING) is only ever
   the last one, as it ends the conversation where the robot was.
3. The listener answers the speaker's last message with YES ("understood").

Between turns both robots hover: after each message the gesturing robot first turns back to
level at its starting heading (the messages end pitched up, rolled or turned about; a listener
reads the next message from a level robot), then both hold still for a random pause. While one
robot gestures the other hovers. Each message instance is varied as a single-message clip is
(tempo, amplitude; ``gestures.Variation``).

Each robot's timeline is one segment sequence (messages, recoveries, hovers) flown by
``simulate_gesture`` as one continuous flight, so attitude and motion carry over from message
to message. Ground truth is the scheduled span of every message, in seconds and in frames.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aqua_sim.sim import gestures as gestures_mod
from aqua_sim.sim.gestures import Gesture, Segment, Variation
from aqua_sim.sim.simulate import simulate_gesture
from aqua_sim.sim.trajectory import Trajectory

ROBOTS = ("speaker", "listener")
OPENING, ANSWER = "start_communication", "yes"
# Messages that climb or dive a metre or more; only the speaker's last message may be one.
TRAVELLING = frozenset({"ascend", "descend", "emergency_surfacing"})
MESSAGES_RANGE = (2, 6)  # speaker messages per conversation, opening included
PAUSE_S = (0.8, 2.0)  # hover between turns
LEAD_IN_S = (0.5, 1.0)  # hover before the first message
TAIL_S = 1.0  # hover after the last
LEVEL_RATE_RAD_S = math.radians(90.0)  # how fast a robot turns back to level
MIN_LEVEL_S = 0.8
NONE_ID = -1  # label id of "no message" in the per-frame arrays
GESTURING = {"none": 0, "speaker": 1, "listener": 2}  # per-frame code of who gestures


@dataclasses.dataclass(frozen=True)
class Turn:
    """One message of the conversation: who, what, and its scheduled span."""

    robot: str
    gesture_id: str
    label: str
    label_id: int  # 0-based class index
    start_s: float
    end_s: float

    def frames(self, fps: float) -> tuple[int, int]:
        """First and last frame (inclusive) whose time lies in the message."""
        first = math.ceil(self.start_s * fps - 1e-9)
        last = math.ceil(self.end_s * fps - 1e-9) - 1
        return first, max(first, last)


@dataclasses.dataclass(frozen=True)
class Conversation:
    """Both robots' flights and the turns, sampled at the video frame rate."""

    speaker: Trajectory
    listener: Trajectory
    turns: tuple[Turn, ...]
    fps: float

    @property
    def num_frames(self) -> int:
        return self.speaker.num_frames

    def frame_labels(self) -> dict[str, np.ndarray]:
        """Per-frame ground truth: each robot's message label id (``NONE_ID`` when none) and who
        gestures (``GESTURING``)."""
        n = self.num_frames
        out = {f"{robot}_label_id": np.full(n, NONE_ID, np.int16) for robot in ROBOTS}
        out["gesturing"] = np.zeros(n, np.uint8)
        for turn in self.turns:
            first, last = turn.frames(self.fps)
            out[f"{turn.robot}_label_id"][first : last + 1] = turn.label_id
            out["gesturing"][first : last + 1] = GESTURING[turn.robot]
        return out


def plan_turns(available: dict[str, Gesture], messages: int, rng) -> list[tuple[str, str]]:
    """(robot, gesture id) in order, by the turn-taking rules of the module docstring."""
    lo, hi = MESSAGES_RANGE
    if not lo <= messages <= hi:
        raise ValueError(f"a conversation has {lo}-{hi} speaker messages, got {messages}")
    body = [g for g in available if g != OPENING]
    if not body:
        raise ValueError("a conversation needs at least one message besides START_COMMUNICATION")
    turns: list[tuple[str, str]] = []
    count = messages
    if OPENING in available:
        turns.append(("speaker", OPENING))
        if ANSWER in available:
            turns.append(("listener", ANSWER))
        count -= 1
    last = None
    for k in range(count):
        allowed = body if k == count - 1 else [g for g in body if g not in TRAVELLING] or body
        choices = [g for g in allowed if g != last] or allowed
        last = choices[int(rng.integers(len(choices)))]
        turns.append(("speaker", last))
    if ANSWER in available:
        turns.append(("listener", ANSWER))
    return turns


def _hover(duration_s: float) -> Segment:
    return Segment(
        duration_s=duration_s,
        rotation_rad=(0.0, 0.0, 0.0),
        surge=0.0,
        heave=0.0,
        ramp=gestures_mod.MOVE_RAMP,
        note="hover",
    )


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi


def _back_to_level(target_rad: np.ndarray) -> Segment | None:
    """The segment that turns a target attitude (roll, pitch, yaw increments summed) back to
    level at the starting heading the shortest way; None when it is there already."""
    increments = tuple(-_wrap(float(a)) for a in target_rad)
    angle = max(abs(a) for a in increments)
    if angle < 1e-6:
        return None
    duration = max(MIN_LEVEL_S, angle / LEVEL_RATE_RAD_S)
    return Segment(
        duration_s=duration,
        rotation_rad=increments,
        surge=0.0,
        heave=0.0,
        ramp=gestures_mod.MOVE_RAMP,
        note="back to level",
    )


def schedule(order: list[tuple[str, str]], available: dict[str, Gesture], rng, *, fps: float):
    """Each robot's segment list over the same timeline, and the turns with their spans."""
    timeline = {robot: [_hover(float(rng.uniform(*LEAD_IN_S)))] for robot in ROBOTS}
    t = timeline["speaker"][0].duration_s
    target = {robot: np.zeros(3) for robot in ROBOTS}
    turns = []
    for robot, gesture_id in order:
        gesture = available[gesture_id]
        segments = gestures_mod.vary(gesture.segments(), Variation.draw(rng))
        duration = float(sum(s.duration_s for s in segments))
        turns.append(Turn(robot, gesture_id, gesture.label, gesture.index - 1, t, t + duration))
        for s in segments:
            target[robot] += np.asarray(s.rotation_rad)
        recovery = _back_to_level(target[robot])
        if recovery is not None:
            segments = (*segments, recovery)
            target[robot] += np.asarray(recovery.rotation_rad)
        pause = float(rng.uniform(*PAUSE_S))
        timeline[robot] += [*segments, _hover(pause)]
        span = sum(s.duration_s for s in segments) + pause
        other = "listener" if robot == "speaker" else "speaker"
        timeline[other].append(_hover(span))
        t += span
    # A final hover of about TAIL_S that makes both timelines last the same whole number of
    # frames and a quarter (so that rounding to frames cannot tell the two apart).
    frames = math.ceil((t + TAIL_S) * fps)
    for robot in ROBOTS:
        spent = sum(s.duration_s for s in timeline[robot])
        timeline[robot].append(_hover((frames + 0.25) / fps - spent))
    return timeline, tuple(turns)


def _as_gesture(segments, robot: str) -> Gesture:
    return Gesture(
        id=f"conversation_{robot}",
        name=f"conversation ({robot})",
        index=1,
        type="CC",
        description="a conversation's timeline",
        items=tuple(segments),
    )


def simulate_conversation(
    available: dict[str, Gesture],
    *,
    messages: int,
    rng: np.random.Generator,
    water=None,
    fps: float = 30.0,
    start_pos_m=(0.0, 0.0, -2.0),
) -> Conversation:
    """Plan a conversation from ``available`` (gesture id -> Gesture) and fly both robots.

    Everything random (the order, pauses, each message's variation, the start noise) comes
    from ``rng``, so one seed gives one conversation. The listener is flown at the same start
    position in its own simulation (the renderer places it near the camera).
    """
    order = plan_turns(available, messages, rng)
    timeline, turns = schedule(order, available, rng, fps=fps)
    flights = {}
    for robot in ROBOTS:
        noise = dataclasses.replace(Variation.draw(rng), time_scale=1.0, amplitude=1.0)
        flights[robot] = simulate_gesture(
            _as_gesture(timeline[robot], robot),
            water=water,
            fps=fps,
            vary=False,
            variation=noise,
            start_pos_m=start_pos_m,
        )
    speaker, listener = flights["speaker"], flights["listener"]
    assert speaker.num_frames == listener.num_frames, "both timelines span the same time"
    return Conversation(speaker, listener, turns, float(fps))
