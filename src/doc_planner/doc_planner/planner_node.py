"""Planner node: solves the DOC problem of a scenario and publishes ℘* latched on /doc/plan.

Parameters
----------
scenario : str      scenario file or shipped name (required unless plan_file is set)
plan_file : str     publish this plan.npz (from `doc-swarm plan`) instead of solving
method : str        'indirect' | 'direct' | '' (the scenario's planner.method)
plan_version : int  version stamped on the plan (agents switch to a newer version cleanly)
planner_id : int    the run's planner id stamped in the plan header (agents and the monitor given the same id
                    take plans with it only; 0: unnamed, README "Faults")
save_dir : str      also write plan.npz / plan.json there (the launcher's run directory; replans as plan_v<n>)
replan : bool       closed-loop replanning (beyond the seed, off by default): listen to /doc/estimate and
                    replan the remaining horizon when robots are lost or KL(℘̂‖℘*(t)) > replan_kl_threshold
                    (:mod:`doc_planner.replan`; the trigger rule is there, this node only wires topics)
replan_kl_threshold : float  bits (default doc_planner.replan.DEFAULT_KL_THRESHOLD_BITS)
planned_agents : int  robots the published plan was made for (0: agents.count; a restarted planner's plan_v<n>)

Publishes the plan's control field u*(x, t) on /doc/plan/velocity (latched, same plan_version) for
agents that feed it forward. Publishes /doc/planner/status (latched) while solving and when done or
failed (and 'replanned' after each replan); a planning failure is reported there with its reason and
logged, the node keeps running. The final 'done' status is level
WARN when the plan is infeasible or the optimiser stopped at its iteration limit (values ``feasible``,
``stopped_at_iteration_limit``; the reasons are logged and in plan.json ``warnings``). /doc/plan/current carries
the frame nearest the sim time for rviz/Foxglove.
"""
from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor

from doc_msgs_py import topics
from doc_msgs_py.runtime import spin_nodes
from doc_msgs_py.codecs import (DecodeError, KeyValueReport, clock_is_malformed, decode_clock,
                                decode_density_estimate, encode_plan, encode_plan_frame_grid,
                                encode_plan_velocity, encode_report)
from doc_planner.plan_io import arrays_to_density_plan, arrays_to_plan_velocity, load_plan_arrays, save_plan
from doc_planner.replan import DEFAULT_KL_THRESHOLD_BITS


class Replanner:
    """The planner node's closed loop (``replan``): /doc/estimate in, a new plan version out. The rule
    and the problem are :mod:`doc_planner.replan`'s; this only decodes, keeps the state and publishes.
    One replan at a time, solved in a worker thread; estimates arriving meanwhile are only checked."""

    def __init__(self, node):
        from doc_planner.replan import ReplanRule
        self.node = node
        self.rule = ReplanRule(kl_threshold=float(node.get_parameter('replan_kl_threshold').value))
        self.scenario = node.load_scenario()
        self.planned_for = int(node.get_parameter('planned_agents').value) or self.scenario.agents.count
        self.arrays = None
        self.version = None
        self.field = None
        self.last_replan = None
        self.rejected = 0
        self.replans: list = []
        self._busy = threading.Lock()

    def start(self, arrays: dict, version: int) -> None:
        from doc_planner.plan_field import PlanField
        self.arrays, self.version = arrays, int(version)
        self.field = PlanField(arrays['t'], arrays['x'], arrays['y'], arrays['density'], version=self.version)

    def on_estimate(self, msg) -> None:
        from doc_planner.replan import plan_kl, replan_reason
        try:
            est = decode_density_estimate(msg)
        except DecodeError as exc:
            self._reject(f'malformed: {exc}')
            return
        if self.field is None or self._busy.locked():
            return
        a = self.arrays
        if est.density.shape != a['density'].shape[1:] or est.t > a['t'][-1]:
            self._reject(f'grid {est.density.shape} or t = {est.t:g} s not the plan\'s')
            return
        area = (a['x'][1] - a['x'][0]) * (a['y'][1] - a['y'][0])
        kl = plan_kl(est.density, self.field.frame(est.t), area)
        reason = replan_reason(est.t, kl, est.agents_alive, self.planned_for, a['t'], self.last_replan, self.rule)
        if reason is None:
            return
        self.last_replan = est.t
        self._busy.acquire()
        threading.Thread(target=self._replan, args=(est, kl, reason), daemon=True).start()

    def _reject(self, why: str) -> None:
        self.rejected += 1
        self.node.get_logger().warn(f'rejected /doc/estimate ({why}; {self.rejected} so far)',
                                    throttle_duration_sec=5.0)

    def _replan(self, est, kl: float, reason: str) -> None:
        from doc_planner.replan import replan
        log = self.node.get_logger()
        started = time.monotonic()
        try:
            log.info(f'replanning at t = {est.t:g} s ({reason}: KL(p_hat||p*) = {kl:.3g} bits, '
                     f'{est.agents_alive} robots alive, plan made for {self.planned_for})')
            arrays, summary = replan(self.scenario, self.arrays, est.t, est.density, est.agents_alive,
                                     self.scenario.planner.method)
            version = self.version + 1
            summary.update(reason=reason, kl_plan_bits=kl, plan_version=version, replaced_version=self.version,
                           wall_s=time.monotonic() - started)
            if self.node.get_parameter('save_dir').value:
                save_plan_as(self.node.get_parameter('save_dir').value, f'plan_v{version}', arrays, summary)
            self.node.publish_plan(arrays, version)
            self.planned_for = est.agents_alive
            self.start(arrays, version)
            self.replans.append(summary)
            log.info(f'published plan v{version} (replanned from t = {est.t:g} s in {summary["wall_s"]:.1f} s '
                     f'wall, J of the remaining horizon {summary["J_remaining"]:.6g})')
            self.node.status_replanned(version, summary)
        except Exception as exc:  # a failed replan keeps the current plan
            log.error(f'replan at t = {est.t:g} s failed: {exc}; keeping plan v{self.version}')
        finally:
            self._busy.release()


