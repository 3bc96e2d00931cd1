"""The four packages depend one way (README "Layout"): doc_msgs_py ← doc_planner ← doc_agents ← doc_swarm.
Checked on the source: no module imports a higher package, every package.xml declares exactly the
packages its code imports, and the README's layout lists exactly the modules in the tree."""
import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ('doc_msgs_py', 'doc_planner', 'doc_agents', 'doc_swarm')
# import name → rosdep key, for the third-party modules the code imports
ROSDEP = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
          'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm'}
PIP_ONLY = {'mcap', 'rosbags'}        # no rosdep key: requirements.txt (the recorder imports them lazily)


def imported_top_levels(package: str) -> dict:
    """top-level module → the files of ``package`` that import it (including imports inside functions)."""
    found: dict = {}
    sources = [*(ROOT / 'src' / package / package).glob('*.py'), *(ROOT / 'src' / package / 'launch').glob('*.py')]
    for path in sorted(sources):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                found.setdefault(name.split('.')[0], set()).add(path.name)
    return found


def declared_dependencies(package: str) -> set:
    xml = (ROOT / 'src' / package / 'package.xml').read_text()
    return set(re.findall(r'<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>', xml))


@pytest.mark.parametrize('package', LAYERS)
def test_no_module_imports_a_higher_package(package):
    level = LAYERS.index(package)
    upward = {name: files for name, files in imported_top_levels(package).items()
              if name in LAYERS and LAYERS.index(name) > level}
    assert upward == {}, f'{package} imports higher packages: {upward}'


@pytest.mark.parametrize('package', LAYERS)
def test_manifest_declares_exactly_what_the_code_imports(package):
    third_party = {name for name in imported_top_levels(package)
                   if name not in sys.stdlib_module_names and name != package and name not in PIP_ONLY}
    expected = {ROSDEP.get(name, name) for name in third_party}
    assert declared_dependencies(package) == expected


def test_pip_only_imports_are_pinned_in_requirements():
    requirements = (ROOT / 'requirements.txt').read_text().lower()
    for name in PIP_ONLY:
        assert name in requirements


def test_readme_layout_lists_every_module_in_its_package():
    readme = (ROOT / 'README.md').read_text()
    layout = re.search(r'<!-- layout -->\n(.*?)<!-- /layout -->', readme, re.S).group(1)
    for package in LAYERS:
        row = re.search(rf'^\| `{package}` \|.*\| (.*) \|$', layout, re.M)
        assert row, f'no layout row for {package}'
        listed = set(re.findall(r'`([a-z_]+)`', row.group(1)))
        modules = {p.stem for p in (ROOT / 'src' / package / package).glob('*.py') if p.stem != '__init__'}
        assert listed == modules, f'{package}: README lists {sorted(listed - modules)} not in the tree, ' \
                                  f'misses {sorted(modules - listed)}'
