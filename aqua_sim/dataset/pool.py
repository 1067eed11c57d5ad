"""Worker processes for dataset generation: spawned, one task at a time, grouped by condition.

Each worker is a ``spawn``-started process (a process forked from a parent holding a GL
context hangs) talking to the parent over its own pipe, so the parent always knows which task
a worker holds: when a worker dies (a segfault in a GL driver, the OOM killer) a fresh worker
takes its place and runs that task once more (such crashes can be transient: one clip of 1,500
died by signal 11 once and rendered on the rerun); a task whose worker dies again fails,
alone. Tasks carry a *group* (the condition): a free worker gets another task of the group it
is already set up for, else a group nobody is working on, so each worker builds as few
renderers as possible. Which worker renders a clip never changes the clip; this only saves
set-up time.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
import traceback
from collections import OrderedDict, deque
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection, wait

_JOIN_TIMEOUT_S = 10.0


@dataclasses.dataclass(frozen=True)
class Task:
    key: str  # unique id, e.g. the clip id
    group: str  # tasks of one group share a worker's set-up (the condition id)
    payload: object  # pickled to the worker


@dataclasses.dataclass(frozen=True)
class TaskResult:
    key: str
    ok: bool
    value: object = None  # the handler's return value when ok
    error: str = ""  # one line: exception type and message
    detail: str = ""  # traceback, or how the worker died
    retried_after: str = ""  # how an earlier worker died running this task, if one did


def death_result(key: str, deaths: list[str], detail: str) -> TaskResult:
    """The failed result of a task whose worker died on every try (``deaths``: how, per try)."""
    tries = len(deaths)
    return TaskResult(
        key,
        False,
        error=f"worker process died ({deaths[-1]})"
        + (f" on each of {tries} tries" if tries > 1 else ""),
        detail=f"{detail}; its workers died by: {', '.join(deaths)}",
    )


def _worker_loop(conn: Connection, handler_factory: Callable, env: dict[str, str]) -> None:
    """Body of a worker process: run tasks until the parent sends ``None`` or goes away."""
    os.environ.update(env)  # before the handler makes anything that reads the environment
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops workers; Ctrl-C is its job
    handler = handler_factory()
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                return  # the parent is gone
            if message is None:
                return
            key, payload = message
            try:
                result = TaskResult(key, True, handler(payload))
            except Exception as exc:  # noqa: BLE001 - reported per task, the worker goes on
                result = TaskResult(
                    key, False, error=f"{type(exc).__name__}: {exc}", detail=traceback.format_exc()
                )
            try:
                conn.send(result)
            except (BrokenPipeError, OSError):
                return
    finally:
        close = getattr(handler, "close", None)
        if close is not None:
            close()


class _Worker:
    def __init__(self, ctx, handler_factory: Callable, env: dict[str, str]):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(
            target=_worker_loop, args=(child, handler_factory, env), daemon=True
        )
        self.process.start()
        child.close()
        self.task: Task | None = None
        self.group: str | None = None

    def stop(self, *, now: bool) -> None:
        if self.process.is_alive() and not now:
            try:
                self.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            self.process.join(_JOIN_TIMEOUT_S)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(_JOIN_TIMEOUT_S)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


class TaskQueue:
    """Pending tasks by group, in the order given; picks by group affinity."""

    def __init__(self, tasks: Sequence[Task]):
        self.groups: OrderedDict[str, deque[Task]] = OrderedDict()
        for task in tasks:
            self.groups.setdefault(task.group, deque()).append(task)

    def __bool__(self) -> bool:
        return any(self.groups.values())

    def pop(self, worker_group: str | None, busy_groups: set[str]) -> Task:
        if worker_group is not None and self.groups.get(worker_group):
            return self._pop(worker_group)
        for group, tasks in self.groups.items():  # a group no worker is on yet
            if tasks and group not in busy_groups:
                return self._pop(group)
        group = max(self.groups, key=lambda g: len(self.groups[g]))  # help the largest
        return self._pop(group)

    def push_front(self, task: Task) -> None:
        """Put ``task`` back to be the next one of its group."""
        self.groups.setdefault(task.group, deque()).appendleft(task)

    def _pop(self, group: str) -> Task:
        task = self.groups[group].popleft()
        if not self.groups[group]:
            del self.groups[group]
        return task

    def drain(self) -> list[Task]:
        tasks = [t for group in self.groups.values() for t in group]
        self.groups.clear()
        return tasks


def run_tasks(
    tasks: Sequence[Task],
    *,
    handler_factory: Callable,
    workers: int,
    env: dict[str, str] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    retries_after_death: int = 1,
) -> Iterator[TaskResult]:
    """Run ``handler_factory()(task.payload)`` for every task in spawned workers.

    Yields one :class:`TaskResult` per task as it finishes (completion order). ``handler_factory``
    must be picklable (a module-level class or function); the handler it makes lives for the
    worker's lifetime and may keep state (a renderer) between tasks. When ``should_stop()``
    turns true, tasks not yet started are dropped (not yielded) and the run winds down.
    A task whose worker process dies is run again, first in line, by a fresh worker, up to
    ``retries_after_death`` times; only then is it yielded as failed. Leaving the generator
    early (an exception, Ctrl-C) stops every worker at once.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if retries_after_death < 0:
        raise ValueError(f"retries_after_death must be >= 0, got {retries_after_death}")
    ctx = multiprocessing.get_context("spawn")
    queue = TaskQueue(tasks)
    env = dict(env or {})
    pool = [_Worker(ctx, handler_factory, env) for _ in range(min(workers, len(tasks)))]
    deaths: dict[str, list[str]] = {}  # task key -> how its workers died
    clean_exit = False
    try:
        while True:
            if should_stop():
                queue.drain()
            busy_groups = {w.group for w in pool if w.task is not None}
            for i, worker in enumerate(pool):
                if worker.task is None and queue:
                    if not worker.process.is_alive():  # died between tasks: replace it
                        worker.stop(now=True)
                        worker = pool[i] = _Worker(ctx, handler_factory, env)
                    task = queue.pop(worker.group, busy_groups)
                    worker.task, worker.group = task, task.group
                    busy_groups.add(task.group)
                    worker.conn.send((task.key, task.payload))
            busy = [w for w in pool if w.task is not None]
            if not busy:
                break
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for i, worker in enumerate(pool):
                if worker.task is None or not ready & {worker.conn, worker.process.sentinel}:
                    continue
                try:
                    result = worker.conn.recv() if worker.conn.poll() else None
                except (EOFError, OSError):
                    result = None
                task = worker.task
                if result is None:  # the process is gone without answering
                    worker.process.join(_JOIN_TIMEOUT_S)
                    code = worker.process.exitcode
                    how = f"signal {-code}" if code and code < 0 else f"exit code {code}"
                    deaths.setdefault(task.key, []).append(how)
                    pid = worker.process.pid
                    worker.stop(now=True)
                    if len(deaths[task.key]) <= retries_after_death and not should_stop():
                        queue.push_front(task)
                        pool[i] = _Worker(ctx, handler_factory, env)
                        pool[i].group = task.group  # so it takes this task next
                        continue
                    result = death_result(
                        task.key, deaths[task.key], f"pid {pid} died running the task"
                    )
                    pool[i] = _Worker(ctx, handler_factory, env) if queue else _Dead()
                else:
                    worker.task = None
                    if task.key in deaths:
                        result = dataclasses.replace(
                            result, retried_after=f"worker process died ({deaths[task.key][-1]})"
                        )
                yield result
        clean_exit = True
    finally:
        for worker in pool:
            worker.stop(now=not clean_exit)


class _Dead:
    """Placeholder for a worker that died when no task was left to give a replacement."""

    task = None
    group = None

    def stop(self, *, now: bool) -> None:
        pass
