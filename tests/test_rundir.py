"""The run-directory contract: refusals with their messages, staleness, skipping, locks and
interrupted writes, exercised through two small stages that follow the real interface."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from photoagent.artifacts import CaptureArtifact, ReconstructArtifact
from photoagent.errors import CorruptOutput, InputError, StageBusy, StaleArtifact
from photoagent.rundir import (
    RunSpec,
    StageInputs,
    atomic_write_text,
    load_artifact,
    save_run_spec,
    stage_lock,
)
from stages import registry
from stages.registry import Stage, run_stage

CONFIG: dict[str, Any] = {"capture": {"views": 1}, "reconstruct": {"steps": 10}}


def capture_main(conf: dict, inputs: StageInputs, out: Path) -> CaptureArtifact:
    scene = inputs.run_field("scene")
    (out / "rgb").mkdir()
    (out / "rgb" / "0000.png").write_bytes(b"pixels of " + scene.encode())
    return CaptureArtifact(
        intrinsics={"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 32, "cy": 24},
        frames=[{"rgb": "capture/rgb/0000.png", "T_world_cam": np.eye(4).tolist()}],
        source="sim",
        scene=scene,
    )


def reconstruct_main(conf: dict, inputs: StageInputs, out: Path) -> ReconstructArtifact:
    capture = inputs.artifact(CaptureArtifact)
    pixels = inputs.file(capture.frames[0].rgb).read_bytes()
    if conf["reconstruct"].get("interrupt"):
        (out / "gaussians.ply").write_text("half a file")
        raise KeyboardInterrupt
    (out / "gaussians.ply").write_bytes(pixels)
    return ReconstructArtifact(
        num_gaussians=len(pixels), heldout={"psnr": 30.0, "ssim": 0.9, "views": [0]}, init="test",
        resolution=[4, 4], background=[0.5, 0.5, 0.5],
    )


CAPTURE = Stage("capture", "test capture", CaptureArtifact, (), capture_main, run_fields=("scene",))
RECONSTRUCT = Stage(
    "reconstruct", "test reconstruct", ReconstructArtifact, (CaptureArtifact,), reconstruct_main
)


@pytest.fixture
def run_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(registry, "_REGISTRY", {"capture": CAPTURE, "reconstruct": RECONSTRUCT})
    run = tmp_path / "run01"
    run.mkdir()
    save_run_spec(run, RunSpec(scene="teddy_lab", instruction="a close-up"))
    return run


def make_both(run: Path) -> None:
    assert run_stage(CAPTURE, run, CONFIG)
    assert run_stage(RECONSTRUCT, run, CONFIG)


def test_artifact_records_schema_inputs_config_and_timing(run_dir):
    make_both(run_dir)
    data = json.loads((run_dir / "reconstruct/reconstruct.json").read_text())
    assert data["schema"] == "photoagent.reconstruct/1"
    assert set(data["inputs"]) == {"capture/capture.json", "capture/rgb/0000.png"}
    assert all(len(h) == 64 for h in data["inputs"].values())
    assert data["config"] == {"reconstruct": {"steps": 10}}
    assert data["versions"]["photoagent"] and data["started"] and data["seconds"] >= 0
    capture = json.loads((run_dir / "capture/capture.json").read_text())
    assert list(capture["inputs"]) == ["run.yaml#scene"]


def test_missing_input_names_the_file_and_the_stage_that_makes_it(run_dir):
    with pytest.raises(InputError) as e:
        run_stage(RECONSTRUCT, run_dir, CONFIG)
    message = str(e.value)
    assert "capture/capture.json: missing" in message
    assert f"photoagent capture {run_dir}" in message
    assert not (run_dir / "reconstruct").exists()


def test_corrupt_json_is_refused(run_dir):
    make_both(run_dir)
    (run_dir / "capture/capture.json").write_text('{"schema": "photoagent.capture/2", "fr')
    with pytest.raises(InputError, match=r"capture/capture.json: corrupt JSON .*stage 'capture'"):
        load_artifact(run_dir, CaptureArtifact, check_inputs=False)


def test_foreign_schema_version_is_refused(run_dir):
    run_stage(CAPTURE, run_dir, CONFIG)
    path = run_dir / "capture/capture.json"
    data = json.loads(path.read_text())
    data["schema"] = "photoagent.capture/99"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as e:
        run_stage(RECONSTRUCT, run_dir, CONFIG)
    assert "field 'schema' is 'photoagent.capture/99', expected 'photoagent.capture/3'" in str(
        e.value
    )


def test_invalid_field_is_named(run_dir):
    run_stage(CAPTURE, run_dir, CONFIG)
    path = run_dir / "capture/capture.json"
    data = json.loads(path.read_text())
    data["frames"][0]["T_world_cam"][0][0] = 3.0  # no longer a rotation
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"field 'frames\.0\.T_world_cam'.*rotation"):
        load_artifact(run_dir, CaptureArtifact)


def test_changed_input_makes_the_artifact_stale(run_dir):
    make_both(run_dir)
    save_run_spec(run_dir, RunSpec(scene="cup_can", instruction="a close-up"))
    run_stage(CAPTURE, run_dir, CONFIG)  # new frames, recorded by capture
    with pytest.raises(StaleArtifact) as e:
        load_artifact(run_dir, ReconstructArtifact)
    assert "stale, its input capture/capture.json changed" in str(e.value)
    assert "photoagent reconstruct" in str(e.value)


def test_a_file_edited_behind_its_stage_is_corrupt_and_remade(run_dir):
    make_both(run_dir)
    frame = run_dir / "capture/rgb/0000.png"
    frame.write_bytes(b"edited by hand")
    with pytest.raises(CorruptOutput, match=f"{frame}: corrupt.*photoagent capture"):
        load_artifact(run_dir, CaptureArtifact)
    with pytest.raises(StaleArtifact, match="upstream .*0000.png: corrupt"):
        load_artifact(run_dir, ReconstructArtifact)
    heard: list[str] = []
    assert run_stage(CAPTURE, run_dir, CONFIG, on_rerun=heard.append)
    assert heard and "0000.png: corrupt" in heard[0]
    assert frame.read_bytes() == b"pixels of teddy_lab"
    run_stage(RECONSTRUCT, run_dir, CONFIG)
    load_artifact(run_dir, ReconstructArtifact)
    frame.unlink()
    with pytest.raises(CorruptOutput, match="0000.png: missing, though capture/capture.json"):
        load_artifact(run_dir, CaptureArtifact)


def test_staleness_reaches_through_upstream_artifacts(run_dir):
    """A new scene in run.yaml makes capture stale, so reconstruct is refused as input."""
    make_both(run_dir)
    save_run_spec(run_dir, RunSpec(scene="cup_can", instruction="a close-up"))
    with pytest.raises(StaleArtifact, match="run.yaml#scene changed"):
        load_artifact(run_dir, ReconstructArtifact)


def test_field_the_stage_does_not_read_does_not_make_it_stale(run_dir):
    make_both(run_dir)
    save_run_spec(run_dir, RunSpec(scene="teddy_lab", instruction="a wide shot"))
    load_artifact(run_dir, ReconstructArtifact)
    assert not run_stage(CAPTURE, run_dir, CONFIG)


def test_up_to_date_stage_is_skipped_and_reruns_on_change(run_dir):
    make_both(run_dir)
    assert not run_stage(RECONSTRUCT, run_dir, CONFIG)
    assert run_stage(RECONSTRUCT, run_dir, {**CONFIG, "reconstruct": {"steps": 20}})
    assert run_stage(RECONSTRUCT, run_dir, {**CONFIG, "reconstruct": {"steps": 20}}, force=True)
    save_run_spec(run_dir, RunSpec(scene="cup_can", instruction="a close-up"))
    assert run_stage(CAPTURE, run_dir, CONFIG)
    assert run_stage(RECONSTRUCT, run_dir, {**CONFIG, "reconstruct": {"steps": 20}})


def test_interrupted_stage_leaves_the_previous_artifacts_intact(run_dir):
    make_both(run_dir)
    before = {p: p.read_bytes() for p in (run_dir / "reconstruct").iterdir()}
    with pytest.raises(KeyboardInterrupt):
        run_stage(RECONSTRUCT, run_dir, {**CONFIG, "reconstruct": {"interrupt": True}})
    after = {p: p.read_bytes() for p in (run_dir / "reconstruct").iterdir()}
    assert after == before
    load_artifact(run_dir, ReconstructArtifact)
    assert not list(run_dir.glob(".reconstruct.partial*"))


def test_interrupted_atomic_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "intent.json"
    atomic_write_text(path, "old")

    def crash(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(path, "new")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["intent.json"]


def test_one_process_at_a_time_per_stage(run_dir):
    with stage_lock(run_dir, "capture"):
        with pytest.raises(StageBusy, match=f"stage 'capture' of {run_dir} is running in pid"):
            run_stage(CAPTURE, run_dir, CONFIG)
        with stage_lock(run_dir, "reconstruct"):  # other stages are not blocked
            pass
    assert run_stage(CAPTURE, run_dir, CONFIG)


def test_bad_run_yaml_names_the_field(run_dir):
    (run_dir / "run.yaml").write_text("scene: teddy_lab\nsed: 3\n")
    with pytest.raises(InputError, match=r"run.yaml: field 'sed'"):
        run_stage(CAPTURE, run_dir, CONFIG)


def test_a_stage_and_its_libraries_log_to_the_stage_log_not_the_terminal(tmp_path, capfd):
    """What a stage logs, and what a C++ library writes straight to file descriptor 2
    (pycolmap's glog), goes to <stage>/log.txt; the terminal hears none of it."""
    import logging
    import os

    from photoagent.stagelog import stage_log, warnings_logged

    log = tmp_path / "log.txt"
    with stage_log(log):
        logging.getLogger("photoagent.sources.folder").warning("image 0003.jpg missing")
        logging.getLogger("photoagent.world").info("triangulated 12 points")
        os.write(2, b"I20261222 feature_extraction.cc:498] === Feature extraction ===\n")
    os.write(2, b"after the stage\n")
    text = log.read_text()
    assert "image 0003.jpg missing" in text and "triangulated 12 points" in text
    assert "Feature extraction" in text and "after the stage" not in text
    err = capfd.readouterr().err
    assert "missing" not in err and "Feature extraction" not in err
    assert "after the stage" in err
    assert warnings_logged(log) == 1 and warnings_logged(tmp_path / "none.txt") == 0
