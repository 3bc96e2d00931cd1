"""The README's tables are the registries', so the documentation cannot drift."""
import re
from pathlib import Path

import yaml

from doc_msgs_py.policies import policy_table_markdown
from doc_msgs_py.scenario import parse_scenario
from doc_msgs_py.scenario_schema import schema_table_markdown
from doc_msgs_py.topics import topic_table_markdown

README = (Path(__file__).resolve().parents[2] / 'README.md').read_text()


def test_readme_topic_table_matches_registry():
    assert topic_table_markdown() in README


def test_readme_scenario_key_table_matches_schema():
    assert schema_table_markdown() in README


def test_readme_minimal_scenario_is_valid_short_and_uses_the_control_defaults():
    block = re.search(r'<!-- minimal-scenario -->\n```yaml\n(.*?)```', README, re.S).group(1)
    assert len(block.strip().splitlines()) <= 12
    data = yaml.safe_load(block)
    assert 'control' not in data
    s = parse_scenario(data)
    assert s.control.law == 'doc' and s.control.feedforward


def test_readme_policy_table_matches_registry():
    assert policy_table_markdown() in README
