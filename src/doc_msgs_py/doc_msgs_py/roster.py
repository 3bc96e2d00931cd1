"""The run's closed roster: robots 0..N−1 and nobody else (pure, no ROS).

The sim_clock and the monitor discover robots from the graph; a state topic of a robot outside the
roster (``/robot_99/state`` in a 12-robot run, another swarm on the same domain) must neither join
the lockstep barrier nor be scored. Topic names are built from the registry's template for each id
in range — never parsed back into ids.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .topics import AGENT_STATE


@dataclass(frozen=True)
class Roster:
    count: int                                   # N: robots 0..N-1
    _by_topic: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.count < 0:
            raise ValueError(f'roster size must be >= 0, got {self.count}')
        object.__setattr__(self, '_by_topic', {AGENT_STATE.resolve(robot_id=i): i for i in range(self.count)})

    def robot_of(self, state_topic: str) -> int | None:
        """The robot id whose state this topic carries, or None for a topic outside the roster."""
        return self._by_topic.get(state_topic)

    def admits(self, state_topic: str) -> bool:
        return state_topic in self._by_topic

    @property
    def state_topics(self) -> list:
        return list(self._by_topic)
