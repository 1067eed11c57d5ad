"""``--engine ray``: a real two-node Ray cluster on this machine, loopback addresses only.

The cluster has a head and a second node, one CPU each, started by the test. Faults are aimed
at a node by its environment (``aqua_sim.dataset.faults``): on the head the first clip's worker
process kills itself; on the second node the first clip's worker holds until the test removes
that whole node. Both clips are rendered again elsewhere, and the dataset must equal, byte for
byte, the local engine's. The scheduler's own rules (a task whose actor dies twice fails alone,
a handler's exception is a failure, workers with other versions are refused) are checked with
the worker-pool tests' handler.
"""

import os
import threading
import time
from pathlib import Path

import pytest

from aqua_sim import dataset
from aqua_sim.dataset import faults
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.pool import Task

ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'aqua_sim[ray]'")

pytestmark = pytest.mark.slow

TESTS = Path(__file__).resolve().parent
# Ray turns 127.0.0.1 into this host's network address when it connects; another loopback
# address is kept as it is, so every node and the driver talk over loopback.
LOOPBACK = "127.0.0.2"
MB = 1 << 20
TINY = dict(
    gestures=["battery_low", "u_turn"],
    conditions=["pool_training_tank", "lake_tannin_brown"],  # one train, one test condition
    size=(64, 48),
    fps=15.0,
    max_duration_s=0.6,
    layers=("depth", "mask"),
    seed=3,
    progress=False,
)


def _tree(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != fmt.LOCK_FILE
    }


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """Head and one more node, 1 CPU each; node death is noticed within about 2 s."""
    from ray.cluster_utils import Cluster

    once = tmp_path_factory.mktemp("faults_fired")
    path = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    common = dict(num_cpus=1, object_store_memory=100 * MB, node_ip_address=LOOPBACK)
    head_env = {faults.KILL_ENV: "*", faults.ONCE_ENV: str(once), "PYTHONPATH": path}
    node_env = {faults.HOLD_ENV: "*", faults.ONCE_ENV: str(once), "PYTHONPATH": path}
    c = Cluster(
        initialize_head=True,
        head_node_args=dict(
            common,
            include_dashboard=False,
            env_vars=head_env,
            _system_config={
                "health_check_initial_delay_ms": 0,
                "health_check_period_ms": 500,
                "health_check_failure_threshold": 3,
            },
        ),
    )
    node = c.add_node(**common, env_vars=node_env)
    c.fault_markers, c.second_node = once, node
    yield c
    if ray.is_initialized():
        ray.shutdown()
    c.shutdown()


def test_the_scheduler_retries_once_reports_failures_and_refuses_other_versions(cluster):
    from pool_handlers import Echo

    from aqua_sim.dataset.plan import generator_versions
    from aqua_sim.dataset.ray_engine import run_tasks

    tasks = [
        Task("a", "g1", ("g1", 1)),
        Task("boom", "g1", ("g1", "boom")),
        Task("die", "g2", ("g2", "die")),
        Task("b", "g2", ("g2", 3)),
    ]
    started = []
    results = {
        r.key: r
        for r in run_tasks(
            tasks,
            address=cluster.address,
            handler_factory=Echo,
            workers=None,
            expected_versions=generator_versions(),
            on_start=started.append,
        )
    }
    assert started == [2]  # one actor per CPU of the cluster
    assert results["a"].value["value"] == 2 and results["b"].value["value"] == 6
    assert not results["boom"].ok and results["boom"].error == "ValueError: boom requested"
    assert not results["die"].ok
    assert results["die"].error.startswith("worker process died (")
    assert results["die"].error.endswith("on each of 2 tries")
    assert not ray.is_initialized()  # the run made the connection, and closed it

    other = dict(generator_versions(), numpy="0.0")
    with pytest.raises(dataset.DatasetError, match=r"numpy .* there, 0\.0 here"):
        list(
            run_tasks(
                tasks[:1],
                address=cluster.address,
                handler_factory=Echo,
                workers=1,
                expected_versions=other,
            )
        )


def test_a_killed_worker_and_a_lost_node_change_no_byte(cluster, tmp_path, capsys):
    local = dataset.generate_dataset(tmp_path / "local", workers=2, **TINY)
    assert local.ok, local.summary()

    hold_marker = cluster.fault_markers / "any.hold"
    removed = threading.Event()

    def remove_the_node_when_its_worker_holds():
        deadline = time.monotonic() + 120
        while not hold_marker.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        if hold_marker.exists():
            cluster.remove_node(cluster.second_node, allow_graceful=False)
            removed.set()

    remover = threading.Thread(target=remove_the_node_when_its_worker_holds, daemon=True)
    remover.start()
    out = tmp_path / "ray"
    report = dataset.generate_dataset(
        out, engine="ray", ray_address=cluster.address, workers=2, **TINY
    )
    remover.join(5)
    assert removed.is_set(), "the second node's worker never held a clip"
    assert (cluster.fault_markers / "any.kill").exists()  # the head's worker killed itself
    assert report.ok, report.summary()
    assert report.made == 4 and report.workers == 2 and not report.failures
    err = capsys.readouterr().err
    assert err.count("on a second try: worker process died (") == 2, err[-2000:]
    assert not list(out.rglob("*.tmp"))
    assert _tree(out) == _tree(tmp_path / "local")

    # Resume works as locally: the same command again finds every clip and changes nothing.
    before = _tree(out)
    again = dataset.generate_dataset(
        out, engine="ray", ray_address=cluster.address, workers=2, **TINY
    )
    assert again.ok and again.made == 0 and again.already_done == 4
    assert _tree(out) == before
