"""`doc-swarm run SCENARIO ...` — start planner, monitor, sim_clock and the agents, run, report.

Every node is its own process, started through `ros2 run <pkg> <exe> --ros-args ...` when the ros2
CLI exists, else the same executable from the ament index; which nodes, with which parameters, is
:mod:`doc_swarm.graph`. The launcher waits on readiness (the
latched plan, the first tick the sim_clock releases once every agent reports), never on sleeps;
it stops every process group it started on success, failure and Ctrl-C. All nodes start at once;
the agents come up while the planner solves.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import os
import math
import signal
import sys
import time
from pathlib import Path

import yaml

from doc_msgs_py.policies import POLICIES, policy_info
from doc_msgs_py.scenario import parse_scenario

from doc_msgs_py.scenario_files import resolve_scenario_path

from . import faults, graph, procs, run_modes


class RunFailed(RuntimeError):
    pass


def resolved_scenario(args):
    """Scenario file + command-line overrides → (raw dict, validated Scenario). Raises ScenarioError."""
    path = resolve_scenario_path(args.scenario)
    raw = yaml.safe_load(path.read_text())
    raw = copy.deepcopy(raw) if isinstance(raw, dict) else raw
    if isinstance(raw, dict):
        if args.agents is not None:
            raw.setdefault('agents', {})['count'] = args.agents
        if args.policy is not None:
            raw['policy'] = args.policy
        if args.method is not None:
            raw.setdefault('planner', {})['method'] = args.method
        if args.seed is not None:
            raw['seed'] = args.seed
        run_modes.apply(raw, args)          # --dynamics, --clock, --rate
    return raw, parse_scenario(raw, source=str(path))


class Watcher:
    """The launcher's own rclpy node: planner status, clock and scores. The clock goes through the
    clock authority (:class:`doc_msgs_py.clock_guard.ClockGuard`), so a stray /clock publisher
    cannot fake the first tick or the progress."""

    def __init__(self, scenario, name: str = 'doc_swarm_launcher'):
        import rclpy
        from doc_msgs_py import topics
        from doc_msgs_py.clock_guard import ClockGuard
        from doc_msgs_py.codecs import DecodeError, clock_is_malformed, decode_clock, decode_report
        self._rclpy = rclpy
        self.clock_guard = ClockGuard(scenario.time.tick, scenario.time.horizon, scenario.sim.mode)
        # No rclpy signal handlers: cmd_run's own turn SIGINT / SIGTERM into KeyboardInterrupt, which
        # stops every node; rclpy's would shut the context down and end the run in a traceback.
        rclpy.init(signal_handler_options=rclpy.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name)
        self.status = None
        self.clock = 0.0
        self.score = None
        self.latest: dict = {}
        self.final = None

        def on_status(msg):
            try:
                self.status = decode_report(msg)
            except DecodeError:
                pass

        def on_clock(msg):
            if clock_is_malformed(msg) is None and self.clock_guard.check(decode_clock(msg)) == 'advance':
                self.clock = self.clock_guard.now

        def on_score(msg):
            try:
                report = decode_report(msg)
            except DecodeError:
                return
            self.score = report
            self.latest.update(report.values)     # frame-only values (coverage, L) stay shown
            if report.message == 'final':
                self.final = report

        self.node.create_subscription(topics.PLANNER_STATUS.msg_type, topics.PLANNER_STATUS.name, on_status,
                                      topics.PLANNER_STATUS.qos)
        self.node.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name, on_clock, topics.CLOCK.qos)
        self.node.create_subscription(topics.SCORE.msg_type, topics.SCORE.name, on_score, topics.SCORE.qos)

    def spin(self, seconds: float = 0.1) -> None:
        self._rclpy.spin_once(self.node, timeout_sec=seconds)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown()


class Launcher:
    """Starts and watches one run's processes. ``agents_only`` (`doc-swarm agents`): only the agent
    processes of ``args.robots``, against a graph another launcher runs on the same domain."""

    def __init__(self, args, raw: dict, scenario, agents_only: bool = False):
        self.args = args
        self.scenario = scenario
        self.agents_only = agents_only
        self.robots = procs.robot_range(args.robots, scenario.agents.count)
        self.out = Path(args.out).resolve()
        self.out.mkdir(parents=True, exist_ok=True)
        self.scenario_file = self.out / 'scenario.yaml'
        self.scenario_file.write_text(yaml.safe_dump(raw, sort_keys=False))
        domain = args.domain_id
        if domain is None and agents_only:
            if 'ROS_DOMAIN_ID' not in os.environ:
                raise ValueError('needs --domain-id: the run\'s ROS_DOMAIN_ID, printed by `doc-swarm run`')
            domain = int(os.environ['ROS_DOMAIN_ID'])
        if domain is None:
            domain = procs.default_domain_id()
        self.env = procs.isolated_ros_env(domain, self.out / 'logs', own_home=False, discovery=args.discovery.upper())
        os.environ.update({k: self.env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOG_DIR')})
        self.logs = self.out / 'logs'
        self.procs: list = []
        self.core: dict = {}
        self.lost_agents: list = []
        self.watcher = None
        self.recorder = None
        self.faults = faults.Faults.from_args(args, scenario)       # ValueError: exit 2

    def start(self, name: str, command: list) -> procs.ManagedProcess:
        proc = procs.start_process(name, command, self.env, self.logs)
        self.procs.append(proc)
        return proc

    def check_processes(self) -> None:
        for name, proc in self.core.items():
            if proc.poll() is not None:
                raise RunFailed(f'{name} exited with code {proc.poll()}; last log lines:\n{proc.log_tail()}')
        for proc in self.procs:
            if proc.name not in self.core and proc.poll() is not None and proc.name not in self.lost_agents:
                self.lost_agents.append(proc.name)
                print(f'warning: {proc.name} exited with code {proc.poll()}; the run goes on without it',
                      file=sys.stderr)

    def wait(self, predicate, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            self.check_processes()
            if time.monotonic() > deadline:
                raise RunFailed(f'timed out after {timeout:g} s waiting for {what}')
            self.watcher.spin(0.1)

    def run(self) -> dict:
        s, args = self.scenario, self.args
        method = s.planner.method
        share = '' if len(self.robots) == s.agents.count else \
            f' (this launcher: robots {self.robots.start}..{self.robots.stop - 1})'
        print(f'{s.name}: {s.agents.count} agents{share}, policy {s.policy}, '
              f'ROS_DOMAIN_ID={self.env["ROS_DOMAIN_ID"]}, output {self.out}', flush=True)
        self.watcher = Watcher(s, 'doc_swarm_agents_launcher' if self.agents_only else 'doc_swarm_launcher')
        if self.agents_only:
            return self.run_agents()
        if args.record:
            from .recorder import McapRecorder
            self.recorder = McapRecorder(self.watcher.node, self.out / 'run.mcap', include_gossip=args.record_gossip)
        goal_density = self.static_goal() if policy_info(s.policy).goal_samples and s.goal is None else None
        nodes = self.node_graph(goal_density)
        if nodes.planner is not None:
            self.core['planner'] = self.start_node(nodes.planner)
        # Everything starts while the planner solves (process start-up overlaps planning); the sim_clock
        # holds the first tick until the plan is latched (graph.run_graph: wait_for_plan).
        for node in nodes.core:
            self.core[node.name] = self.start_node(node)
        self.start_agents(nodes.agent_processes)
        if nodes.planner is not None:
            print(f'planning ({method}) ...', flush=True)

            def planned():
                st = self.watcher.status
                if st is not None and st.level == 'error':
                    raise RunFailed(f'planner: {st.message}')
                return st is not None and st.message == 'done'
            self.wait(planned, args.plan_timeout, 'the plan')
            print(plan_ready_line(self.watcher.status, self.out), flush=True)
        self.wait(lambda: self.watcher.clock > 0, args.start_timeout, 'every agent to report (first tick)')
        started = time.monotonic()
        self._progress(lambda: self.watcher.final is not None, s.time.horizon, args.run_timeout)
        report = json.loads((self.out / 'report.json').read_text())
        report['launcher_wall_time_s'] = time.monotonic() - started
        report['agent_processes_lost'] = self.lost_agents
        report['faults'] = self.faults.summary(self.out)
        (self.out / 'report.json').write_text(json.dumps(report, indent=2, sort_keys=True) + '\n')
        return report

    def node_graph(self, goal_density: Path | None) -> graph.RunGraph:
        nodes = graph.run_graph(self.scenario, self.scenario_file, self.out, self.robots, self.args.agents_per_process,
                                self.args.start_timeout, goal_density, simulate=not self.args.no_swarm_sim,
                                show_radio=self.args.show_radio)
        extra = run_modes.agent_parameters(self.args)
        nodes = dataclasses.replace(nodes, agent_processes=tuple(
            dataclasses.replace(n, parameters={**n.parameters, **extra}) for n in nodes.agent_processes))
        return self.faults.apply(nodes, faults.run_planner_id(self.scenario_file, int(self.env['ROS_DOMAIN_ID'])))

    def start_node(self, node: graph.NodeSpec) -> procs.ManagedProcess:
        return self.start(node.name, node.command())

    def start_agents(self, agent_processes) -> None:
        for node in agent_processes:
            self.start_node(node)
        print(f'started {len(self.robots)} agents in {len(self.procs) - len(self.core)} processes; '
              f'waiting for them to report ...', flush=True)

    def run_agents(self) -> dict:
        """`doc-swarm agents`: this share of the swarm until the run's monitor reports its final score."""
        s, args = self.scenario, self.args
        goal_density = self.static_goal() if policy_info(s.policy).goal_samples and s.goal is None else None
        self.start_agents(self.node_graph(goal_density).agent_processes)
        self.wait(lambda: self.watcher.clock > 0, args.start_timeout, 'the run\'s first tick (its sim_clock)')
        self._progress(lambda: self.watcher.final is not None, s.time.horizon, args.run_timeout)
        return dict(self.watcher.final.values)

    def static_goal(self) -> Path:
        """Goal density of the goal-sample baselines on a coverage scenario (seed 8.3), computed once
        here so the agents need not: DIR/goal_density.npz, handed to them as a parameter."""
        from doc_planner.static_goal import describe, write_static_goal
        print('computing the static goal density of the baseline (min of L at T_f, seed 8.3) ...', flush=True)
        path, summary = write_static_goal(self.scenario, self.out)
        print(describe(summary), flush=True)
        return path

    def _progress(self, done, horizon: float, timeout: float) -> None:
        """tqdm bar in sim time on a terminal; otherwise a line every 10 % of the horizon (logs, CI)."""
        bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm
            bar = tqdm(total=horizon, unit='sim s', desc='sim', bar_format='{l_bar}{bar}| {n:.0f}/{total:.0f} s {postfix}')
        next_line = [0.1]

        def live() -> str:
            return progress_fields(self.watcher.latest)

        def tick():
            if bar is not None:
                bar.update(self.watcher.clock - bar.n)
                bar.set_postfix_str(live())
            elif self.watcher.clock >= next_line[0] * horizon:
                print(f'  t = {self.watcher.clock:.0f} / {horizon:.0f} s  {live()}', flush=True)
                next_line[0] += 0.1
            self.faults.on_tick(self, self.watcher.clock)
            return done()
        try:
            self.wait(tick, timeout, 'the end of the horizon')
        finally:
            if bar is not None:
                bar.close()

    def stop(self) -> None:
        procs.stop_processes(self.procs)
        if self.recorder is not None:
            self.recorder.close()
        if self.watcher is not None:
            self.watcher.close()


