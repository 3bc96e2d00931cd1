"""Test isolation for every test that touches ROS: a unique ROS_DOMAIN_ID for this test session,
discovery limited to localhost, ROS_LOG_DIR and HOME in a temp dir (set before rclpy is imported
anywhere, so this process and every child inherit it), and process-group cleanup of children.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import pytest

from doc_swarm import procs

ROOT = Path(__file__).resolve().parents[1]
SCRATCH = Path(tempfile.mkdtemp(prefix='doc-swarm-tests-'))
DOMAIN_ID = procs.default_domain_id()
os.environ.update(procs.isolated_ros_env(DOMAIN_ID, SCRATCH))


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(SCRATCH, ignore_errors=True)


@pytest.fixture
def ros_node():
    """A real rclpy node in its own context, with an executor; torn down after the test."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'test_node_{os.getpid()}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.executor_for_test = executor
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def spin_until(node, predicate, timeout: float = 20.0) -> bool:
    """Spin the node's executor until predicate() holds or the timeout (s) passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        node.executor_for_test.spin_once(timeout_sec=0.05)
    return predicate()


@pytest.fixture
def processes(tmp_path):
    """Start node processes in their own process groups; every group is stopped after the test."""
    started = []

    def start(name, command, env=None):
        proc = procs.start_process(name, command, env or dict(os.environ), tmp_path / 'logs')
        started.append(proc)
        return proc

    yield start
    procs.stop_processes(started, grace=5.0)
    leftovers = [p.name for p in started if procs.group_alive(p.popen.pid)]
    assert not leftovers, f'processes outlived the test: {leftovers}'


def processes_referring_to(path) -> list:
    """PIDs of live processes whose command line or environment mentions ``path`` (leak check)."""
    needle = str(path).encode()
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            blob = (entry / 'cmdline').read_bytes() + (entry / 'environ').read_bytes()
            state = (entry / 'stat').read_text().split()[2]
        except OSError:
            continue
        if needle in blob and state != 'Z':
            found.append(int(entry.name))
    return found


def write_scenario(tmp_path, name: str = 'quickstart', **changes) -> Path:
    """A copy of a shipped scenario with nested keys changed, e.g. write_scenario(p, **{'time.horizon': 2.0})."""
    import yaml
    data = yaml.safe_load((ROOT / 'scenarios' / f'{name}.yaml').read_text())
    for dotted, value in changes.items():
        target = data
        *parents, last = dotted.split('.')
        for key in parents:
            target = target.setdefault(key, {})
        target[last] = value
    path = tmp_path / f'{name}_test.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
