"""Fault injection for the tests of failure handling: a chosen clip fails, kills its worker
process, or holds it until something else kills it (a node removed mid-clip).

Each fault is read from the environment of the process that renders, so a test can aim it at
one node of a cluster by setting it in that node's environment only. Clip ids are
comma-separated; ``*`` matches every clip.

* ``AQUA_SIM_FAULT_CLIPS``: the clip raises mid-clip (every try: it is reported as failed).
* ``AQUA_SIM_FAULT_KILL``: the worker process kills itself with SIGKILL mid-clip.
* ``AQUA_SIM_FAULT_HOLD``: the worker writes its pid to the marker (see below) and sleeps.
* ``AQUA_SIM_FAULT_ONCE=FOLDER``: each kill or hold fault fires once: the first worker to fire
  it creates ``FOLDER/<clip id or "any">.<kill|hold>`` holding its pid (so ``*`` fires for the
  first clip that comes, on whichever worker); later tries go through. Without it they fire on
  every try.

None of these is set in normal use; each costs one environment look-up per clip.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

FAULT_ENV = "AQUA_SIM_FAULT_CLIPS"
KILL_ENV = "AQUA_SIM_FAULT_KILL"
HOLD_ENV = "AQUA_SIM_FAULT_HOLD"
ONCE_ENV = "AQUA_SIM_FAULT_ONCE"
_HOLD_LIMIT_S = 600.0  # a held worker that nobody kills gives up, so a broken test cannot hang


def _aim(variable: str, clip_id: str) -> str | None:
    """The entry of ``variable`` that names ``clip_id`` (``"any"`` for ``*``), or None."""
    names = os.environ.get(variable, "").split(",")
    if clip_id in names:
        return clip_id
    return "any" if "*" in names else None


def _fires(variable: str, clip_id: str, kind: str) -> bool:
    """Whether the fault of ``variable`` fires now for ``clip_id`` (see ``AQUA_SIM_FAULT_ONCE``)."""
    aim = _aim(variable, clip_id)
    folder = os.environ.get(ONCE_ENV)
    if aim is None or not folder:
        return aim is not None
    marker = Path(folder) / f"{aim}.{kind}"
    tmp = marker.with_name(f".{marker.name}.{os.getpid()}.tmp")
    tmp.write_text(str(os.getpid()))
    try:
        os.link(tmp, marker)  # appears with its content, and only for the first worker
    except FileExistsError:
        return False
    finally:
        tmp.unlink()
    return True


def inject(clip_id: str) -> None:
    """Called mid-clip (after its second frame): fire whatever fault is aimed at ``clip_id``."""
    if _aim(FAULT_ENV, clip_id) is not None:
        raise RuntimeError(f"fault injected by {FAULT_ENV} mid-clip")
    if _fires(KILL_ENV, clip_id, "kill"):
        os.kill(os.getpid(), signal.SIGKILL)
    if _fires(HOLD_ENV, clip_id, "hold"):
        deadline = time.monotonic() + _HOLD_LIMIT_S
        while time.monotonic() < deadline:
            time.sleep(0.1)
        raise RuntimeError(f"fault injected by {HOLD_ENV}: held {_HOLD_LIMIT_S:.0f} s, not killed")
