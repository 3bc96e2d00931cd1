"""Find scenario files by path or by the name of one shipped with doc_msgs_py."""
from __future__ import annotations

from pathlib import Path

from doc_msgs_py.scenario import Scenario, ScenarioError, load_scenario


def shipped_scenario_dir() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('doc_msgs_py')) / 'scenarios'
    except (ImportError, LookupError, ValueError):
        return None


def resolve_scenario_path(name_or_path: str) -> Path:
    """A file path as given, else ``<share>/doc_msgs_py/scenarios/<name>.yaml``."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = shipped_scenario_dir()
    if shipped is not None:
        candidate = shipped / (path.name if path.suffix else f'{path.name}.yaml')
        if candidate.is_file():
            return candidate
    raise ScenarioError('(file)', f'no scenario file {name_or_path!r} (not a file, not a shipped scenario)')


def load_named_scenario(name_or_path: str) -> Scenario:
    return load_scenario(resolve_scenario_path(name_or_path))
