"""--agents-per-process: 'auto' spreads the swarm over one process per core; integers are taken as given."""
import pytest

from doc_swarm.procs import robots_per_process


@pytest.mark.parametrize('count, cores, expected', [(24, 2, 12), (25, 2, 13), (1, 2, 1), (1000, 2, 500), (5, 8, 1)])
def test_auto_packs_one_process_per_core(count, cores, expected):
    k = robots_per_process('auto', count, cores)
    assert k == expected
    assert -(-count // k) <= cores                      # never more processes than cores


def test_explicit_counts_and_bad_values():
    assert robots_per_process('1', 24, 2) == 1 and robots_per_process('7', 24, 2) == 7
    for bad in ('0', '-3', 'many', '2.5'):
        with pytest.raises(ValueError, match="'auto' or an integer >= 1"):
            robots_per_process(bad, 24, 2)


def test_robot_range_is_inclusive_and_checked():
    from doc_swarm.procs import robot_range
    assert robot_range(None, 24) == range(24)
    assert robot_range('250:499', 500) == range(250, 500) and robot_range('0:0', 1) == range(1)
    for bad in ('5:30', '3:2', '-1:4', 'a:b', '7'):
        with pytest.raises(ValueError, match='--robots'):
            robot_range(bad, 24)
