"""The command line as a user meets it: help, not-implemented stages, status, errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from photoagent.errors import InputError, NotImplementedStage
from stages import registry
from stages.cli import app

runner = CliRunner()


def test_help_lists_the_seven_stages_run_and_status():
    result = subprocess.run(
        [sys.executable, "-m", "stages.cli", "--help"], capture_output=True, text=True, check=True
    )
    for command in (*registry.PIPELINE, "run", "status", "init"):
        assert f" {command} " in result.stdout


def test_init_writes_the_embedded_default_run(tmp_path):
    run = tmp_path / "r"
    result = runner.invoke(app, ["init", str(run)])
    assert result.exit_code == 0, result.output
    spec = yaml.safe_load((run / "run.yaml").read_text())
    assert spec == {"instruction": "Give the teddy bear a close-up shot.", "scene": "teddy_lab"}
    first = (run / "run.yaml").read_text()
    kept = runner.invoke(app, ["init", str(run), "--instruction", "A full shot."])
    assert kept.exit_code == 2 and "--force" in kept.output
    assert (run / "run.yaml").read_text() == first  # the earlier instruction is not lost
    runner.invoke(app, ["init", str(run), "--instruction", "A full shot.", "-o", "reflect.K=4",
                        "--force"])
    assert (run / "run.yaml.1").read_text() == first
    runner.invoke(app, ["init", str(run), "-o", "reflect.K=5"])
    spec = yaml.safe_load((run / "run.yaml").read_text())
    assert spec["instruction"] == "A full shot." and spec["overrides"] == ["reflect.K=5"]
    bad = runner.invoke(app, ["init", str(run), "-o", "reflect.kk=5"])
    assert bad.exit_code == 2 and "reflect.kk" not in (run / "run.yaml").read_text()


def test_a_stage_not_built_yet_exits_with_its_own_code(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "_REGISTRY", {})
    monkeypatch.setattr(registry.importlib, "import_module", _no_module)
    result = runner.invoke(app, ["reflect", str(tmp_path / "r"), "--scene", "teddy_lab"])
    assert result.exit_code == NotImplementedStage.exit_code
    assert "stage 'reflect' is not implemented yet" in result.output
    result = runner.invoke(app, ["run", str(tmp_path / "r")])
    assert result.exit_code == NotImplementedStage.exit_code
    assert "not available: capture, reconstruct" in result.output


def _no_module(name: str):
    raise ModuleNotFoundError(f"No module named '{name}'", name=name)


def test_errors_are_one_line_and_tracebacks_need_debug(tmp_path):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "run.yaml").write_text("scene: teddy_lab\n")
    result = runner.invoke(app, ["status", str(tmp_path / "r"), "-o", "reflect.kk=1"])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1
    assert lines[0].startswith("error: -o 'reflect.kk=1': unknown config key 'reflect.kk' "
                               "(known here: K, critic, delta_phi_deg,")
    debug = runner.invoke(app, ["--debug", "status", str(tmp_path / "r"), "-o", "reflect.kk=1"])
    assert "Traceback" in debug.output


@pytest.mark.parametrize(("args", "words"), [
    (["--scene", "no_such_scene"], "unknown scene 'no_such_scene'"),
    (["--source", "folder:/no/such/folder"], "expected folder:DIR"),
    (["--source", "kinect"], "expected sim, folder:DIR, realsense or opencv:N"),
])
def test_init_refuses_a_scene_or_source_that_cannot_be_captured(tmp_path, args, words):
    run = tmp_path / "r"
    result = runner.invoke(app, ["init", str(run), *args])
    assert result.exit_code == 2 and words in " ".join(result.output.split())
    assert not run.exists()


def test_init_on_a_file_names_it(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("mine")
    result = runner.invoke(app, ["init", str(path)])
    assert result.exit_code == 2 and "is a file, expected a run directory" in result.output
    assert path.read_text() == "mine"


def test_status_shows_every_stage(tmp_path):
    run = tmp_path / "r"
    runner.invoke(app, ["init", str(run)])
    result = runner.invoke(app, ["status", str(run)])
    assert result.exit_code == 0, result.output
    for name in registry.PIPELINE:
        assert name in result.output
    assert "missing" in result.output


def test_status_of_a_run_without_run_yaml_says_how_to_make_one(tmp_path: Path):
    result = runner.invoke(app, ["status", str(tmp_path / "nothing")])
    assert result.exit_code == 2 and "photoagent init" in result.output


def test_a_switch_needs_no_value_and_unknown_flags_list_the_known_ones():
    from stages.cli import _flag_overrides

    assert _flag_overrides("execute", ["--yes"]) == ["execute.confirmed=true"]
    with pytest.raises(InputError, match="its own flags: --yes"):
        _flag_overrides("execute", ["--force-move"])


def test_report_shows_what_a_run_has_so_far(tmp_path):
    run = tmp_path / "r"
    runner.invoke(app, ["init", str(run), "--scene", "teddy_lab"])
    result = runner.invoke(app, ["report", str(run)])
    assert result.exit_code == 0 and "report" in result.output
    page = (run / "report.html").read_text()
    assert "Give the teddy bear a close-up shot." in page and "not executed yet" in page


def test_the_report_names_a_folder_capture_by_its_source_not_a_sim_scene(tmp_path):
    """A run made by `init` for the default scene, then captured from a folder: the
    report's header says where the views came from."""
    from tests.test_capture import make_folder

    run, folder = tmp_path / "r", tmp_path / "photos"
    make_folder(folder, missing=0, unreadable=0)
    runner.invoke(app, ["init", str(run)])
    result = runner.invoke(app, ["capture", str(run), "--source", f"folder:{folder}"])
    assert result.exit_code == 0, result.output
    assert runner.invoke(app, ["report", str(run)]).exit_code == 0
    page = (run / "report.html").read_text()
    assert f"folder:{folder}" in page and "teddy_lab" not in page
