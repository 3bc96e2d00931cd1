"""The closed roster: exactly robots 0..N-1 by their state topics; anything else is foreign."""
import pytest

from doc_msgs_py.roster import Roster


def test_roster_admits_exactly_its_robots():
    roster = Roster(12)
    assert [roster.robot_of(f'/robot_{i}/state') for i in range(12)] == list(range(12))
    for foreign in ('/robot_12/state', '/robot_99/state', '/robot_-1/state', '/robot_01/state', '/robot_3/odom',
                    '/other/robot_3/state', '/robot_3/state/extra', ''):
        assert not roster.admits(foreign) and roster.robot_of(foreign) is None, foreign
    assert len(roster.state_topics) == 12 and len(set(roster.state_topics)) == 12


def test_empty_and_invalid_rosters():
    assert Roster(0).state_topics == [] and not Roster(0).admits('/robot_0/state')
    with pytest.raises(ValueError):
        Roster(-1)
