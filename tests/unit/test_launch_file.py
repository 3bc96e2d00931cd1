"""launch/doc_swarm.launch.py builds its nodes from doc_swarm.graph. The `launch` packages are not on
PyPI, so this runs the file against minimal stand-ins that record what it asks launch to start."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest

from doc_msgs_py.scenario_files import load_named_scenario

LAUNCH_FILE = Path(__file__).resolve().parents[2] / 'src' / 'doc_swarm' / 'launch' / 'doc_swarm.launch.py'


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


@pytest.fixture
def fake_launch(monkeypatch):
    modules = {name: types.ModuleType(name) for name in
               ('launch', 'launch.actions', 'launch.substitutions', 'launch_ros', 'launch_ros.actions')}
    modules['launch'].LaunchDescription = lambda actions: actions
    modules['launch.actions'].DeclareLaunchArgument = _Recorded
    modules['launch.actions'].OpaqueFunction = _Recorded
    modules['launch_ros.actions'].Node = _Recorded

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]
    modules['launch.substitutions'].LaunchConfiguration = LaunchConfiguration
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('doc_swarm_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_file_starts_the_run_graph(fake_launch, tmp_path):
    actions = fake_launch.generate_launch_description()
    declared = {a.args[0]: a.kwargs['default_value'] for a in actions if 'default_value' in a.kwargs}
    assert declared == {'scenario': 'quickstart', 'out': 'runs/launch', 'agents_per_process': 'auto'}
    opaque = [a for a in actions if 'function' in a.kwargs][0]
    nodes = opaque.kwargs['function']({'scenario': 'quickstart', 'out': str(tmp_path), 'agents_per_process': '5'})
    by_exe = {}
    for n in nodes:
        by_exe.setdefault((n.kwargs['package'], n.kwargs['executable']), []).append(n.kwargs)
    n_robots = load_named_scenario('quickstart').agents.count
    assert set(by_exe) == {('doc_planner', 'planner'), ('doc_swarm', 'monitor'), ('doc_agents', 'sim_clock'),
                           ('doc_agents', 'agent_host')}
    hosts = by_exe[('doc_agents', 'agent_host')]
    assert sum(h['parameters'][0]['count'] for h in hosts) == n_robots
    assert sorted(h['parameters'][0]['first_robot_id'] for h in hosts) == list(range(0, n_robots, 5))
    clock = by_exe[('doc_agents', 'sim_clock')][0]['parameters'][0]
    assert clock['wait_for_plan'] is True and clock['expected_agents'] == n_robots
    assert by_exe[('doc_swarm', 'monitor')][0]['parameters'][0]['out_dir'] == str(tmp_path)


def test_one_process_per_robot_gets_namespaces(fake_launch, tmp_path):
    opaque = [a for a in fake_launch.generate_launch_description() if 'function' in a.kwargs][0]
    nodes = opaque.kwargs['function']({'scenario': 'quickstart', 'out': str(tmp_path), 'agents_per_process': '1'})
    agents = [n.kwargs for n in nodes if n.kwargs['executable'] == 'agent']
    assert [a['namespace'] for a in agents] == [f'/robot_{i}' for i in range(len(agents))]
    assert [a['parameters'][0]['robot_id'] for a in agents] == list(range(len(agents)))
