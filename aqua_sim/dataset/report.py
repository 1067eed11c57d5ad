"""What a generation run did, for its closing report: clips made, failures, speed, worker time.

Both engines (the local pool and Ray) fill the same :class:`GenerationReport`, so a run prints
the same summary wherever its clips were rendered.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

#: Errors that a clip's own seed decides (its flight, its listener's distance): the clip is
#: refused, listed in ``refused.jsonl``, and a rerun skips it instead of refusing it again.
SEEDED_REFUSALS = ("GestureNotFlown", "RobotNotVisible")


@dataclasses.dataclass(frozen=True)
class ClipFailure:
    """A clip that could not be made, or was refused by a check, and why."""

    clip_id: str
    message: str
    condition: str
    error: str
    detail: str = ""

    @property
    def refused(self) -> bool:
        """True when the clip's seed decided it (``SEEDED_REFUSALS``), not a fault."""
        return self.error.split(":", 1)[0] in SEEDED_REFUSALS

    def line(self) -> str:
        verdict = "REFUSED" if self.refused else "FAILED"
        return f"{verdict} {self.message} in {self.condition} ({self.clip_id}): {self.error}"


@dataclasses.dataclass
class GenerationReport:
    """What a run did; ``ok`` is true when every planned clip is on disk or was refused.

    ``failures`` are faults (a rerun tries those clips again); ``refused`` are the clips the
    flight or visibility check refused in this run, ``already_refused`` those of earlier runs.
    """

    out_dir: Path
    planned: int
    already_done: int
    already_refused: int = 0
    made: int = 0
    failures: list[ClipFailure] = dataclasses.field(default_factory=list)
    refused: list[ClipFailure] = dataclasses.field(default_factory=list)
    frames: int = 0
    wall_s: float = 0.0
    stage_s: dict = dataclasses.field(default_factory=dict)
    workers: int = 1
    gave_up: bool = False
    engine: str = "local"

    @property
    def complete(self) -> bool:
        settled = self.already_done + self.made + self.already_refused + len(self.refused)
        return settled == self.planned

    @property
    def ok(self) -> bool:
        """Complete, no faults, and at least one clip made (not every one refused)."""
        return self.complete and not self.failures and self.already_done + self.made > 0

    def summary(self) -> str:
        lines = [
            f"{self.already_done + self.made} of {self.planned} clips in {self.out_dir} "
            f"({self.made} made now, {self.already_done} already there)"
        ]
        refused = self.already_refused + len(self.refused)
        if refused:
            lines.append(
                f"{refused} clip(s) refused by the flight or visibility check, listed in "
                "refused.jsonl: their seeds decide it, so a rerun skips them"
            )
        if self.made:
            rate = self.frames / self.wall_s if self.wall_s > 0 else float("nan")
            where = " on Ray" if self.engine == "ray" else ""
            lines.append(
                f"{self.frames} frames in {_hms(self.wall_s)} with {self.workers} "
                f"worker(s){where}: {rate:.1f} frames/s"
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
        for failure in [*self.refused, *self.failures]:
            lines.append(failure.line())
        if self.gave_up:
            lines.append(
                f"stopped after the first {len(self.failures) + len(self.refused)} clips all "
                "failed or were refused; "
                "fix the cause and rerun (finished clips are kept)"
            )
        elif self.complete and self.already_done + self.made == 0:
            lines.append("no clip made: the checks refused every planned clip")
        elif not self.complete:
            lines.append("incomplete: rerun the same command to make the missing clips")
        return "\n".join(lines)


def _hms(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"
