"""Was the gesture flown as written? The check behind ``simulate``'s exit code and ``generate``'s
refusal to label a clip whose robot did not perform its message.

A segment is flown as written when it ends within ``tolerance_deg`` of the attitude its config
asks for (the geodesic angle between the two attitudes) and, for a rotation of a whole turn or
more about one axis, when the rotation accumulated about that axis is within
``turn_tolerance`` (a fraction) of the commanded one: the attitude alone cannot tell 720 deg
from 0 deg. The duration is recorded against the gesture file's nominal duration, not judged:
varied instances differ in tempo on purpose.
"""

from __future__ import annotations

import dataclasses
import math

from aqua_sim.sim.gestures import AXES, Gesture
from aqua_sim.sim.trajectory import Trajectory

TOLERANCE_DEG = 5.0  # largest attitude error allowed at a segment end
TURN_TOLERANCE = 0.05  # largest error of a multi-turn rotation, as a fraction of it
_FULL_TURN_RAD = 2.0 * math.pi - 1e-9


class GestureNotFlown(RuntimeError):
    """A clip's gesture missed a target: the clip would be labelled with a motion it lacks."""


@dataclasses.dataclass(frozen=True)
class SegmentMiss:
    """One segment that ended off its target."""

    index: int  # flattened segment index (repeats unrolled)
    commanded_deg: tuple[float, float, float]  # roll, pitch, yaw increments of the segment
    achieved_deg: tuple[float, float, float]  # rotation accumulated about those axes
    error_deg: float  # attitude error at the segment end
    reason: str

    def line(self) -> str:
        cmd = " ".join(f"{a} {c:.1f}" for a, c in zip(AXES, self.commanded_deg, strict=True))
        got = " / ".join(f"{v:.1f}" for v in self.achieved_deg)
        return f"segment {self.index}: commanded {cmd} deg, achieved {got} deg; {self.reason}"


@dataclasses.dataclass(frozen=True)
class FlightCheck:
    """How well one flight hit its gesture's segment targets, and how long it took."""

    gesture_id: str
    gesture_path: str
    worst_error_deg: float
    worst_segment: int
    duration_s: float
    nominal_duration_s: float  # the gesture file's, before tempo variation
    misses: tuple[SegmentMiss, ...]
    tolerance_deg: float
    turn_tolerance: float

    @property
    def ok(self) -> bool:
        return not self.misses

    def message(self) -> str:
        """One line per miss, naming the gesture file; empty when the flight is good."""
        lines = [f"{self.gesture_path}: {m.line()}" for m in self.misses]
        return "; ".join(lines)

    def to_record(self) -> dict:
        """The clip's ``flight`` entry in ``metadata.jsonl``."""
        return {
            "worst_error_deg": round(self.worst_error_deg, 3),
            "worst_segment": self.worst_segment,
            "duration_s": round(self.duration_s, 6),
            "nominal_duration_s": round(self.nominal_duration_s, 6),
            "duration_error_pct": round(
                100.0 * (self.duration_s - self.nominal_duration_s) / self.nominal_duration_s, 3
            ),
            "flown_as_written": self.ok,
        }


def check_flight(
    gesture: Gesture,
    traj: Trajectory,
    *,
    tolerance_deg: float = TOLERANCE_DEG,
    turn_tolerance: float = TURN_TOLERANCE,
) -> FlightCheck:
    """Checks every segment end of ``traj`` (a flight of ``gesture``) against its target."""
    misses = []
    errors = []
    for r in traj.segments:
        error = math.degrees(r.orientation_error_rad)
        errors.append(error)
        commanded = tuple(math.degrees(c) for c in r.commanded_rotation_rad)
        achieved = tuple(math.degrees(a) for a in r.accumulated_rotation_rad)
        reasons = []
        if not error <= tolerance_deg:  # also catches NaN
            reasons.append(
                f"ends {error:.1f} deg from its target attitude (tolerance {tolerance_deg:g} deg)"
            )
        for axis, cmd, got in zip(AXES, commanded, achieved, strict=True):
            if abs(math.radians(cmd)) >= _FULL_TURN_RAD and not (
                abs(got - cmd) <= turn_tolerance * abs(cmd)
            ):
                reasons.append(
                    f"turned {got:.1f} of {cmd:.1f} deg in {axis} "
                    f"(tolerance {100 * turn_tolerance:g} %)"
                )
        if reasons:
            misses.append(SegmentMiss(r.index, commanded, achieved, error, ", ".join(reasons)))
    worst = max(range(len(errors)), key=errors.__getitem__) if errors else -1
    return FlightCheck(
        gesture_id=gesture.id,
        gesture_path=gesture.path or f"{gesture.id}.yaml",
        worst_error_deg=errors[worst] if errors else 0.0,
        worst_segment=worst,
        duration_s=traj.duration_s,
        nominal_duration_s=gesture.duration_s,
        misses=tuple(misses),
        tolerance_deg=tolerance_deg,
        turn_tolerance=turn_tolerance,
    )
