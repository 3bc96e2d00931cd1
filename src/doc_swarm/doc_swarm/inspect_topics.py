"""`doc-swarm topics list|echo|hz` — a small topic inspector for machines without ros2cli.

Built on rclpy's graph API; messages of the project's topics are decoded through doc_msgs_py, so
what it prints is what the nodes see (and a malformed message is reported, not printed as data).
On an apt install of Jazzy, `ros2 topic list/echo/hz` work on the same topics.
"""
from __future__ import annotations

import json
import time

import numpy as np
import rclpy
from rclpy.qos import QoSProfile

from doc_agents import robot_io
from doc_msgs_py import codecs, topics

GRAPH_QUIET_S = 1.5    # s without a change in the topic set
ALONE_S = 4.0          # s to wait for any other node before listing only our own topics
MAX_WAIT_S = 15.0


def _spec_for(name: str):
    return next((spec for spec in topics.ALL_TOPICS if spec.matches(name)), None)


def summarize(spec, msg) -> dict:
    """A decoded, JSON-friendly view of a message of one of the project's topics."""
    if spec is topics.PLAN:
        plan = codecs.decode_plan(msg)
        return {'version': plan.version, 'frames': len(plan.times), 'nx': plan.nx, 'ny': plan.ny,
                'x': [plan.x_min, plan.x_max], 'y': [plan.y_min, plan.y_max],
                't': [float(plan.times[0]), float(plan.times[-1])],
                'mass': (plan.density.sum(axis=(1, 2)) * plan.cell_area).round(9).tolist()[:3] + ['...']}
    if spec is topics.GOSSIP_CELL:
        m = codecs.decode_kernel_message(msg)
        return {'kind': m.kind, 'sender_id': m.sender_id, 'dest_id': m.dest_id,
                'sender_xy': list(m.sender_xy), 'stamp': m.stamp, 'rows': m.rows.shape[0],
                'ids': np.unique(m.rows[:, 0]).astype(int).tolist()[:20]}
    if spec is topics.AGENT_STATE:
        return codecs.decode_agent_state(msg).__dict__
    if spec in (topics.SCORE, topics.PLANNER_STATUS):
        r = codecs.decode_report(msg)
        return {'name': r.name, 'level': r.level, 'message': r.message, **r.values}
    if spec is topics.CLOCK:
        return {'clock': codecs.decode_clock(msg)}
    if spec is topics.PLAN_CURRENT:
        return {'width': msg.info.width, 'height': msg.info.height, 'resolution': msg.info.resolution,
                'stamp': codecs.time_to_seconds(msg.header.stamp)}
    if spec is topics.ODOM:
        # any frame: echo shows what a robot publishes; the agent's own frame check is its parameter
        return robot_io.decode_odometry(msg, frame=msg.header.frame_id).__dict__ | {'frame': msg.header.frame_id}
    if spec is topics.CMD_VEL:
        return dict(zip(('forward', 'left', 'turn'), robot_io.decode_twist(msg)))
    if spec is topics.MARKERS:
        return {'markers': len(msg.markers), 'namespaces': sorted({m.ns for m in msg.markers})}
    return {'message': str(msg)}


def graph_settled(elapsed: float, quiet_for: float, others_seen: bool, quiet: float = GRAPH_QUIET_S,
                  alone: float = ALONE_S) -> bool:
    """Has discovery settled? The topic set has not changed for ``quiet`` s, and either another
    node is known or ``alone`` s have passed (on a loaded machine the first remote participants can
    take seconds to appear: a fixed 1 s window once listed only this node's own topics)."""
    return quiet_for >= quiet and (others_seen or elapsed >= alone)


def _settled_graph(node, max_wait: float):
    """The graph's topics once discovery settles (:func:`graph_settled`), or after ``max_wait`` s."""
    start = changed = time.monotonic()
    seen = None
    while True:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        current = frozenset(name for name, _ in node.get_topic_names_and_types())
        if current != seen:
            seen, changed = current, now
        others = any(name != node.get_name() for name in node.get_node_names())
        if graph_settled(now - start, now - changed, others) or now - start >= max_wait:
            return node.get_topic_names_and_types()


def cmd_list(node, args) -> int:
    for name, types in sorted(_settled_graph(node, args.wait)):
        spec = _spec_for(name)
        note = '' if spec is None else f'  [{spec.description.split(";")[0]}]'
        print(f'{name}  {", ".join(types)}{note}' if args.verbose else name)
    return 0


def _subscribe(node, name: str, callback):
    spec = _spec_for(name)
    if spec is None:
        raise SystemExit(f'{name}: not a DOC swarm topic (see `doc-swarm topics list -v`)')
    qos = spec.qos if spec.qos.durability == topics.LATCHED.durability else QoSProfile(
        depth=spec.qos.depth, reliability=spec.qos.reliability)
    node.create_subscription(spec.msg_type, name, lambda msg: callback(spec, msg), qos)
    return spec


def cmd_echo(node, args) -> int:
    received = []

    def on_msg(spec, msg):
        try:
            view = summarize(spec, msg)
        except codecs.DecodeError as exc:
            view = {'malformed': str(exc)}
        received.append(view)
        print(json.dumps(view, default=float), flush=True)

    _subscribe(node, args.topic, on_msg)
    limit = 1 if args.once else args.count
    deadline = time.monotonic() + args.timeout if args.timeout > 0 else float('inf')
    while rclpy.ok() and (limit <= 0 or len(received) < limit) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0 if received or limit <= 0 else 1


def cmd_hz(node, args) -> int:
    stamps = []
    _subscribe(node, args.topic, lambda spec, msg: stamps.append(time.monotonic()))
    end = time.monotonic() + args.duration
    while rclpy.ok() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    if len(stamps) < 2:
        print(f'{args.topic}: {len(stamps)} message(s) in {args.duration:g} s')
        return 1
    gaps = np.diff(stamps)
    print(f'{args.topic}: average rate {1.0 / gaps.mean():.3f} Hz over {len(stamps)} messages '
          f'(min {gaps.min():.4f} s, max {gaps.max():.4f} s, std {gaps.std():.4f} s)')
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser('topics', help='inspect the running system (list / echo / hz)')
    tsub = p.add_subparsers(dest='topics_cmd', required=True)
    pl = tsub.add_parser('list', help='topics on the graph')
    pl.add_argument('-v', '--verbose', action='store_true', help='with types and descriptions')
    pl.add_argument('--wait', type=float, default=MAX_WAIT_S,
                    help='at most this long for discovery to settle, s (it returns as soon as it has)')
    pe = tsub.add_parser('echo', help='print decoded messages of a topic')
    pe.add_argument('topic')
    pe.add_argument('--once', action='store_true')
    pe.add_argument('--count', type=int, default=0, help='stop after N messages (0 = forever)')
    pe.add_argument('--timeout', type=float, default=0.0, help='give up after T s (0 = never)')
    ph = tsub.add_parser('hz', help='message rate of a topic')
    ph.add_argument('topic')
    ph.add_argument('--duration', type=float, default=5.0)


def run(args) -> int:
    rclpy.init()
    node = rclpy.create_node('doc_swarm_topics')
    try:
        return {'list': cmd_list, 'echo': cmd_echo, 'hz': cmd_hz}[args.topics_cmd](node, args)
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
