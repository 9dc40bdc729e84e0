"""README.md and docs/interfaces.md stay true: the parameter tables are the declared parameters."""

import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _tables_module():
    spec = importlib.util.spec_from_file_location(
        'parameter_tables', REPO / 'scripts' / 'parameter_tables.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_parameter_tables_match_the_declarations():
    tables = _tables_module()
    text = (REPO / 'docs' / 'interfaces.md').read_text()
    assert tables.updated(text) == text, \
        'docs/interfaces.md parameter tables are stale: run `python scripts/parameter_tables.py`'


def test_readme_gives_the_two_commands():
    text = (REPO / 'README.md').read_text()
    assert 'make demo' in text and 'make test' in text
