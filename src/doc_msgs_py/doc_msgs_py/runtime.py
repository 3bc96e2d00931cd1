"""The one main() of every node executable: init, spin, clean shutdown on Ctrl-C / SIGTERM."""
from __future__ import annotations

import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def spin_nodes(make_nodes, args=None, before_destroy=None) -> None:
    """Create the nodes (``make_nodes()`` returns a node or a list), spin them in one executor until
    shutdown, then call ``before_destroy(node)`` on each (best effort) and destroy them."""
    rclpy.init(args=args)
    made = make_nodes()
    nodes = made if isinstance(made, (list, tuple)) else [made]
    executor = SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A callback (or the wait) that ran into the shutdown of SIGINT/SIGTERM — "publisher's context
        # is invalid" — is part of stopping, not a failure; anything else is.
        if rclpy.ok():
            raise
    finally:
        for node in nodes:
            if before_destroy is not None:
                try:
                    before_destroy(node)
                except Exception:  # the context may already be shut down
                    pass
            node.destroy_node()
        rclpy.try_shutdown()


def take_pending(subscription, callback) -> int:
    """Run ``callback`` on every message already queued on ``subscription``; returns how many.

    rclpy's executor takes one message per ready subscription per wait, so a node busy with one
    /clock tick after another drains a gossip backlog at one message per tick, and what it merges
    before a step then depends on the machine's load. Called before a tick is stepped, this makes
    the step see everything delivered by then.
    """
    taken = 0
    with subscription.handle:
        while (message := subscription.handle.take_message(subscription.msg_type, subscription.raw)) is not None:
            callback(message[0])
            taken += 1
    return taken


def publisher_names(node, topic: str, exclude=()) -> list:
    """Fully qualified names of the nodes publishing ``topic`` (graph API), minus ``exclude``."""
    names = {f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in node.get_publishers_info_by_topic(topic)}
    return sorted(names - set(exclude))


class GuardedClock:
    """A node's /clock input under the clock authority (:class:`doc_msgs_py.clock_guard.ClockGuard`).

    :meth:`accept` returns the message's time when the guard accepts it (the next tick or a
    repetition), else None after counting it (``rejected[reason]``, ``malformed``) and warning —
    naming every /clock publisher other than the sim_clock, since rclpy does not tell which
    publisher sent a message.
    """

    SIM_CLOCK = '/sim_clock'
    WARN_PERIOD_S = 2.0

    def __init__(self, node, tick: float, horizon: float, mode: str):
        from .clock_guard import ClockGuard
        self.node = node
        self.guard = ClockGuard(tick=tick, horizon=horizon, mode=mode)
        self.malformed = 0
        self._last_warning = -float('inf')

    @classmethod
    def for_scenario(cls, node, scenario) -> 'GuardedClock':
        return cls(node, scenario.time.tick, scenario.time.horizon, scenario.sim.mode)

    @property
    def now(self) -> float:
        return self.guard.now

    def counts(self) -> dict:
        """Rejections by reason, plus ``malformed`` (not a valid Time)."""
        out = dict(self.guard.rejected)
        if self.malformed:
            out['malformed'] = self.malformed
        return out

    def accept(self, msg) -> float | None:
        from .codecs import clock_is_malformed, decode_clock
        from .topics import CLOCK
        problem = clock_is_malformed(msg)
        if problem is not None:
            self.malformed += 1
            self.node.get_logger().warn(f'rejected {CLOCK.name}: {problem}', throttle_duration_sec=5.0)
            return None
        t = decode_clock(msg)
        verdict = self.guard.check(t)
        if not verdict.startswith('rejected'):
            return t
        now = time.monotonic()
        if now - self._last_warning < self.WARN_PERIOD_S:
            return None              # a flood: count every message, query the graph and warn every 2 s
        self._last_warning = now
        others = publisher_names(self.node, CLOCK.name, exclude=(self.SIM_CLOCK,))
        source = f'other publishers: {", ".join(others)}' if others else 'no publisher other than the sim_clock seen'
        self.node.get_logger().warn(
            f'rejected {CLOCK.name} t = {t:.9g} s ({verdict.split(":", 1)[1]}; now {self.guard.now:g} s, '
            f'{self.guard.rejected_total} rejected so far; {source}): only the sim_clock moves this run\'s time')
        return None
