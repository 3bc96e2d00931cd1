"""Kernel set S_i (5.1.1): merge properties, ageing, own entry, malformed rows. Randomised properties
are checked against a brute-force dictionary reference (newest stamp per id)."""
import numpy as np
import pytest

from doc_agents.kernel_set import (KernelSet, merge_rows, newest_per_id, rows_digest, rows_newer_than,
                                   valid_row_mask)


def random_rows(rng, n, n_ids=12, n_stamps=6):
    """Rows with repeated ids and stamps (ties included) and a content that depends on the draw."""
    ids = rng.integers(0, n_ids, n).astype(float)
    stamps = rng.integers(0, n_stamps, n).astype(float)
    rest = rng.integers(0, 3, (n, 4)).astype(float)        # small alphabet: equal-stamp ties happen
    return np.column_stack([ids, stamps, rest])


def reference_merge(*row_sets):
    """Brute force: for each id the row with the largest (stamp, x, y, θ, v) tuple."""
    best = {}
    for rows in row_sets:
        for r in rows:
            key = tuple(r[1:])
            if r[0] not in best or key > tuple(best[r[0]][1:]):
                best[r[0]] = r
    return np.array([best[k] for k in sorted(best)]).reshape(-1, 6)


@pytest.mark.parametrize('seed', range(20))
def test_merge_matches_reference_and_is_commutative_associative_idempotent(seed):
    rng = np.random.default_rng(seed)
    a, b, c = (random_rows(rng, rng.integers(0, 15)) for _ in range(3))
    ab = merge_rows(a, b)
    np.testing.assert_array_equal(ab, reference_merge(a, b))
    np.testing.assert_array_equal(ab, merge_rows(b, a))                                 # commutative
    np.testing.assert_array_equal(merge_rows(ab, c), merge_rows(a, merge_rows(b, c)))    # associative
    np.testing.assert_array_equal(merge_rows(ab, ab), ab)                                 # idempotent
    np.testing.assert_array_equal(merge_rows(ab, b), ab)                                  # re-delivery


@pytest.mark.parametrize('seed', range(10))
def test_kernel_set_order_duplicates_and_loss(seed):
    rng = np.random.default_rng(100 + seed)
    messages = [random_rows(rng, rng.integers(1, 8)) for _ in range(10)]
    expected = reference_merge(*messages)
    expected = expected[expected[:, 0] != 0]                 # id 0 is the owner: never overwritten

    def run(order):
        ks = KernelSet(0)
        ks.set_own(99.0, 1.0, 2.0, 0.5, 0.1)
        for k in order:
            ks.merge(messages[k])
        return ks.rows

    base = run(range(10))
    np.testing.assert_array_equal(base[base[:, 0] != 0], expected)
    np.testing.assert_array_equal(run(rng.permutation(10)), base)                  # reordering
    dup = list(range(10)) + list(rng.integers(0, 10, 6))
    np.testing.assert_array_equal(run(rng.permutation(dup)), base)                 # duplicates
    # Loss: a lost message only delays knowledge — once it (or a copy) arrives the state is the same,
    # and in the meantime every stored row is the newest of the rows actually received.
    kept = [k for k in range(10) if k != 3]
    partial = run(kept)
    ref = reference_merge(*[messages[k] for k in kept])
    np.testing.assert_array_equal(partial[partial[:, 0] != 0], ref[ref[:, 0] != 0])
    np.testing.assert_array_equal(run(kept + [3]), base)


def test_own_entry_is_authoritative_and_never_aged():
    ks = KernelSet(5, max_age=1.0)
    ks.set_own(0.0, 1.0, 1.0, 0.0, 0.0)
    stats = ks.merge([[5, 100.0, 9.0, 9.0, 0.0, 0.0], [6, 0.5, 2.0, 2.0, 0.0, 0.0]], now=0.5)
    assert stats.about_self == 1 and stats.updated == 1
    np.testing.assert_array_equal(ks.own_row(), [5, 0.0, 1.0, 1.0, 0.0, 0.0])
    ks.age_out(now=10.0)
    assert len(ks) == 1 and ks.own_row()[1] == 0.0            # own kept even though "old"


def test_ageing_drops_entries_older_than_max_age():
    ks = KernelSet(0, max_age=2.0)
    ks.set_own(10.0, 0, 0, 0, 0)
    ks.merge([[1, 9.0, 0, 0, 0, 0], [2, 7.5, 0, 0, 0, 0], [3, 8.0, 0, 0, 0, 0]])
    assert len(ks) == 4
    dropped = ks.age_out(now=10.0)            # 10 − 7.5 = 2.5 > 2 dropped; 10 − 8 = 2 kept
    assert dropped == 1 and sorted(ks.rows[:, 0]) == [0, 1, 3]
    stats = ks.merge([[4, 1.0, 0, 0, 0, 0]], now=10.0)          # arrives already stale
    assert stats.too_old == 1 and 4 not in ks.rows[:, 0]


def test_future_and_malformed_rows_rejected():
    ks = KernelSet(0, max_future=1.0)
    ks.set_own(0.0, 0, 0, 0, 0)
    bad = [[1, np.nan, 0, 0, 0, 0], [-1, 0, 0, 0, 0, 0], [1.5, 0, 0, 0, 0, 0], [2, 0, 0, 0, 0, -1.0],
           [3, 0, np.inf, 0, 0, 0]]
    assert not valid_row_mask(np.array(bad, float)).any()
    stats = ks.merge(bad + [[4, 50.0, 0, 0, 0, 0], [7, 0.5, 1, 1, 0, 0]], now=0.0)
    assert stats.invalid == 5 and stats.from_future == 1 and stats.updated == 1
    assert sorted(ks.rows[:, 0]) == [0, 7]
    with pytest.raises(ValueError):
        ks.merge(np.zeros((3, 5)))


def test_rows_newer_than_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(20):
        mine = newest_per_id(random_rows(rng, 10))
        theirs = random_rows(rng, 8)
        got = rows_newer_than(mine, theirs)
        best = {}
        for r in theirs:
            best[r[0]] = max(best.get(r[0], -np.inf), r[1])
        expected = [r for r in mine if r[0] not in best or r[1] > best[r[0]]]
        np.testing.assert_array_equal(got, np.array(expected).reshape(-1, 6))


def test_digest_detects_any_difference_and_ignores_order():
    rng = np.random.default_rng(3)
    rows = newest_per_id(random_rows(rng, 30, n_ids=30))
    assert rows_digest(rows) == rows_digest(rows[rng.permutation(rows.shape[0])])
    bumped = rows.copy()
    bumped[4, 1] += 1e-9
    assert rows_digest(bumped) != rows_digest(rows)
    assert rows_digest(rows[1:]) != rows_digest(rows)
    assert rows_digest(rows)[1] < 2 ** 53 and float(rows_digest(rows)[1]) == rows_digest(rows)[1]
