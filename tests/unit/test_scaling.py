"""Scaling: kernel truncation (error bound against an independent sum), the sorted merge, loss
counting from sequence numbers, injected gossip faults (all pure, no ROS)."""
import numpy as np
import pytest

from doc_planner.kde import kde, near_kernels, truncation_error_bound
from doc_agents.core import AgentConfig, AgentCore, step_cores
from doc_agents.gossip_rx import GossipFaults, LossCounter, SendSequence
from doc_msgs_py.kernels import KernelMessage, wire_bytes
from doc_agents.kernel_set import merge_into, merge_rows
from doc_msgs_py.kernels import ID, X
from doc_agents.truncation import near_kernel_state


def _gauss_sum(point, centres, h, n_total):
    """℘̂ and ∇℘̂ written out term by term (an independent implementation of (5.10))."""
    dens, grad = 0.0, np.zeros(2)
    for c in centres:
        d = np.asarray(point) - c
        k = np.exp(-(d @ d) / (2 * h * h)) / (2 * np.pi * h * h) / n_total
        dens += k
        grad += -k * d / (h * h)
    return dens, grad


@pytest.mark.parametrize('cutoff', [2.0, 3.0, 4.5])
def test_truncated_kde_within_bound_of_full_independent_sum(cutoff):
    rng = np.random.default_rng(3)
    h = 0.6
    centres = rng.uniform(0, 20, (400, 2))
    points = rng.uniform(0, 20, (30, 2))
    mask = np.ones((30, 400), bool)
    index, valid = near_kernels(points, np.broadcast_to(centres, (30, 400, 2)), mask, cutoff * h)
    near = centres[index]
    dens, grad = kde(points[:, None], near, h, valid, count=np.full(30, 400))
    bound_p, bound_g = truncation_error_bound(h, cutoff)
    n_far = 400 - valid.sum(axis=1)
    for i in range(30):
        full_p, full_g = _gauss_sum(points[i], centres, h, 400)
        kept = centres[index[i][valid[i]]]
        assert np.all(np.linalg.norm(kept - points[i], axis=1) <= cutoff * h + 1e-12)
        assert abs(dens[i, 0] - full_p) <= bound_p * n_far[i] / 400 + 1e-15
        assert np.linalg.norm(grad[i, 0] - full_g) <= bound_g * n_far[i] / 400 + 1e-15
    # the bound is not vacuous: some points do lose kernels, and the error is then positive
    assert n_far.min() > 0


def test_truncation_bound_is_the_gaussian_tail():
    p, g = truncation_error_bound(0.5, 4.0)
    assert p == pytest.approx(np.exp(-8.0) / (2 * np.pi * 0.25))
    assert g == pytest.approx(p * 2.0 / 0.25)


def test_step_with_truncation_matches_full_step_for_spread_swarm():
    """A spread swarm (most kernels far apart): after one tick with cutoff 8 bandwidths every robot
    is where the full sum puts it (to 1e-6 km), with 2 bandwidths most are not (the truncation is
    really applied). In between (measured: 6 bandwidths, 93 % within 1e-6 km, the worst 0.2 m):
    where ℘* and ℘̂ both nearly vanish (far from the plan's support, no one near) the direction of
    (5.1) is set by terms of e^{-18} and truncation may turn it (README "Benchmarks": effect on KL)."""
    from doc_planner.plan_field import PlanField
    rng = np.random.default_rng(1)
    n = 60
    xs = np.linspace(0.5, 19.5, 40)
    dens = np.exp(-((xs[None, :] - 10) ** 2 + (xs[:, None] - 10) ** 2) / 8.0)[None].repeat(2, 0)
    plan = PlanField(np.array([0.0, 10.0]), xs, xs, dens / dens[0].sum())
    poses = np.column_stack([rng.uniform(0, 20, (n, 2)), rng.uniform(-np.pi, np.pi, n)])

    def run(cutoff):
        config = AgentConfig(kde_cutoff=cutoff, bandwidth=0.5, speed=0.5)
        cores = [AgentCore(i, config, poses[i], plan=plan, rng=np.random.default_rng(i)) for i in range(n)]
        rows = np.concatenate([c.gossip.kernels.view() for c in cores])
        for c in cores:
            c.gossip.kernels.merge(rows)
        step_cores(cores, 0.0, 0.05, np.random.default_rng(0))
        return np.array([c.pose for c in cores])

    full = run(np.inf)[:, :2]
    assert np.abs(run(8.0)[:, :2] - full).max() < 1e-6
    assert np.mean(np.abs(run(2.0)[:, :2] - full).max(axis=1) < 1e-6) < 0.5


