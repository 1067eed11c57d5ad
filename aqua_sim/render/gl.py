"""The OpenGL back end of MuJoCo's off-screen renderer: choosing it, and making contexts.

:func:`ensure_backend` chooses ``MUJOCO_GL`` once per process, when a renderer first needs it
(never at import): an explicit ``MUJOCO_GL=egl|osmesa|glfw`` is kept; otherwise EGL is tried,
then OSMesa, each in a short-lived subprocess (so this process makes no GL context), and the
choice is written to the environment, where worker processes started with spawn inherit it
without probing again. A context is made from the chosen back end's class, so the choice holds
even if another module imported MuJoCo first. Workers must be started with spawn (or
forkserver): a process forked from one that holds a GL context hangs. Call
``limit_render_threads(1)`` in each worker before its first renderer: Mesa's llvmpipe otherwise
spreads one renderer over about 1.5 cores.
"""

from __future__ import annotations

import os
import subprocess
import sys

import cv2

BACKENDS = ("egl", "osmesa", "glfw")
_GL_PACKAGES = {
    "egl": "libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri",
    "osmesa": "libosmesa6",
}
_PROBE = "from mujoco.{0} import GLContext\nc = GLContext(8, 8)\nc.make_current()\nc.free()\n"
_probe_errors: dict[str, str] = {}
_chosen: list[str | None] = []  # the process's choice, once made
_contexts_made = 0


def _probe_backends() -> str | None:
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen in BACKENDS:
        return chosen
    for backend in ("egl", "osmesa"):
        env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
        try:
            probe = subprocess.run(
                [sys.executable, "-c", _PROBE.format(backend)],
                env=env, capture_output=True, text=True, timeout=120,
            )  # fmt: skip
        except (OSError, subprocess.TimeoutExpired) as exc:
            _probe_errors[backend] = str(exc)
            continue
        if probe.returncode == 0:
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
        lines = probe.stderr.strip().splitlines()
        _probe_errors[backend] = lines[-1] if lines else f"exit status {probe.returncode}"
    return None


def ensure_backend() -> str | None:
    """The GL back end of this process (EGL first, OSMesa fallback), chosen and exported to
    ``MUJOCO_GL`` on the first call; None if neither works."""
    if not _chosen:
        _chosen.append(_probe_backends())
    return _chosen[0]


class GLUnavailableError(RuntimeError):
    """No OpenGL back end works in this process."""


def gl_unavailable_message(backend: str | None, error: str = "") -> str:
    tried = "; ".join(f"{b}: {e}" for b, e in _probe_errors.items()) or error
    return (
        f"no working OpenGL for MuJoCo's off-screen renderer (MUJOCO_GL={backend or 'unset'}"
        f"{'; ' + tried if tried else ''}). Install the system libraries, e.g. on Debian:\n"
        f"  EGL (preferred):  apt-get install {_GL_PACKAGES['egl']}\n"
        f"  OSMesa fallback:  apt-get install {_GL_PACKAGES['osmesa']}\n"
        "then run again (or set MUJOCO_GL=egl / MUJOCO_GL=osmesa explicitly)."
    )


def limit_render_threads(threads: int) -> None:
    """Caps this process's render threads: Mesa llvmpipe (LP_NUM_THREADS, read when the first GL
    context is made, so call this before the first ClipRenderer) and OpenCV, whose thread pool
    only adds overhead on images this small. Dataset workers call it with 1."""
    if _contexts_made and os.environ.get("LP_NUM_THREADS") != str(int(threads)):
        raise RuntimeError("limit_render_threads() must be called before the first ClipRenderer")
    os.environ["LP_NUM_THREADS"] = str(int(threads))
    cv2.setNumThreads(int(threads))


def make_context(width: int, height: int):
    global _contexts_made
    threads = os.environ.get("LP_NUM_THREADS", "")
    if threads.isdigit() and int(threads) > 0:  # a capped worker: cap OpenCV's pool the same
        cv2.setNumThreads(int(threads))
    backend = os.environ.get("MUJOCO_GL", ensure_backend() or "").strip().lower()
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        elif backend == "glfw":
            from mujoco.glfw import GLContext
        else:
            raise GLUnavailableError(gl_unavailable_message(ensure_backend()))
        context = GLContext(width, height)
        context.make_current()
    except GLUnavailableError:
        raise
    except Exception as exc:  # ImportError, OSError, EGL errors: all mean "no GL here"
        raise GLUnavailableError(gl_unavailable_message(backend, repr(exc))) from exc
    _contexts_made += 1
    return context
