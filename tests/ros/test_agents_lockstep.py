"""Ten real agent processes, a latched hand-made plan and the sim_clock in lockstep on an isolated
domain: every agent's kernel set comes to cover all ten robots (through range-limited, multi-hop
gossip) and the swarm moves into the plan."""
import numpy as np
import pytest
import yaml

from doc_msgs_py import codecs, topics
from doc_planner.plan_io import save_plan
from doc_swarm import graph
from tests.conftest import spin_until

pytestmark = pytest.mark.ros

N = 10
TARGET_KM, SIGMA_KM = np.array([2.6, 2.6]), 0.35
SCENARIO = {
    'name': 'ten_agents', 'units': {'length': 'km', 'time': 'h'},
    'workspace': {'x': [0, 4], 'y': [0, 4]}, 'grid': {'nx': 20, 'ny': 20},
    'time': {'horizon': 1.0, 'plan_dt': 0.25, 'control_dt': 0.000833, 'tick': 0.025},   # 40 ticks
    'agents': {'count': N, 'model': 'unicycle', 'speed': 1.5, 'comm_radius': 0.7, 'kde_bandwidth': 0.3,
               'lookahead': 0.025},
    'initial': {'gmm': [{'weight': 1.0, 'mean': [1.2, 1.2], 'cov': [[0.12, 0], [0, 0.12]]}]},
    'goal': {'gmm': [{'weight': 1.0, 'mean': TARGET_KM.tolist(), 'cov': [[0.12, 0], [0, 0.12]]}]},
    'objective': {'type': 'navigation', 'weights': {'kl': 1.0}},
    'control': {'attraction': 'functional', 'support_pull': 1.0},
    'sim': {'mode': 'lockstep', 'stale_timeout': 20.0},
    'seed': 3,
}


def _plan(tmp_path):
    """A static Gaussian blob at the target for every frame (SI)."""
    x = (np.arange(20) + 0.5) * 200.0
    xx, yy = np.meshgrid(x, x)
    blob = np.exp(-((xx - TARGET_KM[0] * 1e3) ** 2 + (yy - TARGET_KM[1] * 1e3) ** 2) / (2 * (SIGMA_KM * 1e3) ** 2))
    blob /= blob.sum() * 200.0 * 200.0
    save_plan(tmp_path, {'t': np.linspace(0, 3600.0, 5), 'x': x, 'y': x, 'density': np.repeat(blob[None], 5, 0),
                         'velocity': np.zeros((4, 2, 20, 20)), 'obstacle_mask': np.zeros((20, 20), bool)}, {})
    return tmp_path / 'plan.npz'


def _mean_neg_log_plan(xy_m):
    """−mean log ℘*(x_i) of the agents under the plan's Gaussian (KL to the plan up to a constant)."""
    d2 = ((np.asarray(xy_m) / 1e3 - TARGET_KM) ** 2).sum(axis=1)
    return float(np.mean(d2 / (2 * SIGMA_KM ** 2)))


def test_ten_agents_gossip_and_follow_the_plan(tmp_path, processes, ros_node):
    scenario = tmp_path / 'ten.yaml'
    scenario.write_text(yaml.safe_dump(SCENARIO))
    states, stats, clock = {}, {}, [0.0]
    for i in range(N):
        ros_node.create_subscription(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=i),
                                     lambda m, i=i: states.setdefault(i, []).append(codecs.decode_agent_state(m)),
                                     topics.AGENT_STATE.qos)
    ros_node.create_subscription(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name,
                                 lambda m: stats.__setitem__(codecs.decode_report(m).name, codecs.decode_report(m)),
                                 topics.AGENT_STATS.qos)
    ros_node.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name,
                                 lambda m: clock.__setitem__(0, codecs.decode_clock(m)), topics.CLOCK.qos)
    processes('planner', graph.planner(None, plan_file=_plan(tmp_path)).command())
    agents = [processes(node.name, node.command()) for node in graph.agents(scenario, range(N), 1, stats_period=5)]
    # Start the clock once this node has discovered every state publisher (volatile QoS: a state
    # published before we are matched is not delivered to us).
    assert spin_until(ros_node, lambda: all(ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=i)) == 1
                                            for i in range(N)), timeout=120), agents[0].log_tail()
    clock_proc = processes('sim_clock', graph.sim_clock(scenario, N, wait_for_monitor=False).command())
    horizon = 3600.0
    done = lambda: clock[0] >= horizon and all(s and s[-1].stamp >= horizon for s in states.values()) \
        and len(states) == N and all(stats.get(f'robot_{i}') and stats[f'robot_{i}'].values['ticks'] >= 40
                                     for i in range(N))
    assert spin_until(ros_node, done, timeout=300), (clock[0], clock_proc.log_tail(), agents[0].log_tail())

    # Every tick was reported by every robot (lockstep: no robot skipped or ran ahead).
    for i in range(N):
        stamps = sorted({s.stamp for s in states[i]})
        assert stamps == pytest.approx(np.arange(41) * 90.0), i
    # Everyone knows all ten kernels, and kernels travelled only through in-range messages.
    for i in range(N):
        v = stats[f'robot_{i}'].values
        assert v['kernels_known'] == N, (i, v)
        assert v.get('malformed_gossip', 0) == 0
    assert sum(s.values.get('dropped_out_of_range', 0) for s in stats.values()) > 0, \
        'the radius must actually cut links for this test to show multi-hop relay'
    start = [next(s for s in states[i] if s.stamp == 0.0) for i in range(N)]
    end = [states[i][-1] for i in range(N)]
    before = _mean_neg_log_plan([[s.x, s.y] for s in start])
    after = _mean_neg_log_plan([[s.x, s.y] for s in end])
    assert after < 0.25 * before, (before, after)
