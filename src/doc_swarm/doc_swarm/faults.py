"""Fault injection and closed-loop replanning options of `doc-swarm run` (README "Faults").

* ``--kill-agents FRACTION@T``: at sim time T (s) SIGKILL agent *processes* whose robots add up to
  FRACTION of the swarm. Robots packed K per `agent_host` die together (a process is what crashes);
  the processes are chosen so that the number of robots killed is as close as possible to
  max(1, round(FRACTION·N)), never none — fewest processes, then the highest robot ids, on ties — and
  the launcher says
  when packing makes the fraction inexact (use ``--agents-per-process`` to make it exact). The
  monitor then reports them in ``agents_lost``.
* ``--restart-planner T``: at sim time T SIGKILL the planner and start it again. The new planner
  publishes the plan last published (plan.npz, or the newest plan_v<n>.npz of a replan) with its
  version, instead of solving again; agents keep steering on the plan they hold meanwhile.
* ``--gossip-drop P`` / ``--gossip-delay S``: the agents' node parameters ``fault_gossip_drop``
  (fraction of received gossip messages dropped, seeded per node) and ``fault_gossip_delay`` (wall s
  a received message is held before delivery), applied in the gossip receive path.
* ``--replan`` [``--replan-kl BITS``]: the monitor publishes its estimate on /doc/estimate and the
  planner replans the remaining horizon when robots are lost or KL(℘̂‖℘*(t)) exceeds BITS
  (:mod:`doc_planner.replan`).

Hostile input: every plan carries the run's ``planner_id`` (:func:`run_planner_id`); agents and the
monitor given it take no plan without it. Everything done is recorded in report.json under ``faults``.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from doc_planner.replan import DEFAULT_KL_THRESHOLD_BITS


def add_options(p) -> None:
    g = p.add_argument_group('faults and replanning (README "Faults")')
    g.add_argument('--kill-agents', metavar='FRACTION@T',
                   help='SIGKILL agent processes holding that fraction of the robots at sim time T s')
    g.add_argument('--restart-planner', type=float, metavar='T',
                   help='kill the planner at sim time T s and start it again on the last published plan')
    g.add_argument('--gossip-drop', type=float, metavar='P', help='drop this fraction of received gossip')
    g.add_argument('--gossip-delay', type=float, metavar='S', help='hold received gossip S wall s')
    g.add_argument('--replan', action='store_true',
                   help='replan the remaining horizon when robots are lost or KL(p_hat||p*) > --replan-kl')
    g.add_argument('--replan-kl', type=float, default=DEFAULT_KL_THRESHOLD_BITS, metavar='BITS',
                   help=f'KL(p_hat||p*(t)) that triggers a replan (default {DEFAULT_KL_THRESHOLD_BITS:g} bits)')


def parse_kill(text: str) -> tuple:
    """'0.2@14400' → (0.2, 14400.0); ValueError naming the problem."""
    try:
        fraction, at = (float(v) for v in text.split('@'))
    except ValueError:
        raise ValueError(f'--kill-agents: expected FRACTION@T (e.g. 0.2@14400), got {text!r}') from None
    if not 0 < fraction <= 1 or not at >= 0:
        raise ValueError(f'--kill-agents: need 0 < FRACTION <= 1 and T >= 0, got {text!r}')
    return fraction, at


def choose_processes(groups: list, target: int) -> list:
    """Indices of ``groups`` (robot counts per process, in robot-id order) whose counts sum as close
    as possible to ``target`` (at least one process when target ≥ 1); ties: fewest processes, then
    the later processes (highest ids).
    Exact subset sum by dynamic programming over sums (N ≤ a few thousand)."""
    def preference(chosen):                  # fewer processes first, then higher indices
        return len(chosen), sorted(-i for i in chosen)
    best: dict = {0: ()}                      # reachable sum → preferred subset giving it
    for i in range(len(groups)):
        for total, chosen in list(best.items()):
            new, pick = total + int(groups[i]), chosen + (i,)
            if new not in best or preference(pick) < preference(best[new]):
                best[new] = pick
    if target >= 1:
        best.pop(0)                           # a kill was asked for: never choose nothing
    total = min(best, key=lambda s: (abs(s - target), preference(best[s])))
    return sorted(best[total])


def robots_of(spec) -> list:
    """Robot ids of an agent NodeSpec (`agent` or `agent_host`, :func:`doc_swarm.graph.agents`)."""
    p = spec.parameters
    if 'robot_id' in p:
        return [int(p['robot_id'])]
    return list(range(int(p['first_robot_id']), int(p['first_robot_id']) + int(p['count'])))


@dataclass
class Faults:
    """The faults of one run (from the command line) and what was done; ``on_tick`` acts on them."""

    kill: tuple | None = None            # (fraction, t)
    restart_planner_at: float | None = None
    gossip_drop: float | None = None
    gossip_delay: float | None = None
    replan: bool = False
    replan_kl: float = DEFAULT_KL_THRESHOLD_BITS
    done: dict = field(default_factory=dict)
    agent_specs: tuple = ()
    planner_id: int = 0

    @classmethod
    def from_args(cls, args, scenario) -> 'Faults':
        """ValueError (exit 2) for values out of range or a fault a baseline run cannot have."""
        get = lambda name, default=None: getattr(args, name, default)  # noqa: E731
        f = cls(kill=parse_kill(args.kill_agents) if get('kill_agents') else None,
                restart_planner_at=get('restart_planner'), gossip_drop=get('gossip_drop'),
                gossip_delay=get('gossip_delay'), replan=bool(get('replan', False)),
                replan_kl=float(get('replan_kl', DEFAULT_KL_THRESHOLD_BITS)))
        horizon = scenario.time.horizon
        for name, t in (('--kill-agents', f.kill[1] if f.kill else None), ('--restart-planner', f.restart_planner_at)):
            if t is not None and not 0 <= t < horizon:
                raise ValueError(f'{name}: T = {t:g} s is outside the horizon [0, {horizon:g}) s')
        if f.gossip_drop is not None and not 0 <= f.gossip_drop < 1:
            raise ValueError(f'--gossip-drop: need 0 <= P < 1, got {f.gossip_drop:g}')
        if f.gossip_delay is not None and not 0 <= f.gossip_delay <= 60:
            raise ValueError(f'--gossip-delay: need 0 <= S <= 60 wall s, got {f.gossip_delay:g}')
        if not f.replan_kl > 0:
            raise ValueError(f'--replan-kl: need BITS > 0, got {f.replan_kl:g}')
        from doc_msgs_py.policies import policy_info
        if (f.replan or f.restart_planner_at is not None) and not policy_info(scenario.policy).planned:
            raise ValueError(f'--replan / --restart-planner need a planned policy, not {scenario.policy!r}')
        return f

    # ------------------------------------------------------------ node parameters
    def agent_parameters(self) -> dict:
        out = {}
        if self.gossip_drop is not None:
            out['fault_gossip_drop'] = float(self.gossip_drop)
        if self.gossip_delay is not None:
            out['fault_gossip_delay'] = float(self.gossip_delay)
        return out

    def planner_parameters(self) -> dict:
        return {'replan': True, 'replan_kl_threshold': float(self.replan_kl)} if self.replan else {}

    def monitor_parameters(self) -> dict:
        return {'publish_estimate': True} if self.replan else {}

    def apply(self, nodes, planner_id: int = 0):
        """The run's :class:`~doc_swarm.graph.RunGraph` with the fault and replanning parameters added,
        and ``planner_id`` (:func:`run_planner_id`) given to the planner, the monitor and every agent;
        remembers the agent processes (what ``--kill-agents`` chooses from)."""
        from dataclasses import replace
        self.planner_id = int(planner_id)
        ident = {'planner_id': self.planner_id} if planner_id else {}

        def add(spec, extra):
            return spec if spec is None or not extra else replace(spec, parameters={**spec.parameters, **extra})
        core = tuple(add(n, {**self.monitor_parameters(), **ident}) if n.name == 'monitor' else n for n in nodes.core)
        agents = tuple(add(n, {**self.agent_parameters(), **ident}) for n in nodes.agent_processes)
        self.agent_specs = agents
        planner = add(nodes.planner, {**self.planner_parameters(), **ident})
        return replace(nodes, planner=planner, core=core, agent_processes=agents)

    # ------------------------------------------------------------ acting at sim times
    def on_tick(self, launcher, t: float) -> None:
        """Called by the launcher's wait loop with the sim time it has seen (the clock authority's)."""
        if self.kill is not None and 'killed' not in self.done and t >= self.kill[1]:
            self._kill_agents(launcher, t)
        if self.restart_planner_at is not None and 'planner_restarted_at_s' not in self.done \
                and t >= self.restart_planner_at:
            self._restart_planner(launcher, t)

    def _kill_agents(self, launcher, t: float) -> None:
        specs = list(self.agent_specs)
        n = sum(len(robots_of(s)) for s in specs)
        target = max(1, round(self.kill[0] * n))
        chosen = [specs[i] for i in choose_processes([len(robots_of(s)) for s in specs], target)]
        by_name = {p.name: p for p in launcher.procs}
        robots = sorted(r for s in chosen for r in robots_of(s))
        for spec in chosen:
            _kill_group(by_name[spec.name])
        self.done['killed'] = {'at_s': float(t), 'requested_fraction': self.kill[0], 'target_robots': target,
                               'robots': robots, 'processes': [s.name for s in chosen]}
        exact = '' if len(robots) == target else \
            f' (not {target}: robots are packed {len(robots_of(specs[0]))} per process)'
        print(f'fault: t = {t:.0f} s, killed {len(robots)} of {n} robots{exact}: '
              f'{", ".join(s.name for s in chosen)}', file=sys.stderr, flush=True)

    def _restart_planner(self, launcher, t: float) -> None:
        if 'planner' not in launcher.core:          # `doc-swarm agents`: the planner runs elsewhere
            self.done['planner_restarted_at_s'] = None
            print('fault: --restart-planner ignored, this launcher runs no planner', file=sys.stderr, flush=True)
            return
        old = launcher.core.pop('planner')
        _kill_group(old)
        old.popen.wait(timeout=10)
        launcher.procs.remove(old)          # not a lost agent; its log stays in logs/planner.log
        plan_file, version, planned_agents = latest_plan(launcher.out)
        from . import graph
        spec = graph.planner(launcher.scenario_file, launcher.scenario.planner.method, save_dir=launcher.out,
                             plan_file=plan_file, plan_version=version, planner_id=self.planner_id,
                             planned_agents=planned_agents or launcher.scenario.agents.count,
                             **self.planner_parameters())
        launcher.core['planner'] = launcher.start('planner_restarted', spec.command())
        self.done['planner_restarted_at_s'] = float(t)
        self.done['planner_restart'] = {'plan_file': str(plan_file), 'plan_version': version,
                                        'planned_agents': planned_agents}
        print(f'fault: t = {t:.0f} s, killed the planner; restarted it on {plan_file.name} (v{version})',
              file=sys.stderr, flush=True)

    def summary(self, out_dir: Path | None = None) -> dict:
        """report.json's ``faults``: the options, what was done, and the planner's replans (plan_v<n>.json
        in ``out_dir``: when, why, for how many robots, wall s)."""
        out = {k: v for k, v in (('kill_agents', self.kill), ('restart_planner_at_s', self.restart_planner_at),
                                 ('gossip_drop', self.gossip_drop), ('gossip_delay_s', self.gossip_delay))
               if v is not None}
        if self.replan:
            out['replan_kl_threshold_bits'] = self.replan_kl
        out.update(self.done)
        if out_dir is not None and self.replan:
            keys = ('plan_version', 'replanned_at_s', 'reason', 'kl_plan_bits', 'planned_agents', 'wall_s',
                    'J_remaining')
            metas = [json.loads(p.read_text()) for p in Path(out_dir).glob('plan_v*.json')]
            out['replans'] = sorted(({k: m.get(k) for k in keys} for m in metas),
                                    key=lambda m: m['plan_version'] or 0)
        return out


def run_planner_id(scenario_file: Path, domain_id: int) -> int:
    """The run's planner id (plan header ``planner_id``), 1 .. 2⁵²: a hash of the scenario file the
    launcher wrote and the ROS domain, so both launchers of a split swarm (`run` and `agents`, same
    scenario and overrides, same domain) agree without being told. A plan from another run (a second
    planner, a bag of an earlier run played on the domain) carries another id and is rejected. Not
    authentication: any participant can read the id off the latched plan (DDS Security is the tool)."""
    import hashlib
    digest = hashlib.sha256(Path(scenario_file).read_bytes() + f'|{int(domain_id)}'.encode()).digest()
    return int.from_bytes(digest[:7], 'big') % (2 ** 52) + 1


def latest_plan(out: Path) -> tuple:
    """(plan file, its plan_version, the robots it was planned for or None) of the newest plan the
    planner wrote in ``out``: plan_v<n>.npz of the highest n (replans), else plan.npz (version 0)."""
    versions = sorted((int(p.stem.split('_v')[1]), p) for p in Path(out).glob('plan_v*.npz')
                      if p.stem.split('_v')[1].isdigit())
    if not versions:
        return Path(out) / 'plan.npz', 0, None
    version, path = versions[-1]
    meta = path.with_suffix('.json')
    planned = json.loads(meta.read_text()).get('planned_agents') if meta.exists() else None
    return path, version, planned


def _kill_group(proc) -> None:
    try:
        os.killpg(proc.popen.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        proc.popen.wait(timeout=5.0)     # reap it: the process's own exit, not a polling loop
    except subprocess.TimeoutExpired:
        pass
