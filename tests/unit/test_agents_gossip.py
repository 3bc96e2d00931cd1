"""Gossip protocol (5.1.1): convergence rate, range limits, multi-hop relay, loss, malformed input.
References are independent: scipy.stats for the KDE, brute-force distances, graph theory bounds."""
import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components, shortest_path
from scipy.spatial.distance import cdist
from scipy.stats import multivariate_normal

from doc_agents.gossip import (BEACON, BROADCAST, PUSH, REPLY, GossipAgent, GossipConfig, KernelMessage,
                               InProcessRadio, simulate_gossip)
from doc_planner.kde import kde


def geometric_graph(rng, n, side, radius):
    """Positions uniform in a square whose range graph is connected but not complete."""
    while True:
        pos = rng.uniform(0, side, (n, 2))
        adj = cdist(pos, pos) <= radius
        if connected_components(adj, directed=False)[0] == 1 and not adj.all():
            return pos, adj


def test_fully_informed_kde_equals_centralised_kde():
    rng = np.random.default_rng(0)
    pos, _ = geometric_graph(rng, 40, 10.0, 3.0)
    result = simulate_gossip(pos, 3.0, rng)
    assert result.rounds_to_full_knowledge is not None
    h = 0.7
    probe = rng.uniform(0, 10, (25, 2))
    central = sum(multivariate_normal(mean=p, cov=h ** 2 * np.eye(2)).pdf(probe) for p in pos) / len(pos)
    for agent in result.agents:
        rows = agent.kernels.rows
        density, _ = kde(probe, rows[:, 2:4], h)
        np.testing.assert_allclose(density, central, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize('variant', ['push_pull', 'exchange_only'])
@pytest.mark.parametrize('n', [50, 200])
def test_complete_graph_rounds_within_rumour_spreading_bound(n, variant):
    bound = 1.5 * (np.log2(n) + np.log(n))
    rounds = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        result = simulate_gossip(rng.uniform(0, 1, (n, 2)), 2.0, rng, variant=variant)   # all in range
        rounds.append(result.rounds_to_full_knowledge)
    assert None not in rounds and np.mean(rounds) <= bound, (rounds, bound)
    if variant == 'push_pull':
        assert max(rounds) == 1          # beacons alone inform everyone in one round on K_n
    else:
        # Round 1 only discovers neighbours; one exchange round leaves each agent knowing a handful.
        assert min(rounds) >= 3


def test_range_limit_no_direct_knowledge_beyond_radius_and_multi_hop_relay():
    rng = np.random.default_rng(1)
    radius = 2.5
    pos, adj = geometric_graph(rng, 60, 12.0, radius)
    result = simulate_gossip(pos, radius, rng)
    assert result.rounds_to_full_knowledge is not None
    assert result.counters['dropped_out_of_range'] > 0      # neighbourhood cells reach beyond range
    relayed = 0
    for i, agent in enumerate(result.agents):
        heard = agent.peers.ids                              # senders of every accepted message
        assert np.all(adj[i, heard]), 'accepted a message from out of range'
        far = np.flatnonzero(~adj[i])
        known = agent.kernels.rows[:, 0].astype(int)
        assert set(far) <= set(known)                        # yet far kernels are known: relayed
        relayed += len(far)
    assert relayed > 0
    # Information moves at most two hops a round (beacon, then a reply), so the graph diameter
    # bounds the rounds from below.
    hops = shortest_path(adj.astype(float), unweighted=True, directed=False)
    assert result.rounds_to_full_knowledge >= np.ceil(hops.max() / 2)


def test_chain_needs_multi_hop_relay():
    n = 12
    pos = np.column_stack([np.arange(n) * 1.0, np.zeros(n)])
    result = simulate_gossip(pos, 1.2, np.random.default_rng(2))
    assert result.rounds_to_full_knowledge is not None
    assert result.rounds_to_full_knowledge >= (n - 1) / 2
    for i, agent in enumerate(result.agents):
        assert set(agent.peers.ids) <= {i - 1, i + 1}


def test_out_of_range_message_is_dropped_not_merged():
    agent = GossipAgent(0, GossipConfig(comm_radius=1.0), np.random.default_rng(0))
    agent.set_own(0.0, 0.0, 0.0, 0.0, 0.0)
    far = KernelMessage(BEACON, 7, BROADCAST, (1.5, 0.0), 0.0, [[7, 0.0, 1.5, 0.0, 0, 0]])
    relayed = KernelMessage(PUSH, 3, 0, (0.5, 0.0), 0.0, [[7, 0.0, 1.5, 0.0, 0, 0], [3, 0, 0.5, 0, 0, 0]])
    assert agent.receive(far, 0.0) == []
    assert agent.counters['dropped_out_of_range'] == 1 and len(agent.kernels) == 1
    replies = agent.receive(relayed, 0.0)
    assert sorted(agent.kernels.rows[:, 0]) == [0, 3, 7]     # the far kernel arrives relayed
    assert len(replies) == 1 and replies[0].kind == REPLY and replies[0].dest_id == 3
    np.testing.assert_array_equal(replies[0].rows[:, 0], [0])  # exactly what the pusher lacked


def _one_round_of_messages(seed):
    """40 agents two lossless rounds into gossip (neighbours known, pushes addressed), and the
    messages (beacons and pushes) they send in the third."""
    rng = np.random.default_rng(seed)
    pos, _ = geometric_graph(rng, 40, 10.0, 3.0)
    result = simulate_gossip(pos, 3.0, rng, rounds=2, until_converged=False)
    return result.agents, pos, [m for a in result.agents for m in a.outgoing(3.0)]


@pytest.mark.parametrize('p', [0.2, 0.5])
def test_lossy_radio_drops_each_delivery_independently_with_probability_p(p):
    """Each delivery is lost with probability p, independently of the message's other deliveries:
    over 30 repeats the delivered count is Binomial(30·D₀, 1 − p) of the lossless D₀ (within 4σ),
    every lossy inbox is a sub-multiset of the lossless one, the returned count is what the inboxes
    hold, and broadcasts reach some but not all of their receivers as often as per-delivery loss
    predicts — a radio that ignores p, drops everything, or drops whole messages fails."""
    agents, pos, sent = _one_round_of_messages(4)
    ids = [a.agent_id for a in agents]
    assert {m.dest_id == BROADCAST for m in sent} == {True, False}      # beacons and addressed pushes
    clean, d0, _ = InProcessRadio(3.0, np.random.default_rng(0)).deliver(sent, ids, pos)
    assert d0 == sum(map(len, clean)) and d0 > 10 * len(agents)
    reach = {}                                                           # message → lossless receivers
    for k, box in enumerate(clean):
        for m in box:
            reach.setdefault(id(m), []).append(k)
    lossy_radio = InProcessRadio(3.0, np.random.default_rng(1), loss_prob=p)
    delivered, partial, partial_expected = 0, 0, 0.0
    for _ in range(30):
        boxes, d, nbytes = lossy_radio.deliver(sent, ids, pos)
        assert d == sum(map(len, boxes)) and nbytes == sum(m.nbytes for box in boxes for m in box)
        got = {}
        for k, box in enumerate(boxes):
            assert all(k in reach[id(m)] for m in box)                     # no new receivers
            assert len({id(m) for m in box}) == len(box)                   # no duplicates
            for m in box:
                got[id(m)] = got.get(id(m), 0) + 1
        delivered += d
        for key, receivers in reach.items():
            n = len(receivers)
            if n >= 2:
                partial += 0 < got.get(key, 0) < n
                partial_expected += 1 - p ** n - (1 - p) ** n
    trials = 30 * d0
    assert abs(delivered - (1 - p) * trials) < 4 * np.sqrt(trials * p * (1 - p)), (delivered, (1 - p) * trials)
    assert partial > 0.8 * partial_expected > 0, (partial, partial_expected)


def test_gossip_reaches_full_knowledge_through_a_lossy_radio_and_not_through_a_dead_one():
    """With 40 % of deliveries lost, push-pull still informs every agent on each of 3 graphs, in more
    rounds than without loss but at most 3× as many (+2) (measured: 7-8 rounds clean, 12-17 lossy);
    with every delivery lost nobody learns anything beyond its own kernel."""
    clean_rounds, lossy_rounds = [], []
    for seed in range(3):
        pos, _ = geometric_graph(np.random.default_rng(20 + seed), 40, 10.0, 3.0)
        clean = simulate_gossip(pos, 3.0, np.random.default_rng(seed))
        lossy = simulate_gossip(pos, 3.0, np.random.default_rng(seed), loss_prob=0.4)
        assert clean.rounds_to_full_knowledge is not None and lossy.rounds_to_full_knowledge is not None
        clean_rounds.append(clean.rounds_to_full_knowledge)
        lossy_rounds.append(lossy.rounds_to_full_knowledge)
        assert lossy.rounds_to_full_knowledge <= 3 * clean.rounds_to_full_knowledge + 2, (clean_rounds, lossy_rounds)
    assert np.mean(lossy_rounds) > np.mean(clean_rounds), (clean_rounds, lossy_rounds)
    dead = simulate_gossip(pos, 3.0, np.random.default_rng(0), rounds=10, loss_prob=1.0)
    assert dead.rounds_to_full_knowledge is None and dead.deliveries_per_round.sum() == 0
    assert all(len(a.kernels) == 1 for a in dead.agents)


def test_dead_agent_ages_out():
    cfg = GossipConfig(comm_radius=5.0, max_age=3.0)
    a, b = (GossipAgent(i, cfg, np.random.default_rng(i)) for i in (0, 1))
    a.set_own(0.0, 0, 0, 0, 0)
    b.set_own(0.0, 1, 0, 0, 0)
    for m in b.outgoing(0.0):
        a.receive(m, 0.0)
    assert 1 in a.kernels.rows[:, 0] and 1 in a.neighbours()
    for t in (1.0, 2.0, 3.0, 4.0):                         # b is silent from now on
        a.set_own(t, 0, 0, 0, 0)
        out = a.outgoing(t)
    assert 1 not in a.kernels.rows[:, 0] and 1 not in a.neighbours()
    assert [m.kind for m in out] == [BEACON]               # nobody left to push to


def test_push_skipped_when_digests_agree_and_overhear_flag():
    cfg = GossipConfig(comm_radius=5.0)
    agents = [GossipAgent(i, cfg, np.random.default_rng(i)) for i in range(3)]
    for i, a in enumerate(agents):
        a.set_own(0.0, float(i), 0.0, 0.0, 0.0)
    for _ in range(3):
        msgs = [m for a in agents for m in a.outgoing(1.0)]
        replies = []
        for a in agents:
            replies += a.receive([m for m in msgs if m.sender_id != a.agent_id], 1.0)
        for a in agents:
            a.receive([m for m in replies if m.dest_id == a.agent_id], 1.0)
    assert all(len(a.kernels) == 3 for a in agents)
    assert all(a.eligible_partners().size == 0 for a in agents)
    assert all([m.kind for m in a.outgoing(2.0)] == [BEACON] for a in agents)
    # A push addressed to someone else: ignored unless overhearing.
    other = KernelMessage(PUSH, 1, 2, (1.0, 0.0), 2.0, [[9, 2.0, 1.0, 0.5, 0, 0]])
    before = agents[0].counters['dropped_not_addressed']
    agents[0].receive(other, 2.0)
    assert agents[0].counters['dropped_not_addressed'] == before + 1
    assert 9 not in agents[0].kernels.rows[:, 0]
    listener = GossipAgent(0, GossipConfig(comm_radius=5.0, overhear=True), np.random.default_rng(0))
    listener.set_own(0.0, 0, 0, 0, 0)
    assert listener.receive(other, 2.0) == []                # merged, but no reply to others' pushes
    assert 9 in listener.kernels.rows[:, 0]


def test_malformed_messages_counted_and_survived():
    agent = GossipAgent(0, GossipConfig(comm_radius=5.0), np.random.default_rng(0))
    agent.set_own(0.0, 0, 0, 0, 0)
    with pytest.raises(ValueError):
        KernelMessage(PUSH, 1, 0, (0, 0), 0.0, np.zeros((2, 5)))
    bad_kind = KernelMessage(9, 1, 0, (0, 0), 0.0, [[1, 0, 0, 0, 0, 0]])
    bad_xy = KernelMessage(PUSH, 1, 0, (np.nan, 0), 0.0, [[1, 0, 0, 0, 0, 0]])
    bad_rows = KernelMessage(PUSH, 2, 0, (1, 0), 0.0, [[np.nan, 0, 0, 0, 0, 0], [2, 0, 1, 0, 0, 0]])
    agent.receive([bad_kind, bad_xy, 'garbage', bad_rows], 0.0)
    assert agent.counters['dropped_malformed'] == 3
    assert agent.counters['rows_rejected'] == 1
    assert sorted(agent.kernels.rows[:, 0]) == [0, 2]
    assert [s for _, _, s in agent.last_status] == ['malformed', 'malformed', 'malformed', 'ok']


def test_one_record_in_both_units():
    """The protocol's message is the wire's (doc_msgs_py.kernels): SI ↔ scenario units by ``scaled``."""
    msg = KernelMessage(REPLY, 4, 9, (1.5, -2.0), 3.25, [[4, 3.25, 1.5, -2.0, 0.1, 0.2]], (1, 2 ** 52 + 7))
    si = msg.scaled(1000.0, 3600.0)                 # km, h → m, s
    assert (si.sender_xy, si.stamp, si.digest) == ((1500.0, -2000.0), 11700.0, (1, 2 ** 52 + 7))
    np.testing.assert_allclose(si.rows, [[4, 11700.0, 1500.0, -2000.0, 0.1, 0.2 / 3.6]])
    back = si.scaled(1 / 1000.0, 1 / 3600.0)
    np.testing.assert_allclose(back.rows, msg.rows)
    assert back.head == msg.head and msg.nbytes == 8 * 10 + 48      # 10 header values + one 6-value row


def test_overhearing_is_faster_in_rounds():
    rounds = {'push_pull': [], 'overhear': []}
    for seed in range(3):
        rng = np.random.default_rng(10 + seed)
        pos, _ = geometric_graph(rng, 80, 14.0, 2.5)
        for variant in rounds:
            res = simulate_gossip(pos, 2.5, np.random.default_rng(seed), variant=variant)
            rounds[variant].append(res.rounds_to_full_knowledge)
    assert np.mean(rounds['overhear']) < np.mean(rounds['push_pull']), rounds


def test_host_radio_hands_broadcasts_to_every_other_listener_and_directed_messages_to_the_addressee():
    from doc_agents.host_radio import recipients
    listeners = [3, 4, 5]
    assert recipients(4, -1, listeners, overhear=False) == [3, 5]           # beacon: not back to its sender
    assert recipients(9, 5, listeners, overhear=False) == [5]               # push/reply: its addressee only
    assert recipients(9, 7, listeners, overhear=False) == []                # addressee elsewhere
    assert recipients(4, 5, listeners, overhear=True) == [3, 5]             # a radio that overhears
