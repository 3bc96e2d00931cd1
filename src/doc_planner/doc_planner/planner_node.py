"""Planner node: solves the DOC problem of a scenario and publishes ℘* latched on /doc/plan.

Parameters
----------
scenario : str      scenario file or shipped name (required unless plan_file is set)
plan_file : str     publish this plan.npz (from `doc-swarm plan`) instead of solving
method : str        'indirect' | 'direct' | '' (the scenario's planner.method)
plan_version : int  version stamped on the plan (agents switch to a newer version cleanly)
save_dir : str      also write plan.npz / plan.json there (the launcher's run directory)

Publishes the plan's control field u*(x, t) on /doc/plan/velocity (latched, same plan_version) for
agents that feed it forward. Publishes /doc/planner/status (latched) while solving and when done or failed; a planning failure
is reported there with its reason and logged, the node keeps running. The final 'done' status is level
WARN when the plan is infeasible or the optimiser stopped at its iteration limit (values ``feasible``,
``stopped_at_iteration_limit``; the reasons are logged and in plan.json ``warnings``). /doc/plan/current carries
the frame nearest the sim time for rviz/Foxglove.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor

from doc_msgs_py import topics
from doc_msgs_py.runtime import spin_nodes
from doc_msgs_py.codecs import (KeyValueReport, clock_is_malformed, decode_clock, encode_plan,
                                encode_plan_frame_grid, encode_plan_velocity, encode_report)
from doc_planner.plan_io import arrays_to_density_plan, arrays_to_plan_velocity, load_plan_arrays, save_plan


class PlannerNode(Node):
    def __init__(self):
        super().__init__('planner')
        describe = lambda text: ParameterDescriptor(description=text)  # noqa: E731
        self.declare_parameter('scenario', '', describe('scenario file or shipped scenario name'))
        self.declare_parameter('plan_file', '', describe('publish this plan.npz instead of solving'))
        self.declare_parameter('method', '', describe("'indirect', 'direct' or '' for the scenario's"))
        self.declare_parameter('plan_version', 0, describe('version stamped on the published plan'))
        self.declare_parameter('save_dir', '', describe('also write plan.npz and plan.json here'))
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
            if self.get_parameter('save_dir').value:
                save_plan(self.get_parameter('save_dir').value, arrays, summary)
            plan = arrays_to_density_plan(arrays, version=version)
            # velocity first: an agent that feeds it forward adopts the plan once it holds both
            self._velocity_pub.publish(encode_plan_velocity(arrays_to_plan_velocity(arrays, version=version)))
            self._plan_pub.publish(encode_plan(plan))
        except Exception as exc:  # a failed plan is a status, not a crash
            self.get_logger().error(f'planning failed: {exc}')
            self._status('error', f'failed: {exc}')
            return
        self._plan = plan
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

    def _solve(self):
        from doc_planner.planning import solve_scenario
        from doc_msgs_py.scenario_files import load_named_scenario
        name = self.get_parameter('scenario').value
        if not name:
            raise ValueError("parameter 'scenario' (or 'plan_file') is required")
        scenario = load_named_scenario(name)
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