def plan_ready_line(status, out: Path) -> str:
    """'plan ready: J ...', with the planner's warnings (final status at level warn): an infeasible
    plan or one stopped at its iteration limit is said so, never passed off as converged."""
    v = status.values
    line = f'plan ready: J = {v.get("J", float("nan")):.6g}, {int(v.get("iterations", 0))} iterations'
    if status.level == 'warn':
        if v.get('stopped_at_iteration_limit'):
            line += ' - WARNING: stopped at the iteration limit'
        if v.get('feasible', 1) == 0:
            line += (f' - WARNING: INFEASIBLE (frames up to {v.get("fv_residual_max", float("nan")):.3g} L1 '
                     'from the FV propagation of its control)')
        line += f' (see {out / "plan.json"})'
    return line


def progress_fields(scores: dict) -> str:
    """The live part of the progress line: only the scores this run has (no "cov nan" on navigation)."""
    shown = [('KL', 'kl_goal', '.3g'), ('cov', 'coverage', '.3g'), ('J', 'cost_J', '.4g'),
             ('trapped', 'robots_trapped', '.0f'), ('agents', 'agents_heard', '.0f')]
    return '  '.join(f'{label} {scores[key]:{fmt}}' for label, key, fmt in shown
                     if isinstance(scores.get(key), (int, float)) and math.isfinite(scores[key]))