def test_near_kernel_state_keeps_own_and_counts_all():
    config = AgentConfig(kde_cutoff=3.0, bandwidth=0.5)
    rows = np.zeros((2, 5, 6))
    rows[..., ID] = np.arange(5)
    rows[:, :, X] = [[0, 0.1, 9, 9, 9], [9, 9, 0, 0.2, 5]]
    mask = np.ones((2, 5), bool)
    kern, valid, own, count = near_kernel_state(config, rows, mask, np.array([0, 2]), 0.0, 0.0)
    assert list(count) == [5, 5]
    assert kern[0, own[0], ID] == 0 and kern[1, own[1], ID] == 2
    assert sorted(kern[0, valid[0], ID]) == [0, 1]
    assert sorted(kern[1, valid[1], ID]) == [2, 3]


def test_sorted_merge_equals_full_merge():
    rng = np.random.default_rng(5)
    for _ in range(200):
        mine = merge_rows(np.empty((0, 6)), np.column_stack([rng.choice(30, 12, replace=False),
                                                              rng.integers(0, 4, (12, 1)), rng.integers(0, 3, (12, 4))]))
        inc = np.column_stack([rng.integers(0, 40, 15), rng.integers(0, 4, (15, 1)), rng.integers(0, 3, (15, 4))])
        inc = inc.astype(float)
        expected = merge_rows(mine, inc)
        got, changed = merge_into(mine, inc)
        np.testing.assert_array_equal(got, expected)
        # changed: ids new or with a different row than before
        before = {r[ID]: tuple(r) for r in mine}
        assert changed == sum(1 for r in expected if before.get(r[ID]) != tuple(r))


def test_loss_counter_counts_gaps_per_cell_and_sender():
    seq = SendSequence()
    sent = [(c, seq.take(c)) for c in [(0, 0)] * 5 + [(1, 0)] * 3 + [(0, 0)] * 2]
    assert [s for _, s in sent] == [0, 1, 2, 3, 4, 0, 1, 2, 5, 6]
    loss = LossCounter()
    received = [m for k, m in enumerate(sent) if k not in (2, 3, 6)]      # three lost
    for cell, s in received:
        loss.observe(cell, 7, s)
    assert loss.lost == 3
    loss.observe((0, 0), 7, 6)          # a duplicate counts nothing
    loss.observe((0, 0), 7, 5)          # reordered: nothing, and the high mark stays
    assert loss.lost == 3
    loss.forget_cell((0, 0))            # stopped listening: what came meanwhile is not lost
    loss.observe((0, 0), 7, 40)
    assert loss.lost == 3
    assert loss.observe((0, 0), 8, 3) == 0          # another sender starts its own count


def test_wire_bytes_matches_codec_header():
    codecs = pytest.importorskip('doc_msgs_py.codecs')
    msg = codecs.encode_kernel_message(KernelMessage(0, 1, -1, (0.0, 0.0), 0.0, np.zeros((3, 6)), seq=4))
    assert 8 * len(msg.data) == wire_bytes(3)
    assert codecs.decode_kernel_message(msg).seq == 4


def test_fault_drop_fraction_is_binomial_and_seeded():
    n = 20000
    a = GossipFaults(drop=0.3, rng=np.random.default_rng(9))
    kept = a.admit(list(range(n)), now=0.0)
    p = 0.3
    assert abs((n - len(kept)) - p * n) < 4 * np.sqrt(n * p * (1 - p))
    assert a.counters['fault_dropped'] == n - len(kept)
    b = GossipFaults(drop=0.3, rng=np.random.default_rng(9))
    assert b.admit(list(range(n)), now=0.0) == kept


def test_fault_delay_holds_messages_in_order():
    f = GossipFaults(delay=0.5)
    assert f.admit(['a', 'b'], now=10.0) == []
    assert f.admit(['c'], now=10.2) == []
    assert f.holding == 3 and f.counters['fault_delayed'] == 3
    assert f.due(10.49) == []
    assert f.due(10.5) == ['a', 'b']
    assert f.admit([], now=11.0) == ['c']
    assert f.holding == 0


def test_no_faults_passes_everything_through():
    f = GossipFaults()
    assert f.admit([1, 2, 3], now=0.0) == [1, 2, 3] and not f.counters


@pytest.mark.parametrize('bad', [dict(drop=-0.1), dict(drop=1.5), dict(delay=-1.0), dict(delay=float('nan'))])
def test_fault_parameters_out_of_range_raise(bad):
    with pytest.raises(ValueError):
        GossipFaults(**bad)
