"""Dataset generation on a Ray cluster (``--engine ray``): clips as tasks on Ray actors.

Each actor holds one CPU and a :class:`~aqua_sim.dataset.worker.ClipHandler`, so it keeps a
renderer for the condition it is working on, as a local worker does; tasks go to actors with
the local pool's condition affinity (:class:`~aqua_sim.dataset.pool.TaskQueue`). No shared
filesystem is needed: an actor returns each finished clip's files as bytes, and the driver
writes them into ``OUT`` exactly as the local engine does, so the dataset is the same, byte for
byte. An actor must run the same versions of aqua_sim, MuJoCo, PyAV and NumPy as the driver (the
versions recorded in the dataset's config); one that does not is refused before any clip.

Faults: when an actor dies mid-clip (its process killed, its node lost), the clip is put back
first in line and a fresh actor is started (Ray places it wherever a CPU is free); a clip whose
actor dies again fails alone, reported as a local run reports it. A clip's result is accepted
once; only accepted results are written, so nothing is written twice.

Ray is an optional dependency (``pip install 'aqua_sim[ray]'``), imported only here.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence

from aqua_sim.dataset.format import DatasetError
from aqua_sim.dataset.pool import Task, TaskQueue, TaskResult, death_result

_WAIT_S = 1.0  # longest wait for a result before the stop condition is checked again
_NOTICE_AFTER_S = 60.0  # warn once when no actor has started for this long
_STARTS_BEFORE_GIVING_UP = 3  # actors that died starting, with none started yet
# Each actor renders on one CPU: llvmpipe would spread its context over several.
_ACTOR_ENV = {"LP_NUM_THREADS": "1"}


class ClipActor:
    """The body of a Ray actor: one :class:`ClipHandler`-like handler, and its node's facts."""

    def __init__(self, handler_factory: Callable, env: dict[str, str]):
        for key, value in env.items():
            os.environ.setdefault(key, value)  # a node's own setting wins
        from aqua_sim.dataset.plan import generator_versions
        from aqua_sim.render import gl

        self.backend = gl.ensure_backend()
        self.gl_message = None if self.backend else gl.gl_unavailable_message(None)
        self.versions = generator_versions()
        self.handler = handler_factory()

    def ready(self) -> dict:
        """Where this actor runs and what it can do (the driver checks it before any clip)."""
        import ray

        node_id = ray.get_runtime_context().get_node_id()
        return {
            "node": f"{ray.util.get_node_ip_address()} ({node_id[:8]})",
            "pid": os.getpid(),
            "gl": self.backend,
            "gl_message": self.gl_message,
            "versions": self.versions,
            "cpu": _cpu_model(),
        }

    def run(self, key: str, payload) -> TaskResult:
        try:
            return TaskResult(key, True, self.handler(payload))
        except Exception as exc:  # noqa: BLE001 - reported per task, the actor goes on
            error = f"{type(exc).__name__}: {exc}"
            return TaskResult(key, False, error=error, detail=traceback.format_exc())


@dataclasses.dataclass
class _Slot:
    """One actor and what the driver knows of it."""

    actor: object
    ready_ref: object | None  # pending until the actor is up
    group: str | None = None
    task: Task | None = None
    ref: object | None = None  # the running task's result
    node: str = "?"


def _ray():
    try:
        import ray
    except ImportError:
        raise DatasetError(
            "--engine ray needs Ray, which is not installed: pip install 'aqua_sim[ray]'"
        ) from None
    return ray


