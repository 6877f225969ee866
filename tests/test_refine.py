"""Follow-ups (issue 21): `photoagent refine RUN WORDS --out NEW` on the teddy_lab sim
run, judged on the ground truth: "a bit closer" grows the teddy in the executed photo,
"more from the left" moves the camera to the left of where RUN's photo was taken (as seen
from that camera); the bounds keep solve and reflect from undoing either."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from photoagent.artifacts import IntentArtifact
from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.geometry import camera_center
from photoagent.reasoning.refine import read_refinement
from photoagent.report import render_report
from photoagent.rundir import load_artifact
from photoagent.sim.evaluate import evaluate_pose, true_cameras
from stages.parse_intent import make_refined_run
from stages.registry import get_stage, run_stage
from stages.tools import sim_truth, true_scene

TEDDY = "Give the teddy bear a close-up shot."
STAGES = ("parse-intent", "solve", "reflect", "execute")


def finish(run) -> None:
    config = load_config()
    for stage in STAGES:
        run_stage(get_stage(stage), run, config)


def truth_of(run) -> tuple[np.ndarray, dict]:
    """Where the camera really was for the photo, and the teddy's figures in it."""
    capture, truth = sim_truth(run)
    cameras = true_cameras(run, truth)
    result = evaluate_pose(true_scene(truth), cameras.executed, cameras.lens,
                           cameras.views[capture.reference_view or 0], "teddy bear")
    return cameras.executed, result["objects"]["teddy bear"]


@pytest.fixture(scope="module")
def photographed(scenes, tmp_path_factory):
    run = tmp_path_factory.mktemp("refine") / "teddy"
    shutil.copytree(scenes["teddy_lab"], run)
    config = load_config(cli_overrides=[f"parse-intent.instruction={json.dumps(TEDDY)}"])
    run_stage(get_stage("parse-intent"), run, config)
    for stage in STAGES[1:]:
        run_stage(get_stage(stage), run, load_config())
    return run


@pytest.mark.slow
def test_a_bit_closer_grows_the_subject_in_the_executed_photo(photographed, tmp_path):
    closer = make_refined_run(photographed, "a bit closer", tmp_path / "closer")
    finish(closer)
    intent = load_artifact(closer, IntentArtifact)
    assert intent.backend == "refine" and intent.anchor == load_artifact(
        photographed, IntentArtifact).anchor
    assert intent.view_bounds["rho_max"] is not None
    T_before, before = truth_of(photographed)
    T_after, after = truth_of(closer)
    assert after["area_frac"] > 1.1 * before["area_frac"]
    assert after["distance_m"] < before["distance_m"]
    assert "Follow-ups" in render_report(closer)


@pytest.mark.slow
def test_more_from_the_left_moves_the_camera_to_the_left_of_the_photo(photographed,
                                                                      tmp_path):
    left = make_refined_run(photographed, "more from the left", tmp_path / "left")
    finish(left)
    T_before, _ = truth_of(photographed)
    T_after, after = truth_of(left)
    seen = np.linalg.inv(T_before) @ np.append(camera_center(T_after), 1.0)  # OpenCV
    assert seen[0] < -0.03  # x right: the new camera stands to the left of the old one
    assert after["whole_in_frame"]


def test_a_follow_up_that_asks_nothing_is_refused_and_out_is_never_overwritten(
        photographed, tmp_path):
    vague = make_refined_run(photographed, "make it pop", tmp_path / "vague")
    with pytest.raises(InputError, match="no change"):
        run_stage(get_stage("parse-intent"), vague, load_config())
    with pytest.raises(InputError, match="exists"):
        make_refined_run(photographed, "closer", vague)


def test_follow_up_words_read_into_changes():
    assert read_refinement("a bit closer").rho_factor == pytest.approx(0.85)
    assert read_refinement("much further back").rho_factor > 1.5
    assert read_refinement("more from the left").dtheta_deg < 0  # the camera's left
    assert read_refinement("lower").dphi_deg < 0 and read_refinement("higher").dphi_deg > 0
    space = read_refinement("less empty space on the right")
    assert space.du > 0 and space.dtheta_deg == 0  # the subject toward the right
    assert read_refinement("include the mug").include == ["mug"]
    assert read_refinement("make it pop").empty


def test_a_run_not_yet_executed_is_refined_from_reflects_pose_and_render(photographed,
                                                                         tmp_path):
    from photoagent.artifacts import ReflectArtifact
    from photoagent.images import read_rgb

    reflected = tmp_path / "reflected"
    shutil.copytree(photographed, reflected, ignore=shutil.ignore_patterns("execute"))
    made = make_refined_run(reflected, "closer", tmp_path / "from_reflect")
    record = json.loads((made / "refine" / "previous.json").read_text())
    chosen = load_artifact(reflected, ReflectArtifact)
    assert record["pose_source"] == ReflectArtifact.FILE
    assert np.allclose(record["T_photo"], chosen.T_star)
    assert np.array_equal(read_rgb(made / "refine" / "previous.png"),
                          read_rgb(reflected / chosen.chosen.image))
