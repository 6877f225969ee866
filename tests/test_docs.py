"""The documentation stays true: the reference pages written from the code are up to
date, and the README stays a page a newcomer reads in five minutes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("docs_generate", ROOT / "docs" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GENERATE = _generator()


@pytest.mark.parametrize("name", sorted(GENERATE.PAGES))
def test_a_generated_reference_page_is_up_to_date(name):
    written = (GENERATE.REFERENCE / name).read_text()
    assert written == GENERATE.PAGES[name](), (
        f"docs/pages/reference/{name} is out of date: run `python docs/generate.py`")


def test_the_configuration_page_names_every_key_with_its_range():
    page = GENERATE.config_page()
    assert "| `reflect.K` | int (>= 0, <= 100) | `3` |" in page
    assert "| `capture.views` | int (>= 2, <= 64) |" in page


def test_the_readme_is_short():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines; move detail to docs/pages/"
