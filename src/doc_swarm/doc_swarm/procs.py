"""Starting and stopping node processes: `ros2 run` resolution, isolated ROS environments, and
process-group cleanup so nothing outlives the launcher (or a test).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

# Fast DDS maps a domain id to UDP ports 7400 + 250·id (+ offsets); ids above 101 overflow the
# port range for participant ids beyond ~120, so stay inside [1, 101].
DOMAIN_ID_RANGE = (1, 101)


def default_domain_id(seed: int | None = None) -> int:
    """A domain id unlikely to collide with a concurrent run on this host (derived from the pid)."""
    lo, hi = DOMAIN_ID_RANGE
    return lo + ((os.getpid() if seed is None else seed) % (hi - lo + 1))


def isolated_ros_env(domain_id: int, scratch: Path, base: dict | None = None, own_home: bool = True,
                     discovery: str = 'LOCALHOST') -> dict:
    """Environment for nodes that must not talk to anything else on the machine or network.

    ROS logs go to ``scratch/ros_log``; with ``own_home`` (tests) HOME becomes ``scratch/home`` too.
    ``discovery`` is ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST, or SUBNET for a swarm split across
    machines (README "Several machines").
    """
    env = dict(os.environ if base is None else base)
    scratch = Path(scratch)
    (scratch / 'ros_log').mkdir(parents=True, exist_ok=True)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE=discovery,
               ROS_LOG_DIR=str(scratch / 'ros_log'), PYTHONUNBUFFERED='1')
    if own_home:
        (scratch / 'home').mkdir(parents=True, exist_ok=True)
        env['HOME'] = str(scratch / 'home')
    env.pop('ROS_STATIC_PEERS', None)
    return env


def robots_per_process(value: str, count: int, cores: int | None = None) -> int:
    """Robot nodes per agent process for ``--agents-per-process``: an integer ≥ 1, or ``auto`` = the
    swarm spread evenly over one process per core (a process steps its robots in one vectorised
    call, so more robots per process cost less per robot; README "Agent processes")."""
    if value == 'auto':
        cores = cores or os.cpu_count() or 1
        return max(1, -(-count // cores))
    try:
        k = int(value)
    except (TypeError, ValueError):
        raise ValueError(f"--agents-per-process must be 'auto' or an integer >= 1, got {value!r}") from None
    if k < 1:
        raise ValueError(f"--agents-per-process must be 'auto' or an integer >= 1, got {value!r}")
    return k


def robot_range(text: str | None, count: int) -> range:
    """``--robots FIRST:LAST`` (both included, as in 250:499) → the robot ids this launcher starts;
    None → every robot 0..count−1."""
    if text is None:
        return range(count)
    try:
        first, last = (int(v) for v in text.split(':'))
    except ValueError:
        raise ValueError(f'--robots must be FIRST:LAST (integers, both included), got {text!r}') from None
    if not 0 <= first <= last < count:
        raise ValueError(f'--robots {text}: must satisfy 0 <= FIRST <= LAST < {count} (agents.count)')
    return range(first, last + 1)


def resolve_executable(package: str, executable: str) -> Path:
    """What `ros2 run` does: <prefix of package in the ament index>/lib/<package>/<executable>."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise FileNotFoundError(f'package {package!r} is not in the ament index '
                                f'(AMENT_PREFIX_PATH); did you source install/setup.bash?') from None
    path = Path(prefix) / 'lib' / package / executable
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'{path} is not an executable of package {package!r}')
    return path


def ros2_run_command(package: str, executable: str, ros_args=(), args=()) -> list:
    """`ros2 run <pkg> <exe> [args] --ros-args ...` if the ros2 CLI exists, else the same executable."""
    ros_part = ['--ros-args', *ros_args] if ros_args else []
    if shutil.which('ros2'):
        return ['ros2', 'run', package, executable, *args, *ros_part]
    return [str(resolve_executable(package, executable)), *args, *ros_part]


@dataclass
class ManagedProcess:
    """A child in its own process group, its output in a log file."""

    name: str
    command: list
    log_path: Path
    popen: subprocess.Popen = field(repr=False)

    def poll(self):
        return self.popen.poll()

    def log_tail(self, lines: int = 30) -> str:
        try:
            return '\n'.join(self.log_path.read_text(errors='replace').splitlines()[-lines:])
        except OSError:
            return '(no log)'


def die_with_parent() -> None:
    """In the child before exec: get SIGTERM when the parent dies, even by SIGKILL (Linux prctl)."""
    try:
        import ctypes
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


def start_process(name: str, command: list, env: dict, log_dir: Path, cwd=None) -> ManagedProcess:
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f'{name}.log'
    with open(log_path, 'wb') as log:
        popen = subprocess.Popen(command, env=env, cwd=cwd, stdout=log, stderr=subprocess.STDOUT,
                                 stdin=subprocess.DEVNULL, start_new_session=True,
                                 preexec_fn=die_with_parent if os.name == 'posix' else None)
    return ManagedProcess(name, list(command), log_path, popen)


def _signal_group(proc: ManagedProcess, sig) -> None:
    try:
        os.killpg(proc.popen.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def stop_processes(procs, grace: float = 5.0) -> None:
    """SIGINT every group (nodes shut down cleanly), then SIGTERM, then SIGKILL after ``grace`` s each.

    Groups are signalled even after the leader exited, so grandchildren (`ros2 run` wrappers,
    helpers a node forked) are reaped too.
    """
    procs = list(procs)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        for p in procs:
            _signal_group(p, sig)
        deadline = time.monotonic() + grace
        for p in procs:
            try:
                p.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        if all(p.poll() is not None and not group_alive(p.popen.pid) for p in procs):
            return


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
