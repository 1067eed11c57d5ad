"""What a generation run did, for its closing report: clips made, failures, speed, worker time.

Both engines (the local pool and Ray) fill the same :class:`GenerationReport`, so a run prints
the same summary wherever its clips were rendered.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path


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
    engine: str = "local"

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
