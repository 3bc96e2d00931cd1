"""The README's topic table is the registry's, so the documentation cannot drift."""
from pathlib import Path

from doc_msgs_py.topics import topic_table_markdown


def test_readme_topic_table_matches_registry():
    readme = (Path(__file__).resolve().parents[2] / 'README.md').read_text()
    assert topic_table_markdown() in readme
