"""The node graph of a run, described once: which nodes, from which package and executable, with
which parameters and remappings. The launcher (`doc-swarm run` / `agents`), `bench/`, the tests and
the ROS launch file (launch/doc_swarm.launch.py) all build their nodes from these functions instead
of spelling command lines; :meth:`NodeSpec.command` turns one into `ros2 run PKG EXE --ros-args ...`
(or the ament-index executable when the ros2 CLI is absent, :func:`doc_swarm.procs.ros2_run_command`).

A run (README "Running a scenario") starts every node at once: the agent processes start up while
the planner solves, and the sim_clock (``wait_for_plan`` for planned policies) releases the first
tick only once the plan is latched and every agent has reported.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from doc_msgs_py.policies import policy_info

from . import procs


@dataclass(frozen=True)
class NodeSpec:
    """One process: ``name`` (its log file and the launcher's handle), ``package``/``executable``,
    ROS ``parameters`` (name → value) and ``remappings`` (from → to, e.g. ``__ns`` → ``/robot_3``)."""
    name: str
    package: str
    executable: str
    parameters: dict = field(default_factory=dict)
    remappings: tuple = ()

    def ros_args(self) -> list:
        args = []
        for source, target in self.remappings:
            args += ['-r', f'{source}:={target}']
        for key, value in self.parameters.items():
            if value is not None:
                args += ['-p', f'{key}:={_ros_value(value)}']
        return args

    def command(self) -> list:
        return procs.ros2_run_command(self.package, self.executable, ros_args=self.ros_args())


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value) if str(value) else "''"      # an empty string, as YAML


def cli_command(*args) -> list:
    """`doc-swarm ARGS` through ros2 run (or the ament index): how tests and compare start the CLI."""
    return procs.ros2_run_command('doc_swarm', 'doc-swarm', args=[str(a) for a in args])


def planner(scenario_file, method: str = '', save_dir=None, plan_file=None, **extra) -> NodeSpec:
    """The planner: solves the scenario (or publishes ``plan_file``) and latches /doc/plan."""
    params = {'scenario': scenario_file} if scenario_file is not None else {}
    if method:
        params['method'] = method
    if save_dir is not None:
        params['save_dir'] = save_dir
    if plan_file is not None:
        params['plan_file'] = plan_file
    return NodeSpec('planner', 'doc_planner', 'planner', {**params, **extra})


def monitor(scenario_file, method: str, out_dir, expected_agents: int, roster_timeout: float | None = None,
            **extra) -> NodeSpec:
    """The monitor: scores every tick on /doc/score and writes report.json + trajectory.npz."""
    params = {'scenario': scenario_file, 'method': method, 'out_dir': out_dir, 'expected_agents': expected_agents}
    if roster_timeout is not None:
        params['roster_timeout'] = float(roster_timeout)
    return NodeSpec('monitor', 'doc_swarm', 'monitor', {**params, **extra})


def sim_clock(scenario_file, expected_agents: int, start_timeout: float | None = None,
              wait_for_monitor: bool = True, **extra) -> NodeSpec:
    """The sim clock: releases the first tick when every agent reported, then steps in lockstep
    (waiting for the monitor's score of each tick when ``wait_for_monitor``)."""
    params = {'scenario': scenario_file, 'expected_agents': expected_agents, 'wait_for_monitor': wait_for_monitor}
    if start_timeout is not None:
        params['start_timeout'] = float(start_timeout)
    return NodeSpec('sim_clock', 'doc_agents', 'sim_clock', {**params, **extra})


def swarm_sim(scenario_file, show_radio: bool = False, **extra) -> NodeSpec:
    """The swarm simulator of ``agents.dynamics: external``: moves every robot from its cmd_vel, publishes
    its odometry and /doc/markers (README "External dynamics"); stands in for Gazebo or the robots."""
    return NodeSpec('swarm_sim', 'doc_agents', 'swarm_sim', {'scenario': scenario_file, 'show_radio': show_radio, **extra})


def agents(scenario_file, robots: range, per_process: int, goal_density=None, **extra) -> list:
    """The agent processes for robot ids ``robots``: one `agent` node each (per_process 1), else
    `agent_host` processes of ``per_process`` robot nodes. Each robot is its own node /robot_<i>/agent."""
    common = {'scenario': scenario_file, **({'goal_density': goal_density} if goal_density else {}), **extra}
    specs = []
    for first in range(robots.start, robots.stop, per_process):
        k = min(per_process, robots.stop - first)
        if k == 1:
            specs.append(NodeSpec(f'agent_{first}', 'doc_agents', 'agent', {'robot_id': first, **common},
                                  remappings=(('__ns', f'/robot_{first}'),)))
        else:
            specs.append(NodeSpec(f'agents_{first}-{first + k - 1}', 'doc_agents', 'agent_host',
                                  {'first_robot_id': first, 'count': k, **common}))
    return specs


@dataclass(frozen=True)
class RunGraph:
    """Every node of one run: ``planner`` (None for unplanned policies), ``core`` (monitor, sim_clock, and
    swarm_sim in external dynamics) and ``agent_processes``."""
    planner: NodeSpec | None
    core: tuple
    agent_processes: tuple

    def nodes(self) -> list:
        return [n for n in (self.planner, *self.core, *self.agent_processes) if n is not None]


def run_graph(scenario, scenario_file: Path, out: Path, robots: range, per_process: int,
              start_timeout: float, goal_density=None, simulate: bool = True, show_radio: bool = False) -> RunGraph:
    """The graph `doc-swarm run` starts for ``scenario`` (a validated Scenario written to ``scenario_file``).
    With ``agents.dynamics: external`` the core also holds the swarm_sim, unless ``simulate`` is False
    (the robots, or another simulator, publish odometry and take cmd_vel)."""
    planned = policy_info(scenario.policy).planned
    method = scenario.planner.method
    simulator = (swarm_sim(scenario_file, show_radio),) \
        if simulate and scenario.agents.dynamics == 'external' else ()
    return RunGraph(
        planner=planner(scenario_file, method, save_dir=out) if planned else None,
        core=(monitor(scenario_file, method if planned else 'none', out, scenario.agents.count, start_timeout),
              sim_clock(scenario_file, scenario.agents.count, start_timeout, wait_for_plan=planned), *simulator),
        agent_processes=tuple(agents(scenario_file, robots, per_process, goal_density)))


def launch_graph(scenario_name: str, out: str, agents_per_process: str = 'auto') -> RunGraph:
    """The graph for `ros2 launch doc_swarm doc_swarm.launch.py` (apt installs): the same nodes as
    `doc-swarm run`, all started at once (the sim_clock holds the first tick until the plan is latched)."""
    from doc_msgs_py.scenario_files import load_named_scenario, resolve_scenario_path
    scenario = load_named_scenario(scenario_name)        # ScenarioError names the key before anything starts
    out_dir = Path(out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    goal_density = None
    if policy_info(scenario.policy).goal_samples and scenario.goal is None:
        from doc_planner.static_goal import write_static_goal
        goal_density, _ = write_static_goal(scenario, out_dir)
    per_process = procs.robots_per_process(agents_per_process, scenario.agents.count)
    return run_graph(scenario, resolve_scenario_path(scenario_name), out_dir, range(scenario.agents.count),
                     per_process, start_timeout=None, goal_density=goal_density)
