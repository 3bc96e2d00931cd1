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
    finally:
        for node in nodes:
            if before_destroy is not None:
                try:
                    before_destroy(node)
                except Exception:  # the context may already be shut down
                    pass
            node.destroy_node()
        rclpy.try_shutdown()
