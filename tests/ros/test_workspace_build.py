"""colcon build produced every node executable where `ros2 run` looks for it."""
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from doc_swarm.procs import resolve_executable, ros2_run_command

ROOT = Path(__file__).resolve().parents[2]
EXECUTABLES = {
    'doc_planner': ['planner'],
    'doc_agents': ['agent', 'agent_host', 'sim_clock', 'swarm_sim'],
    'doc_swarm': ['monitor', 'doc-swarm'],
}


@pytest.mark.parametrize('package, exe', [(p, e) for p, es in EXECUTABLES.items() for e in es])
def test_executable_installed(package, exe):
    path = resolve_executable(package, exe)
    assert path == ROOT / 'install' / package / 'lib' / package / exe
    assert os.access(path, os.X_OK)


def test_every_console_script_is_listed():
    """The setup.py entry points and the list above agree (no node left out of the test)."""
    for package, exes in EXECUTABLES.items():
        installed = sorted(p.name for p in (ROOT / 'install' / package / 'lib' / package).iterdir())
        assert installed == sorted(exes)


def test_package_manifests_are_format_3_with_real_keys():
    for package in ('doc_msgs_py', 'doc_planner', 'doc_agents', 'doc_swarm'):
        root = ET.parse(ROOT / 'src' / package / 'package.xml').getroot()
        assert root.get('format') == '3'
        assert root.findtext('name') == package
        assert root.find('export/build_type').text == 'ament_python'
        deps = {e.text for e in root if e.tag.endswith('depend')}
        assert {'rclpy', 'python3-numpy'} <= deps


def test_ros2_run_fallback_without_cli(monkeypatch):
    monkeypatch.setenv('PATH', '/nonexistent')
    cmd = ros2_run_command('doc_agents', 'agent', ros_args=['-p', 'robot_id:=3'])
    assert cmd[0].endswith('install/doc_agents/lib/doc_agents/agent')
    assert cmd[1:] == ['--ros-args', '-p', 'robot_id:=3']


def test_unknown_package_is_a_clear_error():
    with pytest.raises(FileNotFoundError, match='not in the ament index'):
        resolve_executable('no_such_package', 'x')
