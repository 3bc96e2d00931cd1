"""The one registry of DOC swarm topics: every name paired with its message type and QoS.

Nodes, the launcher, the inspector and the README's topic table all read this module; nothing
else spells a topic name or builds a QoS profile. Units on every topic are SI (REP-103).
"""
from __future__ import annotations

import fnmatch
import re
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

# Latched: late joiners (agents started after the planner, `ros2 topic echo`) still get the value.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Streams that a lockstep barrier waits on must not drop samples.
RELIABLE_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
# Gossip tolerates loss by design; a deeper queue absorbs a round's burst of pushes and replies.
GOSSIP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class TopicSpec:
    """A topic of the system. ``name`` may be a template with ``{robot_id}`` or ``{cx}``/``{cy}``."""

    name: str
    msg_type: type
    qos: QoSProfile
    publisher: str
    subscribers: str
    description: str

    def resolve(self, **fields) -> str:
        return self.name.format(**fields)

    @property
    def relative_name(self) -> str:
        """A robot topic's name inside the robot's namespace (``/robot_{robot_id}/odom`` → ``odom``),
        what its node uses so that ``--ros-args -r`` or a namespace remaps it the ROS way."""
        prefix = '/robot_{robot_id}/'
        if not self.name.startswith(prefix):
            raise ValueError(f'{self.name} is not a topic in a robot namespace')
        return self.name[len(prefix):]

    def matches(self, topic: str) -> bool:
        """Does a concrete topic name belong to this (possibly templated) spec?"""
        return fnmatch.fnmatchcase(topic, re.sub(r'\{[a-z_]+\}', '*', self.name))

    def new_topics(self, node, known: set) -> list:
        """Topics of this spec on the node's graph that are not in ``known`` (which is updated)."""
        found = sorted(name for name, _ in node.get_topic_names_and_types()
                       if name not in known and self.matches(name))
        known.update(found)
        return found

    @property
    def type_name(self) -> str:
        module = self.msg_type.__module__.split('.')[0]
        return f'{module}/{self.msg_type.__name__}'


PLAN = TopicSpec('/doc/plan', Float64MultiArray, LATCHED, 'planner', 'agents, monitor, launcher',
                 'optimal density plan ℘*(x, t_k), k = 0..K; dims (t, y, x), header with grid and '
                 'times (see doc_msgs_py.codecs.encode_plan); 1/m², s, m')
PLAN_VELOCITY = TopicSpec('/doc/plan/velocity', Float64MultiArray, LATCHED, 'planner',
                          'agents with control.feedforward',
                          "the planner's control u*(x, t) of the plan of the same plan_version, per plan "
                          'interval; dims (interval, component, y, x), the plan\'s header '
                          '(see doc_msgs_py.codecs.encode_plan_velocity); m/s, currents excluded')
PLAN_CURRENT = TopicSpec('/doc/plan/current', OccupancyGrid, LATCHED, 'planner', 'rviz, Foxglove',
                         'plan frame nearest the current time, scaled 0..100, for visualisation')
PLANNER_STATUS = TopicSpec('/doc/planner/status', DiagnosticArray, LATCHED, 'planner', 'launcher',
                           'solver progress and outcome: state, iteration, J, gradient norm, reason')
CLOCK = TopicSpec('/clock', Clock, RELIABLE_STREAM, 'sim_clock', 'all nodes',
                  'simulation time, advanced in ticks (lockstep or free-run)')
AGENT_STATE = TopicSpec('/robot_{robot_id}/state', Odometry, RELIABLE_STREAM, 'agent',
                        'monitor, sim_clock',
                        'pose (m, rad as quaternion) in frame map and twist (m/s, rad/s) in the body frame '
                        '`robot_{robot_id}/base_link` (linear.y ≠ 0 when a current carries the robot '
                        'sideways), stamped with the sim tick it completes')
