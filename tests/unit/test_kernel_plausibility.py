"""implausible_row_codes: kernel rows about robots outside the roster, from the future or outside W."""
import numpy as np

from doc_agents.kernel_set import IMPLAUSIBLE, implausible_row_codes

BOUNDS = (0.0, 10.0, -5.0, 5.0)


def test_each_reason_by_hand_and_the_first_failing_check_decides():
    rows = np.array([
        [3, 1.0, 5.0, 0.0, 0.0, 1.0],        # ok
        [3, 1.0, 10.4, 5.4, 0.0, 1.0],       # ok: inside the margin
        [np.nan, 1.0, 5.0, 0.0, 0.0, 1.0],   # malformed
        [4, 1.0, 5.0, 0.0, 0.0, -1.0],       # malformed (negative speed)
        [12, 1.0, 5.0, 0.0, 0.0, 1.0],       # foreign id (roster 0..11)
        [12, 9e9, 99.0, 0.0, 0.0, 1.0],      # foreign id first, though also future and outside
        [2, 2.0 + 1e-9, 5.0, 0.0, 0.0, 1.0],  # future
        [2, 1.0, 10.6, 0.0, 0.0, 1.0],       # outside W + margin
        [2, 1.0, 5.0, -5.6, 0.0, 1.0],       # outside
    ])
    codes = implausible_row_codes(rows, roster_size=12, latest_stamp=2.0, bounds=BOUNDS, margin=0.5)
    assert [IMPLAUSIBLE[c] for c in codes] == ['ok', 'ok', 'malformed', 'malformed', 'foreign_id', 'foreign_id',
                                               'future_stamp', 'outside_workspace', 'outside_workspace']


def test_random_rows_against_an_independent_loop():
    rng = np.random.default_rng(4)
    rows = np.column_stack([rng.integers(-3, 20, 500), rng.uniform(0, 4, 500), rng.uniform(-3, 13, 500),
                            rng.uniform(-8, 8, 500), rng.uniform(-3, 3, 500), rng.uniform(0, 2, 500)])
    codes = implausible_row_codes(rows, 16, 3.0, BOUNDS, 1.0)
    for row, c in zip(rows, codes):
        i, stamp, x, y = row[:4]
        expect = ('malformed' if i < 0 else 'foreign_id' if i >= 16 else 'future_stamp' if stamp > 3.0
                  else 'outside_workspace' if not (-1 <= x <= 11 and -6 <= y <= 6) else 'ok')
        assert IMPLAUSIBLE[c] == expect
    assert len(set(codes.tolist())) == 5
