"""agent_host steps its robots together: grouping by start time and plan, same result as one by one."""
import numpy as np

from doc_agents.core import AgentConfig, AgentCore
from doc_agents.host_node import step_together
from doc_planner.plan_field import PlanField

AXIS = np.linspace(0.125, 15.875, 64)
CFG = AgentConfig(speed=1.0, control_dt=0.01, bandwidth=0.5, lookahead=0.05)


def plan(version):
    xx, yy = np.meshgrid(AXIS, AXIS)
    d = np.exp(-((xx - 8.0) ** 2 + (yy - 8.0) ** 2) / 4.5) / (2 * np.pi * 2.25)
    return PlanField(np.array([0.0, 100.0]), AXIS, AXIS, np.stack([d, d]), version=version)


class FakeAgent:
    """What step_together uses of an AgentNode: t (s), core, setup.T, finish_tick, publish_state."""

    def __init__(self, core, t=0.0):
        self.core, self.t, self.setup = core, t, type('Setup', (), {'T': 3600.0})
        self.finished, self.published = [], 0

    def finish_tick(self, t, heading_before):
        self.finished.append((t, heading_before))
        self.t = t

    def publish_state(self):
        self.published += 1


def test_groups_by_plan_and_start_time_and_matches_single_steps():
    shared, other = plan(1), plan(2)
    poses = np.random.default_rng(3).uniform(4, 12, (5, 3))
    plans = [shared, shared, other, None, shared]
    starts = [0.0, 0.0, 0.0, 0.0, 360.0]                    # robot 4 is already at t = 0.1 h

    def build():
        return [AgentCore(i, CFG, p, plan=pl, rng=np.random.default_rng(i)) for i, (p, pl) in enumerate(zip(poses, plans))]

    agents = [FakeAgent(c, t) for c, t in zip(build(), starts)]
    step_together(agents, 720.0)
    for i, core in enumerate(build()):
        core.step(starts[i] / 3600.0, (720.0 - starts[i]) / 3600.0)
        np.testing.assert_allclose(agents[i].core.pose, core.pose, atol=1e-12)
    assert all(a.t == 720.0 and a.published == 1 and len(a.finished) == 1 for a in agents)
    assert agents[3].core.pose.tolist() == poses[3].tolist()          # no plan yet: waits
    assert agents[0].finished[0][1] == poses[0][2]                    # heading before the step


def test_repeated_time_only_answers_with_state():
    agents = [FakeAgent(AgentCore(0, CFG, [5.0, 5.0, 0.0], plan=plan(0), rng=np.random.default_rng(0)), t=720.0)]
    step_together(agents, 720.0)
    assert agents[0].finished == [] and agents[0].published == 1
