"""The one main() of every node executable: init, spin, clean shutdown on Ctrl-C / SIGTERM."""
from __future__ import annotations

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
