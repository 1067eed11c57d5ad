"""Gesture configs (``gestures/*.yaml``) and the attitude / surge / heave setpoints they ask for.

A gesture is a timed sequence of segments. Each segment turns the *target* attitude by roll,
pitch and yaw increments (degrees in the file) relative to the previous segment's target, as
increments of the Z-Y'-X'' (yaw, pitch, roll) angles of REP 103 body axes (x forward, y left,
z up: +roll lowers the right side, +pitch lowers the nose, +yaw turns the nose left). Yaw is
therefore a change of heading about the vertical and roll a bank about the body's own x axis,
so "roll 45, then turn 180 while unrolling" ends level on the opposite heading. Setpoints are
built from these angles directly (never decomposed from a quaternion), so pitch +-90 deg and
multi-turn rolls and yaws are well defined; the controller works in quaternions.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np

from aqua_sim import DATA_FOLDERS_HINT, GESTURES_DIR
from aqua_sim.config import ConfigError, Fields, load_yaml, select_by_id
from aqua_sim.sim import rotations

MESSAGE_TYPES = ("D", "I/C", "CC")  # directive, information/command, communication control
AXES = ("roll", "pitch", "yaw")
SPIN_RAMP = 0.2  # default ramp fraction of segments that turn a full circle or more
MOVE_RAMP = 0.5  # default ramp fraction of other segments (a smooth bell-shaped rate)
TEMPO_RANGE = (0.9, 1.1)  # a varied instance's durations are multiplied by a factor in here
AMPLITUDE_RANGE = (0.95, 1.05)  # and its angles that are not whole turns by one in here

_SEGMENT_KEYS = (*AXES, *(f"{a}_rate" for a in AXES), "duration", "surge", "heave", "ramp", "note")
_BLOCK_KEYS = ("repeat", "segments", "note")
_GESTURE_KEYS = (
    "name",
    "index",
    "type",
    "description",
    "paper_duration_s",
    "depth_hold",
    "segments",
)


@dataclasses.dataclass(frozen=True)
class Segment:
    """One timed motion: attitude increments plus constant surge and heave commands."""

    duration_s: float
    rotation_rad: tuple[float, float, float]  # roll, pitch, yaw increments
    surge: float  # fraction of maximum surge force, [-1, 1]
    heave: float  # fraction of maximum heave force, [-1, 1] (+ = body up)
    ramp: float  # fraction of the duration spent accelerating (and again decelerating)
    note: str = ""

    @property
    def is_spin(self) -> bool:
        return max(abs(r) for r in self.rotation_rad) >= 2.0 * math.pi - 1e-9


@dataclasses.dataclass(frozen=True)
class Block:
    """Segments flown ``repeat`` times in a row ("twice", "thrice")."""

    repeat: int
    items: tuple  # of Segment | Block
    note: str = ""


@dataclasses.dataclass(frozen=True)
class Gesture:
    """One message of the gestural language, as loaded from ``gestures/<id>.yaml``."""

    id: str
    name: str
    index: int  # 1-based class index
    type: str
    description: str
    items: tuple  # of Segment | Block
    depth_hold: bool = True
    paper_duration_s: float | None = None  # average duration measured on the real robot
    path: str = ""

    @property
    def label(self) -> str:
        """Class label in upper snake case, e.g. ``U_TURN``."""
        return "_".join(self.name.replace("-", " ").upper().split())

    def segments(self) -> tuple[Segment, ...]:
        """The flat sequence of segments, repeats unrolled."""
        return tuple(segment for segment, _ in _flatten(self.items, "segments"))

    def segment_fields(self) -> tuple[str, ...]:
        """The file's field of each flattened segment, e.g. ``segments[1].segments[0]``."""
        return tuple(where for _, where in _flatten(self.items, "segments"))

    @property
    def duration_s(self) -> float:
        return float(sum(s.duration_s for s in self.segments()))


def _flatten(items: tuple, where: str) -> list[tuple[Segment, str]]:
    out = []
    for i, item in enumerate(items):
        if isinstance(item, Block):
            for _ in range(item.repeat):
                out += _flatten(item.items, f"{where}[{i}].segments")
        else:
            out.append((item, f"{where}[{i}]"))
    return out