def _cpu_model() -> str:
    """The CPU's model name (clips' pixels can differ by CPU type: docs/dataset.md)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


def _first_line(exc: BaseException, limit: int = 200) -> str:
    text = str(exc).strip().splitlines()
    line = text[0] if text else type(exc).__name__
    return line if len(line) <= limit else line[: limit - 3] + "..."


class RayCluster:
    """A connection to Ray (made here or found), and the clips it runs."""

    def __init__(self, ray, connected_here: bool):
        self.ray = ray
        self.connected_here = connected_here

    @classmethod
    def connect(cls, address: str | None) -> RayCluster:
        """Join the cluster at ``address`` (``auto``, ``HOST:PORT``; None: ``RAY_ADDRESS``, or a
        Ray started on this machine); a connection this process already has is used as it is."""
        ray = _ray()
        if ray.is_initialized():
            return cls(ray, connected_here=False)
        where = address or os.environ.get("RAY_ADDRESS") or "a Ray started here"
        try:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise DatasetError(f"--ray-address {where}: cannot connect to Ray ({exc})") from None
        return cls(ray, connected_here=True)

    def cpus(self) -> int:
        """CPUs of the cluster now (the default number of actors)."""
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def close(self) -> None:
        if self.connected_here and self.ray.is_initialized():
            self.ray.shutdown()
        self.connected_here = False

    def run_tasks(
        self,
        tasks: Sequence[Task],
        *,
        handler_factory: Callable,
        workers: int,
        expected_versions: dict,
        should_stop: Callable[[], bool] = lambda: False,
        retries_after_death: int = 1,
    ) -> Iterator[TaskResult]:
        """Run ``handler_factory()(task.payload)`` for every task on ``workers`` Ray actors.

        Yields one :class:`TaskResult` per task as it finishes, with the meaning of
        :func:`aqua_sim.dataset.pool.run_tasks` (the same retries, the same failure text).
        Closing the generator kills the actors.
        """
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(ClipActor)

        def start(group: str | None = None) -> _Slot:
            actor = remote.remote(handler_factory, _ACTOR_ENV)
            return _Slot(actor, actor.ready.remote(), group=group)

        queue = TaskQueue(tasks)
        slots = [start() for _ in range(max(1, min(workers, len(tasks))))]
        deaths: dict[str, list[str]] = {}
        accepted: set[str] = set()
        start_deaths, started_any = 0, False
        cpus: set[str] = set()
        waited_since, noticed = time.monotonic(), False
        try:
            while True:
                if should_stop():
                    queue.drain()
                self._assign(slots, queue)
                if not any(s.task for s in slots) and not queue:
                    return
                if not slots:
                    slots.append(start())
                waiting = {s.ref: s for s in slots if s.task is not None}
                waiting.update({s.ready_ref: s for s in slots if s.ready_ref is not None})
                done, _ = ray.wait(list(waiting), num_returns=1, timeout=_WAIT_S)
                if not done:
                    if (
                        not started_any
                        and not noticed
                        and (time.monotonic() - waited_since > _NOTICE_AFTER_S)
                    ):
                        noticed = True
                        print(
                            "waiting for Ray to start a worker (is a CPU free in the cluster?)",
                            file=sys.stderr,
                        )
                    continue
                slot = waiting[done[0]]
                i = slots.index(slot)
                if done[0] is slot.ready_ref:  # an actor is up, or died starting
                    try:
                        info = ray.get(slot.ready_ref)
                    except ray.exceptions.RayError as exc:
                        start_deaths += 1
                        if not started_any and start_deaths >= _STARTS_BEFORE_GIVING_UP:
                            raise DatasetError(
                                f"no Ray worker could start ({_first_line(exc)}); every node "
                                "needs aqua_sim and its dependencies installed, in the "
                                "versions this machine has"
                            ) from None
                        slots[i] = start(slot.group)
                        continue
                    _check_worker(info, expected_versions)
                    slot.ready_ref, slot.node = None, info["node"]
                    started_any = True
                    if info["cpu"] not in cpus:
                        cpus.add(info["cpu"])
                        if len(cpus) == 2:
                            print(
                                f"note: Ray workers run on more than one CPU type ({info['cpu']}"
                                " among them); clips made on different CPU types can differ in "
                                "pixel noise, so their bytes may not match (docs/dataset.md)",
                                file=sys.stderr,
                            )
                    continue
                task = slot.task
                try:
                    result = ray.get(slot.ref)
                except ray.exceptions.RayTaskError as exc:  # raised outside the handler
                    result = TaskResult(task.key, False, error=_first_line(exc), detail=str(exc))
                    slot.task = slot.ref = None
                except ray.exceptions.RayError as exc:  # the actor, its node or the result lost
                    how = f"{type(exc).__name__} on node {slot.node}"
                    deaths.setdefault(task.key, []).append(how)
                    self._kill(slot)
                    if len(deaths[task.key]) <= retries_after_death and not should_stop():
                        queue.push_front(task)
                        slots[i] = start(task.group)  # takes this task next, once up
                        continue
                    result = death_result(task.key, deaths[task.key], _first_line(exc))
                    if queue:
                        slots[i] = start(task.group)
                    else:
                        del slots[i]
                else:
                    slot.task = slot.ref = None
                    if task.key in deaths:
                        result = dataclasses.replace(
                            result, retried_after=f"worker process died ({deaths[task.key][-1]})"
                        )
                if task.key in accepted:
                    continue
                accepted.add(task.key)
                yield result
        finally:
            for slot in slots:
                self._kill(slot)

    @staticmethod
    def _assign(slots: list[_Slot], queue: TaskQueue) -> None:
        """Give each started, idle actor the next task, by condition affinity."""
        busy_groups = {s.group for s in slots if s.task is not None}
        for slot in slots:
            if slot.ready_ref is None and slot.task is None and queue:
                task = queue.pop(slot.group, busy_groups)
                slot.task, slot.group = task, task.group
                busy_groups.add(task.group)
                slot.ref = slot.actor.run.remote(task.key, task.payload)

    def _kill(self, slot: _Slot) -> None:
        try:
            self.ray.kill(slot.actor, no_restart=True)
        except Exception:  # noqa: BLE001 - already gone, or Ray is going down
            pass


def run_tasks(
    tasks: Sequence[Task],
    *,
    address: str | None,
    handler_factory: Callable,
    workers: int | None,
    expected_versions: dict,
    should_stop: Callable[[], bool] = lambda: False,
    on_start: Callable[[int], None] = lambda workers: None,
) -> Iterator[TaskResult]:
    """Connect to Ray at ``address``, run ``tasks`` on ``workers`` actors (None: one per CPU of
    the cluster, told to ``on_start``), and disconnect at the end if this made the connection.

    Nothing happens until the first result is asked for; see :meth:`RayCluster.run_tasks`.
    """
    cluster = RayCluster.connect(address)
    try:
        workers = max(1, min(workers or cluster.cpus(), len(tasks)))
        on_start(workers)
        yield from cluster.run_tasks(
            tasks,
            handler_factory=handler_factory,
            workers=workers,
            expected_versions=expected_versions,
            should_stop=should_stop,
        )
    finally:
        cluster.close()


def _check_worker(info: dict, expected_versions: dict) -> None:
    """Refuse a worker without GL, or with other versions than the dataset's config."""
    if info["gl"] is None:
        raise DatasetError(f"Ray worker on node {info['node']}: {info['gl_message']}")
    if info["versions"] != expected_versions:
        differ = ", ".join(
            f"{k} {info['versions'].get(k)} there, {v} here"
            for k, v in expected_versions.items()
            if info["versions"].get(k) != v
        )
        raise DatasetError(
            f"Ray worker on node {info['node']} runs other versions ({differ}); a dataset's "
            "clips must all come from the same versions: install the same ones on every node"
        )