def print_score_table(report: dict) -> None:
    rows = [('scenario', report.get('scenario')), ('policy', report.get('policy')), ('agents', report.get('agents')),
            ('KL(p_hat||g) initial', report.get('kl_goal_initial')), ('KL(p_hat||g) final', report.get('kl_goal_final')),
            ('KL(p_hat||p*) mean', report.get('kl_plan_mean')), ('cost J', report.get('cost_J')),
            ('coverage P_s mean', report.get('coverage_mean')),
            ('track detections', f'{report.get("track_detections")} / {report.get("track_targets")}'
                                 if report.get('track_targets') else None),
            ('obstacle violations', report.get('obstacle_violations')), ('agents lost', report.get('agents_lost')),
            ('sim time s', report.get('sim_time_s')), ('wall time s', report.get('wall_time_s'))]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        text = 'n/a' if value is None else f'{value:.4g}' if isinstance(value, float) else str(value)
        print(f'  {key:<{width}}  {text}')


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def cmd_run(args, agents_only: bool = False) -> int:
    command = 'agents' if agents_only else 'run'
    raw, scenario = resolved_scenario(args)        # ScenarioError → exit 2 before anything starts
    try:
        args.agents_per_process = procs.robots_per_process(args.agents_per_process, scenario.agents.count)
        launcher = Launcher(args, raw, scenario, agents_only)
    except ValueError as exc:
        print(f'doc-swarm {command}: {exc}', file=sys.stderr)
        return 2
    # Also when SIGINT arrives ignored (a background job of a script): Python then installs no
    # KeyboardInterrupt of its own, and an interrupt must still stop every node.
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        report = launcher.run()
    except RunFailed as exc:
        print(f'doc-swarm {command}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'doc-swarm {command}: interrupted, stopping every node', file=sys.stderr)
        return 130
    finally:
        launcher.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if agents_only:
        print(f'{scenario.name}: the run finished; robots {launcher.robots.start}..{launcher.robots.stop - 1} '
              f'stopped (its report is written by the launcher that runs the monitor)')
        return 0
    from .report_plots import render_run_plots
    pngs = render_run_plots(launcher.out)
    print(f'{scenario.name}: run complete, report {launcher.out / "report.json"}')
    print_score_table(report)
    for png in pngs:
        print(f'  plot {png}')
    return 0


def _add_options(p) -> None:
    """Options of `run` and `agents`: both launchers of a split swarm must agree on the scenario ones."""
    p.add_argument('scenario')
    p.add_argument('--robots', metavar='FIRST:LAST',
                   help='start only these robots (both included); the rest by `doc-swarm agents` elsewhere')
    p.add_argument('--discovery', choices=('localhost', 'subnet'), default='localhost',
                   help='ROS_AUTOMATIC_DISCOVERY_RANGE: subnet for a swarm split across machines')
    p.add_argument('--agents', type=int, help='override agents.count')
    p.add_argument('--policy', choices=POLICIES, help='; '.join(f'{n}: {policy_info(n).description}' for n in POLICIES))
    p.add_argument('--method', choices=('indirect', 'direct'))
    p.add_argument('--seed', type=int)
    p.add_argument('--agents-per-process', default='auto',
                   help="robot nodes hosted per process (one executor each): an integer (1 = one process per "
                        "robot) or 'auto' (default: the swarm spread over one process per core)")
    p.add_argument('--out', default='runs/latest', help='output directory (report.json, PNGs, logs/)')
    p.add_argument('--record', action='store_true', help='record the run to DIR/run.mcap (Foxglove, ros2 bag)')
    p.add_argument('--record-gossip', action='store_true', help='include gossip traffic in the recording')
    p.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID to use (default: an isolated one)')
    p.add_argument('--plan-timeout', type=float, default=1800.0, help='wall s to wait for the plan')
    p.add_argument('--start-timeout', type=float, default=300.0,
                   help='wall s to wait for all agents (the sim_clock and the monitor wait as long)')
    p.add_argument('--run-timeout', type=float, default=7200.0, help='wall s for the whole horizon')
    run_modes.add_options(p)
    faults.add_options(p)


def add_parser(sub) -> None:
    p = sub.add_parser('run', help='run a scenario with real nodes (planner, monitor, sim_clock, agents)')
    _add_options(p)
    p.set_defaults(func=cmd_run)
    p = sub.add_parser('agents', help="start a share of a swarm's agent nodes against a run launched elsewhere")
    _add_options(p)
    p.set_defaults(func=lambda args: cmd_run(args, agents_only=True))
