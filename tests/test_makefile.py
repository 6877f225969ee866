"""The Makefile encodes the pipeline's file dependency graph."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from stages import registry

ROOT = Path(__file__).resolve().parent.parent
RULE = re.compile(r"^%/([\w-]+)/([\w.]+): ([^|\n]*)", re.MULTILINE)


def dry_run(*args: str) -> list[str]:
    out = subprocess.run(
        ["make", "--no-print-directory", "-n", *args], cwd=ROOT, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.splitlines()


def stage_commands(lines: list[str], run: str) -> list[str]:
    pattern = re.compile(rf"photoagent ([\w-]+) {re.escape(run)}(\s|$)")
    return [m.group(1) for line in lines if (m := pattern.search(line))]


def test_make_n_execute_shows_the_full_chain(tmp_path):
    run = str(tmp_path / "runs" / "x")
    commands = stage_commands(dry_run("execute", f"RUN={run}"), run)
    assert commands == ["init", *registry.PIPELINE]


def test_make_n_runs_several_run_directories(tmp_path):
    runs = [str(tmp_path / "a"), str(tmp_path / "b")]
    lines = dry_run("-j2", "reconstruct", f"RUNS={' '.join(runs)}")
    for run in runs:
        assert stage_commands(lines, run) == ["init", "capture", "reconstruct"]


def makefile_graph() -> dict[str, set[str]]:
    text = (ROOT / "Makefile").read_text()
    return {
        f"{folder}/{name}": {p.removeprefix("%/") for p in prereqs.split()}
        for folder, name, prereqs in RULE.findall(text)
    }


@pytest.mark.parametrize("name", registry.PIPELINE)
def test_makefile_prerequisites_match_the_stage_declaration(name):
    if not registry.is_implemented(name):
        pytest.skip(f"stage {name} is not implemented yet")
    stage = registry.get_stage(name)
    expected = {cls.FILE for cls in stage.inputs} | ({"run.yaml"} if stage.run_fields else set())
    assert makefile_graph()[stage.artifact.FILE] == expected