def _parse_segment(f: Fields) -> Segment:
    f.check_keys(_SEGMENT_KEYS, required=("duration",))
    duration = f.number("duration", positive=True, maximum=120.0)
    rotation = []
    for axis in AXES:
        if f.has(axis) and f.has(f"{axis}_rate"):
            raise f.error(f"{axis}_rate", f"give either '{axis}' (deg) or '{axis}_rate' (deg/s)")
        if f.has(f"{axis}_rate"):
            degrees = f.number(f"{axis}_rate", minimum=-1440.0, maximum=1440.0) * duration
        else:
            degrees = f.number(axis, 0.0, minimum=-1440.0, maximum=1440.0)
        rotation.append(math.radians(degrees))
    spins = max(abs(r) for r in rotation) >= 2.0 * math.pi - 1e-9
    ramp = f.number("ramp", SPIN_RAMP if spins else MOVE_RAMP, minimum=0.01, maximum=0.5)
    return Segment(
        duration_s=duration,
        rotation_rad=tuple(rotation),
        surge=f.number("surge", 0.0, minimum=-100.0, maximum=100.0) / 100.0,
        heave=f.number("heave", 0.0, minimum=-100.0, maximum=100.0) / 100.0,
        ramp=ramp,
        note=f.string("note", "") if f.has("note") else "",
    )


def _parse_items(fields: list[Fields]) -> tuple:
    items = []
    for f in fields:
        if f.has("repeat") or f.has("segments"):
            f.check_keys(_BLOCK_KEYS, required=("repeat", "segments"))
            items.append(
                Block(
                    repeat=f.integer("repeat", minimum=1),
                    items=_parse_items(f.list_of_fields("segments")),
                    note=f.string("note", "") if f.has("note") else "",
                )
            )
        else:
            items.append(_parse_segment(f))
    return tuple(items)


def load_gesture(
    path: Path | str,
    *,
    allow_infeasible: bool = False,
    rate_limits_rad_s: tuple[float, float, float] | None = None,
) -> Gesture:
    """Reads and validates one gesture file; errors name the file and the field.

    A segment whose fastest varied instance asks for a body rate above the autopilot's limit
    (``rate_limits_rad_s``; default: the shipped ``autopilot.yaml``) cannot be flown as written
    and is refused, or only warned about with ``allow_infeasible`` (for experiments).
    """
    path = Path(path)
    f = load_yaml(path)
    f.check_keys(_GESTURE_KEYS, required=("name", "index", "type", "description", "segments"))
    paper = f.number("paper_duration_s", positive=True) if f.has("paper_duration_s") else None
    gesture = Gesture(
        id=path.stem,
        name=f.string("name"),
        index=f.integer("index", minimum=1),
        type=f.choice("type", MESSAGE_TYPES),
        description=f.string("description"),
        items=_parse_items(f.list_of_fields("segments")),
        depth_hold=f.boolean("depth_hold", True),
        paper_duration_s=paper,
        path=str(path),
    )
    if rate_limits_rad_s is None:
        from aqua_sim.sim.autopilot import load_sim_config

        rate_limits_rad_s = load_sim_config().attitude.rate_limit_rad_s
    for field, message in rate_problems(gesture, rate_limits_rad_s):
        if not allow_infeasible:
            raise ConfigError(path, field, f"{message}, or pass --allow-infeasible")
        warnings.warn(f"{path}: field '{field}': {message}", stacklevel=2)
    return gesture


def load_gestures(
    directory: Path | str = GESTURES_DIR, *, allow_infeasible: bool = False
) -> dict[str, Gesture]:
    """Every ``*.yaml`` gesture in a folder, keyed by id and ordered by class index.

    Two files with the same class index or the same label are refused, naming both: the label
    names the clips and the index numbers the class, so each must be a message's own.
    """
    directory = Path(directory)
    paths = sorted(directory.glob("*.yaml"))
    if not paths:
        raise ConfigError(directory, "", f"no gesture files (*.yaml) found; {DATA_FOLDERS_HINT}")
    gestures = [load_gesture(p, allow_infeasible=allow_infeasible) for p in paths]
    gestures.sort(key=lambda g: (g.index, g.id))
    by_index: dict[int, Gesture] = {}
    by_label: dict[str, Gesture] = {}
    for g in gestures:
        for key, seen, what in ((g.index, by_index, "index"), (g.label, by_label, "label")):
            if key in seen:
                other = seen[key]
                field = "index" if what == "index" else "name"
                raise ConfigError(
                    g.path,
                    field,
                    f"{what} {key} is also that of '{other.id}' in {other.path}; every message "
                    f"needs {'an index' if what == 'index' else 'a label'} of its own",
                )
            seen[key] = g
    return {g.id: g for g in gestures}