def save_plan_as(out_dir, stem: str, arrays: dict, summary: dict) -> None:
    """plan.npz/plan.json under another name (plan_v<n>.*), through :func:`plan_io.save_plan`."""
    import shutil
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        save_plan(tmp, arrays, summary)
        for suffix in ('.npz', '.json'):
            shutil.move(str(Path(tmp) / f'plan{suffix}'), str(Path(out_dir) / f'{stem}{suffix}'))


class PlannerNode(Node):
    def __init__(self):
        super().__init__('planner')
        describe = lambda text: ParameterDescriptor(description=text)  # noqa: E731
        self.declare_parameter('scenario', '', describe('scenario file or shipped scenario name'))
        self.declare_parameter('plan_file', '', describe('publish this plan.npz instead of solving'))
        self.declare_parameter('method', '', describe("'indirect', 'direct' or '' for the scenario's"))
        self.declare_parameter('plan_version', 0, describe('version stamped on the published plan'))
        self.declare_parameter('planner_id', 0, describe("the run's planner id stamped in the plan header"))
        self.declare_parameter('save_dir', '', describe('also write plan.npz and plan.json here'))
        self.declare_parameter('replan', False, describe('replan from /doc/estimate (robots lost, KL above threshold)'))
        self.declare_parameter('replan_kl_threshold', DEFAULT_KL_THRESHOLD_BITS,
                               describe('KL(p_hat||p*(t)) in bits above which a replan is due'))
        self.declare_parameter('planned_agents', 0, describe('robots the plan was made for (0: agents.count)'))
        self._plan_pub = self.create_publisher(topics.PLAN.msg_type, topics.PLAN.name, topics.PLAN.qos)
        self._velocity_pub = self.create_publisher(topics.PLAN_VELOCITY.msg_type, topics.PLAN_VELOCITY.name,
                                                   topics.PLAN_VELOCITY.qos)
        self._status_pub = self.create_publisher(topics.PLANNER_STATUS.msg_type, topics.PLANNER_STATUS.name,
                                                 topics.PLANNER_STATUS.qos)
        self._frame_pub = self.create_publisher(topics.PLAN_CURRENT.msg_type, topics.PLAN_CURRENT.name,
                                                topics.PLAN_CURRENT.qos)
        self.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name, self._on_clock, topics.CLOCK.qos)
        self._plan = None
        self._frame_index = -1
        self.clock_rejected = 0
        self._replanner = None
        if self.get_parameter('replan').value:
            self._replanner = Replanner(self)
            self.create_subscription(topics.ESTIMATE.msg_type, topics.ESTIMATE.name, self._replanner.on_estimate,
                                     topics.ESTIMATE.qos)
        self._started = time.monotonic()
        self._worker = threading.Thread(target=self._produce_plan, daemon=True)
        self._worker.start()

    def _status(self, level: str, state: str, **values) -> None:
        values.setdefault('elapsed_s', time.monotonic() - self._started)
        self._status_pub.publish(encode_report(KeyValueReport('planner', values, level, state)))

    def _produce_plan(self) -> None:
        version = self.get_parameter('plan_version').value
        plan_file = self.get_parameter('plan_file').value
        try:
            if plan_file:
                arrays = load_plan_arrays(plan_file)
                summary = {}
            else:
                arrays, summary = self._solve()
            if self.get_parameter('save_dir').value and not plan_file:     # a plan_file is saved already
                save_plan(self.get_parameter('save_dir').value, arrays, summary)
            plan = self.publish_plan(arrays, version)
        except Exception as exc:  # a failed plan is a status, not a crash
            self.get_logger().error(f'planning failed: {exc}')
            self._status('error', f'failed: {exc}')
            return
        if self._replanner is not None:
            self._replanner.start(arrays, version)
        self.get_logger().info(f'published plan v{version}: {plan.density.shape[0]} frames of '
                               f'{plan.ny}x{plan.nx}' + (f', J = {summary["J"]:.6g}' if 'J' in summary else ''))
        numbers = {k: float(summary[k]) for k in ('J', 'iterations', 'grad_norm', 'runtime_s', 'fv_mismatch_max',
                                                  'fv_residual_max', 'feasible', 'stopped_at_iteration_limit')
                   if k in summary}
        warnings = summary.get('warnings', [])
        for line in warnings:
            self.get_logger().warning(f'plan v{version}: {line}')
        # The message stays 'done' (the launcher waits for exactly that); level WARN and the flags
        # feasible / stopped_at_iteration_limit (1 or 0) carry the outcome, plan.json the reasons.
        self._status('warn' if warnings else 'ok', 'done', version=version, **numbers)
        self._frame_pub.publish(encode_plan_frame_grid(plan, 0, stamp=float(plan.times[0])))

    def publish_plan(self, arrays: dict, version: int):
        """Publish plan arrays (SI) as plan ``version``: velocity first (an agent that feeds it forward
        adopts the plan once it holds both halves), then the density; returns the DensityPlan."""
        planner_id = int(self.get_parameter('planner_id').value)
        plan = dataclasses.replace(arrays_to_density_plan(arrays, version=version), planner_id=planner_id)
        velocity = dataclasses.replace(arrays_to_plan_velocity(arrays, version=version), planner_id=planner_id)
        self._velocity_pub.publish(encode_plan_velocity(velocity))
        self._plan_pub.publish(encode_plan(plan))
        self._plan = plan
        return plan

    def load_scenario(self):
        from doc_msgs_py.scenario_files import load_named_scenario
        name = self.get_parameter('scenario').value
        if not name:
            raise ValueError("parameter 'scenario' (or 'plan_file') is required")
        return load_named_scenario(name)

    def status_replanned(self, version: int, summary: dict) -> None:
        self._status('ok', 'replanned', version=version, replans=len(self._replanner.replans),
                     replanned_at_s=summary['replanned_at_s'], planned_agents=summary['planned_agents'],
                     J_remaining=summary['J_remaining'])

    def _solve(self):
        from doc_planner.planning import solve_scenario
        scenario = self.load_scenario()
        method = self.get_parameter('method').value or scenario.planner.method

        def progress(iteration, J):
            self._status('ok', 'solving', iteration=iteration, J=J)

        self._status('ok', 'solving', iteration=0)
        return solve_scenario(scenario, method=method, callback=progress)

    def _on_clock(self, msg) -> None:
        """Only picks the frame shown on /doc/plan/current: a malformed time or one outside the plan's
        [t_0, t_K] (a stray publisher's) is ignored and counted, never acted on."""
        if self._plan is None:
            return
        t = None if clock_is_malformed(msg) is not None else decode_clock(msg)
        times = self._plan.times
        if t is None or not times[0] <= t <= times[-1]:
            self.clock_rejected += 1
            self.get_logger().warn(f'ignored a /clock message outside the plan ({self.clock_rejected} so far)',
                                   throttle_duration_sec=5.0)
            return
        k = int(np.argmin(np.abs(times - t)))
        if k != self._frame_index:
            self._frame_index = k
            self._frame_pub.publish(encode_plan_frame_grid(self._plan, k, stamp=t))


def main(args=None):
    spin_nodes(PlannerNode, args)


if __name__ == '__main__':
    main()
