"""`doc-swarm run` / `agents` options for who moves the robots and on which clock (README "External
dynamics", "Real-time runs"): they override scenario keys (agents.dynamics, sim.mode,
sim.real_time_factor) in the run's scenario copy, which every node reads.

``--dynamics external``  agents read /robot_<i>/odom and publish /robot_<i>/cmd_vel; the launcher also
                         starts the swarm_sim node unless ``--no-swarm-sim`` (your robots or simulator
                         publish odometry and take the commands)
``--clock wall``         the sim_clock free-runs at ``--rate`` × real time (sim.mode free), no lockstep
                         barrier; external agents command on a timer of ``--control-period`` sim s
"""
from __future__ import annotations

from doc_msgs_py.scenario_schema import DYNAMICS, default


def add_options(p) -> None:
    p.add_argument('--dynamics', choices=DYNAMICS,
                   help="override agents.dynamics: embedded (each agent integrates its model) or external "
                        "(odom in, cmd_vel out; the swarm_sim node moves the robots)")
    p.add_argument('--no-swarm-sim', action='store_true',
                   help='external dynamics without the swarm_sim: your robots or simulator publish odom and take cmd_vel')
    p.add_argument('--show-radio', action='store_true', help='swarm_sim: draw radio ranges in /doc/markers')
    p.add_argument('--clock', choices=('lockstep', 'wall'),
                   help='lockstep (sim.mode lockstep) or wall: the sim_clock free-runs at --rate x real time')
    p.add_argument('--rate', type=float, help=f'--clock wall: sim s per wall s (sim.real_time_factor, '
                                              f'default {default("sim.real_time_factor"):g})')
    p.add_argument('--control-period', type=float, default=0.0,
                   help='external agents on wall time: sim s between commands (0: one tick)')


def apply(raw: dict, args) -> None:
    """The options as scenario keys of ``raw`` (the run's copy of the file)."""
    if getattr(args, 'dynamics', None) is not None:
        raw.setdefault('agents', {})['dynamics'] = args.dynamics
    clock = getattr(args, 'clock', None)
    if clock is not None:
        sim = raw.get('sim') or {}
        sim['mode'] = 'free' if clock == 'wall' else 'lockstep'
        raw['sim'] = sim
    if getattr(args, 'rate', None) is not None:
        raw['sim'] = {**(raw.get('sim') or {}), 'real_time_factor': args.rate}


def agent_parameters(args) -> dict:
    """Extra ROS parameters of every agent process."""
    period = getattr(args, 'control_period', 0.0) or 0.0
    return {'control_period': float(period)} if period > 0 else {}