def peak_body_rates_rad_s(segments: tuple[Segment, ...], samples: int = 33) -> np.ndarray:
    """(n, 3) largest |body rate| (roll, pitch, yaw axes) each segment's setpoint asks for."""
    schedule = Schedule(segments)
    peaks = np.zeros((len(segments), 3))
    for i, seg in enumerate(segments):
        delta = np.asarray(seg.rotation_rad)
        for tau in np.linspace(0.0, 1.0, samples):
            s, v, _ = _profile(float(tau), seg.ramp)
            roll, pitch, _ = schedule.euler_start_rad[i] + delta * s
            rates = delta * v / seg.duration_s
            body = rotations.euler_rates_to_body_rates(roll, pitch, *rates)
            peaks[i] = np.maximum(peaks[i], np.abs(body))
    return peaks


def rate_problems(
    gesture: Gesture, rate_limits_rad_s: tuple[float, float, float]
) -> list[tuple[str, str]]:
    """(field, message) for each segment whose fastest varied instance (shortest tempo, largest
    amplitude) asks for a body rate above the autopilot's limit on some axis."""
    fastest = Variation(time_scale=TEMPO_RANGE[0], amplitude=AMPLITUDE_RANGE[1])
    segments = gesture.segments()
    peaks = peak_body_rates_rad_s(vary(segments, fastest))
    ratio = peaks / np.asarray(rate_limits_rad_s)
    out, seen = [], set()
    for i, field in enumerate(gesture.segment_fields()):
        axis = int(np.argmax(ratio[i]))
        if ratio[i, axis] <= 1.0 or field in seen:
            continue
        seen.add(field)
        longer = segments[i].duration_s * ratio[i, axis]
        out.append(
            (
                field,
                f"asks for a {AXES[axis]} rate of up to {math.degrees(peaks[i, axis]):.0f} deg/s "
                f"(its fastest varied instance), above the autopilot's limit of "
                f"{math.degrees(rate_limits_rad_s[axis]):.0f} deg/s (attitude.rate_limit_rad_s "
                f"in aqua_sim/sim/autopilot.yaml): it cannot be flown as written; give it a "
                f"duration of at least {longer:.2f} s",
            )
        )
    return out


def resolve_gestures(ids: list[str] | None, available: dict[str, Gesture]) -> list[Gesture]:
    """Gestures named on a command line, in class order; unknown ids list the valid ones."""
    return select_by_id(ids, available, "message")


@dataclasses.dataclass(frozen=True)
class Variation:
    """Per-instance variation of a gesture, so that no two clips of a message are identical."""

    time_scale: float = 1.0  # multiplies every duration (tempo +-10 %)
    amplitude: float = 1.0  # multiplies angles that are not whole turns (+-5 %)
    start_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_lin_vel_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # body frame
    start_ang_vel_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # body frame

    @staticmethod
    def draw(rng: np.random.Generator) -> Variation:
        """Tempo +-10 %, amplitude +-5 %, a few degrees and cm/s of start noise."""
        return Variation(
            time_scale=float(rng.uniform(*TEMPO_RANGE)),
            amplitude=float(rng.uniform(*AMPLITUDE_RANGE)),
            start_rpy_rad=tuple(float(v) for v in rng.normal(0.0, math.radians(2.0), 3)),
            start_lin_vel_m_s=tuple(float(v) for v in rng.normal(0.0, 0.02, 3)),
            start_ang_vel_rad_s=tuple(float(v) for v in rng.normal(0.0, 0.03, 3)),
        )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _whole_turns(angle_rad: float) -> bool:
    turns = abs(angle_rad) / (2.0 * math.pi)
    return turns >= 1.0 - 1e-9 and abs(turns - round(turns)) < 1e-6