GOSSIP_CELL = TopicSpec('/doc/gossip/cell_{cx}_{cy}', Float64MultiArray, GOSSIP, 'agent',
                        'agents in the 3×3 neighbouring cells',
                        'kernel rows ⟨id, stamp, x, y, θ, v⟩ (beacon, push, reply); neighbourhood topic '
                        'of cell side = comm radius (index −k written mk), so deliveries scale with '
                        'neighbours, not N²')
SCORE = TopicSpec('/doc/score', DiagnosticArray, RELIABLE_STREAM, 'monitor', 'launcher, anyone',
                  'per-tick scores: KL to goal and plan, L(t), running J, coverage, violations, '
                  'agents heard/lost, message counters')

AGENT_STATS = TopicSpec('/doc/agent_stats', DiagnosticArray, GOSSIP, 'agent', 'monitor',
                        'per-robot message counters (gossip sent/received/accepted/dropped by reason, '
                        'malformed), every few ticks and at shutdown; status name robot_<i>')
ESTIMATE = TopicSpec('/doc/estimate', Float64MultiArray, RELIABLE_STREAM, 'monitor', 'planner with replan',
                     "the monitor's ℘̂ of the robots heard at each scored tick on the plan grid, and how many "
                     'are alive/lost; dims (y, x), header t, counts, grid (see doc_msgs_py.codecs.'
                     'encode_density_estimate); 1/m², s, m')
ODOM = TopicSpec('/robot_{robot_id}/odom', Odometry, RELIABLE_STREAM, 'swarm_sim or the robot',
                 'agent (agents.dynamics external)',
                 'measured pose (m, rad) in frame map (agent parameter odom_frame) and body-frame twist '
                 '(m/s, rad/s); lockstep: stamped with the sim tick it is the state of; the agent uses the '
                 'relative name `odom` (remappable)')
CMD_VEL = TopicSpec('/robot_{robot_id}/cmd_vel', Twist, RELIABLE_STREAM, 'agent (agents.dynamics external)',
                    'swarm_sim or the robot',
                    'velocity command in the body frame: unicycle linear.x m/s + angular.z rad/s, single '
                    'integrator linear.x/y m/s; held until the next; once per tick (lockstep) or control '
                    'period; relative name `cmd_vel`')
MARKERS = TopicSpec('/doc/markers', MarkerArray, RELIABLE_STREAM, 'swarm_sim', 'rviz, Foxglove',
                    'robots as arrows (namespace robots, id = robot id) in frame map, radio ranges as '
                    'circles (namespace radio) with parameter show_radio; every tick')

def gossip_cell_topic(cx: int, cy: int) -> str:
    """Name of the neighbourhood topic of cell (cx, cy); topic names can't hold '-', so −3 is 'm3'."""
    def index(v: int) -> str:
        return f'm{-v}' if v < 0 else str(v)
    return GOSSIP_CELL.resolve(cx=index(int(cx)), cy=index(int(cy)))


ALL_TOPICS = (PLAN, PLAN_VELOCITY, PLAN_CURRENT, PLANNER_STATUS, CLOCK, AGENT_STATE, GOSSIP_CELL, AGENT_STATS, SCORE,
              ESTIMATE, ODOM, CMD_VEL, MARKERS)


def topic_table_markdown() -> str:
    """The README's topic table, generated from this registry."""
    def qos_text(q: QoSProfile) -> str:
        rel = 'reliable' if q.reliability == ReliabilityPolicy.RELIABLE else 'best effort'
        dur = 'transient_local' if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else 'volatile'
        return f'{rel}, {dur}, depth {q.depth}'
    lines = ['| topic | type | QoS | from → to | content |', '|---|---|---|---|---|']
    for spec in ALL_TOPICS:
        lines.append(f'| `{spec.name}` | {spec.type_name} | {qos_text(spec.qos)} | '
                     f'{spec.publisher} → {spec.subscribers} | {spec.description} |')
    return '\n'.join(lines)
