"""The planner node with ``replan``: a real planner process on the isolated domain, fed estimates on
/doc/estimate by the test. A malformed estimate and one within the threshold change nothing; an
estimate with robots lost publishes plan v1 (the old frames before t, the estimate at t) and writes
plan_v1.npz/json; a second trigger within one plan interval does not replan again."""
import json

import numpy as np
import pytest

from doc_msgs_py import codecs, topics
from doc_swarm import graph
from tests.conftest import spin_until, write_scenario

pytestmark = pytest.mark.ros


def test_planner_replans_when_robots_are_lost(tmp_path, processes, ros_node):
    scenario = write_scenario(tmp_path, **{'grid.nx': 12, 'grid.ny': 12, 'time.horizon': 4.0, 'time.plan_dt': 0.5,
                                           'planner.max_iter': 15, 'agents.count': 10})
    out = tmp_path / 'out'
    status, plans = [], []
    ros_node.create_subscription(topics.PLANNER_STATUS.msg_type, topics.PLANNER_STATUS.name,
                                 lambda m: status.append(codecs.decode_report(m)), topics.PLANNER_STATUS.qos)
    ros_node.create_subscription(topics.PLAN.msg_type, topics.PLAN.name,
                                 lambda m: plans.append(codecs.decode_plan(m)), topics.PLAN.qos)
    pub = ros_node.create_publisher(topics.ESTIMATE.msg_type, topics.ESTIMATE.name, topics.ESTIMATE.qos)
    planner = processes('planner', graph.planner(scenario, 'indirect', save_dir=out, replan=True,
                                                 replan_kl_threshold=1e6).command())
    assert spin_until(ros_node, lambda: any(s.message == 'done' for s in status) and plans, timeout=120), \
        planner.log_tail()
    assert spin_until(ros_node, lambda: ros_node.count_subscribers(topics.ESTIMATE.name) > 0, timeout=20)
    first = plans[-1]
    k = 4
    t = float(first.times[k])                     # 2 h = 7200 s
    shifted = np.roll(first.density[k], -2, axis=1)
    shifted[np.load(out / 'plan.npz')['obstacle_mask']] = 0.0      # an estimate lives on the free cells
    shifted /= shifted.sum() * first.cell_area

    def estimate(density, alive, at=t):
        return codecs.encode_density_estimate(codecs.DensityEstimate(
            at, first.x_min, first.x_max, first.y_min, first.y_max, density, alive, 10 - alive))

    bad = estimate(shifted, 10)
    bad.data = list(bad.data)
    bad.data[-1] = float('nan')
    pub.publish(bad)
    pub.publish(estimate(shifted, 10))            # all robots alive, KL far below 1e6 bits: no replan
    spin_until(ros_node, lambda: len(plans) > 1, timeout=3)
    assert len(plans) == 1 and planner.poll() is None

    pub.publish(estimate(shifted, 8))             # two robots lost
    assert spin_until(ros_node, lambda: any(p.version == 1 for p in plans), timeout=60), planner.log_tail()
    new = next(p for p in plans if p.version == 1)
    np.testing.assert_allclose(new.times, first.times)
    np.testing.assert_allclose(new.density[:k], first.density[:k])
    np.testing.assert_allclose(new.density[k], shifted, rtol=1e-9, atol=1e-12 * shifted.max())
    meta = json.loads((out / 'plan_v1.json').read_text())
    assert meta['reason'] == 'robots_lost' and meta['planned_agents'] == 8 and meta['replanned_at_s'] == t
    assert (out / 'plan_v1.npz').exists()
    assert spin_until(ros_node, lambda: any(s.message == 'replanned' for s in status), timeout=10)

    pub.publish(estimate(shifted, 7, at=t + 600.0))   # another loss, 10 min later (< one 30 min interval)
    spin_until(ros_node, lambda: any(p.version == 2 for p in plans), timeout=5)
    assert not any(p.version == 2 for p in plans)
    assert 'rejected /doc/estimate' in planner.log_path.read_text()
    assert planner.poll() is None