def vary(segments: tuple[Segment, ...], variation: Variation) -> tuple[Segment, ...]:
    """Applies tempo and amplitude; whole turns keep their count (they are the message)."""
    out = []
    for s in segments:
        rotation = tuple(r if _whole_turns(r) else r * variation.amplitude for r in s.rotation_rad)
        out.append(
            dataclasses.replace(
                s, duration_s=s.duration_s * variation.time_scale, rotation_rad=rotation
            )
        )
    return tuple(out)


def _profile(tau: float, ramp: float) -> tuple[float, float, float]:
    """Normalised position, rate and acceleration of a move with cosine-ramped speed.

    Speed rises over the first ``ramp`` of the move as a half cosine, holds, and falls
    symmetrically, so position goes 0 -> 1 with zero rate and bounded acceleration at both ends.
    """
    tau = min(max(tau, 0.0), 1.0)
    v_max = 1.0 / (1.0 - ramp)
    mirrored = tau > 0.5
    x = 1.0 - tau if mirrored else tau
    if x < ramp:
        phase = math.pi * x / ramp
        s = 0.5 * v_max * (x - ramp / math.pi * math.sin(phase))
        v = 0.5 * v_max * (1.0 - math.cos(phase))
        a = 0.5 * v_max * math.pi / ramp * math.sin(phase)
    else:
        s = v_max * (0.5 * ramp + (x - ramp))
        v, a = v_max, 0.0
    if mirrored:
        return 1.0 - s, v, -a
    return s, v, a


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """What the gesture asks for at one instant."""

    quat: np.ndarray  # target attitude
    body_rate_rad_s: np.ndarray  # feedforward body rate
    body_acc_rad_s2: np.ndarray  # feedforward body angular acceleration
    surge: float
    heave: float
    segment: int
    euler_rad: np.ndarray  # target (roll, pitch, yaw)


class Schedule:
    """Setpoints over time for one (possibly varied) segment sequence."""

    def __init__(self, segments: tuple[Segment, ...], start_yaw_rad: float = 0.0):
        self.segments = segments
        durations = np.array([s.duration_s for s in segments])
        self.t_end_s = np.cumsum(durations)
        self.t_start_s = self.t_end_s - durations
        start = np.array([0.0, 0.0, start_yaw_rad])
        increments = np.array([s.rotation_rad for s in segments])
        self.euler_end_rad = start + np.cumsum(increments, axis=0)
        self.euler_start_rad = self.euler_end_rad - increments

    @property
    def duration_s(self) -> float:
        return float(self.t_end_s[-1])

    def segment_at(self, t_s: float) -> int:
        i = int(np.searchsorted(self.t_end_s, t_s, side="right"))
        return min(i, len(self.segments) - 1)

    def target_quat(self, i: int) -> np.ndarray:
        """Attitude the config asks for at the end of segment ``i``."""
        return rotations.from_euler(*self.euler_end_rad[i])

    def _euler(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        i = self.segment_at(t_s)
        seg = self.segments[i]
        tau = (t_s - self.t_start_s[i]) / seg.duration_s
        s, v, a = _profile(tau, seg.ramp)
        delta = np.asarray(seg.rotation_rad)
        angles = self.euler_start_rad[i] + delta * s
        return angles, delta * v / seg.duration_s, delta * a / seg.duration_s**2, i

    def _body_rate(self, t_s: float) -> np.ndarray:
        angles, rates, _, _ = self._euler(t_s)
        return rotations.euler_rates_to_body_rates(angles[0], angles[1], *rates)

    def at(self, t_s: float) -> Setpoint:
        angles, rates, _, i = self._euler(t_s)
        body_rate = rotations.euler_rates_to_body_rates(angles[0], angles[1], *rates)
        h = 1e-4
        body_acc = (self._body_rate(t_s + h) - self._body_rate(t_s - h)) / (2.0 * h)
        seg = self.segments[i]
        return Setpoint(
            quat=rotations.from_euler(*angles),
            body_rate_rad_s=body_rate,
            body_acc_rad_s2=body_acc,
            surge=seg.surge,
            heave=seg.heave,
            segment=i,
            euler_rad=angles,
        )
