"""parse-intent + solve on the sim scenes, judged by the ground truth (`photoagent eval`'s
metrics) against what each instruction asks; the solver's own guarantees; the CLI."""

from __future__ import annotations

import json
import math
import shutil
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from photoagent.artifacts import IntentArtifact, SolveArtifact
from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, Spherical, camera_center, look_at, project
from photoagent.reasoning.solver import anchor_frame, pose_at, reachable_alternatives
from photoagent.rundir import load_artifact
from photoagent.sim.evaluate import judge_checks
from stages.registry import get_stage, run_stage
from tests.conftest import worker_pool
from tests.instruction_cases import CASES, solve_case


@pytest.fixture(scope="module")
def solved(sensed_scenes, tmp_path_factory) -> list[dict[str, Any]]:
    """Every case solved as a user's run solves it: from the sensed capture and the
    learned detections."""
    root = tmp_path_factory.mktemp("solved")
    runs = [root / f"{i:02d}_{scene}" for i, (scene, _, _) in enumerate(CASES)]
    with worker_pool() as pool:
        return list(pool.map(solve_case, [sensed_scenes[s] for s, _, _ in CASES], runs,
                             [text for _, text, _ in CASES]))


# Cases the agent fails under judge v2, each with the open issue that owns it; a case
# listed here that passes fails the test, so the list cannot outlive its reason.
KNOWN_FAILURES = {
    ("cabin", "Shoot the pail from above."): "issue 41: solve gives up the worded phi 90 "
    "for 68 deg inside covered space (top-down is 75 deg or more)",
    ("dolls_confrontation", "A close-up of the block."): "issue 41: the close view is out "
    "of reach and uncovered, and solve falls back halfway to a capture view (span 0.26)",
    ("robodog_factory", "The robot dog from behind."): "issue 41: no path behind the dog "
    "in the planning scene (the floor and space there unseen); solve takes the best view "
    "within reach (az -138) and asks to look first, which `photoagent run` does",
    ("teddy_lab", "A top-down shot of the mug."): "issue 42: the learned model calls "
    "teddy_lab's mug a block, so the instruction names nothing detected",
}


@pytest.mark.slow
def test_solved_poses_meet_the_instructions_on_the_sim_scenes(solved):
    """At least 20 instructions across the scenes, each judged by the truth with the
    judge's own checks (photoagent/sim/evaluate.py `judge_checks`, judge v2: every named
    object visible too). Every solved pose is reachable for the sim arm."""
    assert len(CASES) >= 20
    failures, known = [], []
    for (scene, text, checks), result in zip(CASES, solved, strict=True):
        if "error" in result:
            failed = [result["error"]]
        else:
            assert result["reachability"]["reachable"], (scene, text)
            objects = result["solved"]["objects"]
            failed = [name for name, ok in judge_checks([list(c) for c in checks],
                                                        objects).items() if not ok]
        if (scene, text) in KNOWN_FAILURES and failed:
            known.append((scene, text))
        elif (scene, text) in KNOWN_FAILURES:
            failures.append(f"{scene}: {text!r} passes now: take it off KNOWN_FAILURES")
        elif failed and "error" in result:
            failures.append(f"{scene}: {text!r}: {result['error']}")
        elif failed:
            metrics = objects[checks[0][1]]
            failures.append(f"{scene}: {text!r}: {', '.join(failed)}: uv {metrics['center_uv']}"
                            f", az {metrics['azimuth_deg']:.0f}, el "
                            f"{metrics['elevation_deg']:.0f}, area {metrics['area_frac']:.3f}")
    assert not failures, "\n".join(failures)
    assert len(known) == len(KNOWN_FAILURES)


def test_the_servo_puts_the_anchor_at_uv_at_distance_rho0_over_s():
    K = Intrinsics.from_fov(640, 480, 42.0)
    servo = load_config()["solve"]["servo"]
    reference = look_at(np.array([1.0, 0.2, 1.2]), np.array([0.0, 0.0, 0.8]))
    frame = anchor_frame(np.array([0.1, -0.2, 0.8]), math.radians(40.0), reference)
    for uv in [(0.5, 0.5), (0.25, 0.7), (0.8, 0.2)]:
        x = Spherical(frame.rho0 / 1.7, math.radians(-30), math.radians(35))
        _, result = pose_at(frame, x, uv, K, servo)
        pixel, _ = project(frame.point, result.T_world_cam, K)
        assert np.allclose(K.to_normalized(pixel[0]), uv, atol=1.0 / 640)
        distance = np.linalg.norm(camera_center(result.T_world_cam) - frame.point)
        assert distance == pytest.approx(frame.rho0 / 1.7)


def test_alternatives_go_along_rho_then_phi_then_theta():
    x = Spherical(1.0, 0.0, math.radians(30))
    changes = [c for c, _ in reachable_alternatives(x, [0.1], [10.0], [15.0])]
    assert changes == ["rho +10%", "rho -10%", "phi +10 deg", "phi -10 deg", "theta +15 deg",
                       "theta -15 deg"]


def test_an_out_of_reach_pose_is_replaced_by_the_best_reachable_one(scenes, tmp_path):
    """g asks for a view five times farther than the first one: outside the workspace
    box, so solve brings it inside along its line of sight (or steps along rho), checks
    it as execute will, and says in words and figures what the photo gives up."""
    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    config = load_config(cli_overrides=["parse-intent.instruction=A close-up of the teddy.",
                                        "solve.alternatives_rho_fraction=[0.4, 0.6, 0.75]"])
    run_stage(get_stage("parse-intent"), run, config)
    intent_file = run / IntentArtifact.FILE
    data = json.loads(intent_file.read_text())
    data["g"]["s"] = 0.2
    intent_file.write_text(json.dumps(data))
    run_stage(get_stage("solve"), run, config)
    solved = load_artifact(run, SolveArtifact)
    reach = solved.model_extra["reachability"]
    assert reach["reachable"] and reach["change"] != "as solved"
    assert not reach["tried"][0]["feasible"] and reach["tried"][0]["reason"]
    assert solved.x_star.rho < solved.model_extra["x0"]["rho"]
    safety = config["execute"]["safety"]
    eye = np.array(solved.T_star)[:3, 3]
    assert np.all(eye >= safety["workspace_min"]) and np.all(eye <= safety["workspace_max"])
    tradeoff = solved.model_extra["tradeoff"]
    assert not tradeoff["worded_view_met"] and tradeoff["refused"]["check"] in (
        "workspace", "reach")
    assert tradeoff["chosen"]["change"] == reach["change"] and "asked:" in tradeoff["statement"]
    assert tradeoff["asked"]["score"] is not None and tradeoff["chosen"]["score"] is not None
    assert reach["ik"]["path"] and reach["cost"]["duration_s"] > 0  # planned as execute will
    assert (run / "solve/preview.png").exists()


def test_cli_instruction_override_leaves_run_yaml_alone(scenes, tmp_path):
    from stages.cli import app

    run = tmp_path / "run"
    shutil.copytree(scenes["cup_can"], run)
    before = (run / "run.yaml").read_text()
    text = "Centre the mug: then the duck on the right."
    result = CliRunner().invoke(app, ["parse-intent", str(run), "--instruction", text])
    assert result.exit_code == 0, result.output
    assert (run / "run.yaml").read_text() == before
    intent = load_artifact(run, IntentArtifact)
    assert intent.instruction == text and intent.anchor == "cup_1"
    assert intent.criteria.placements[1].object == "duck_1"
    result = CliRunner().invoke(app, ["parse-intent", str(run), "--instruction",
                                      "Photograph the cat."])
    assert result.exit_code == 2 and "names 'cat'" in result.output
    assert load_artifact(run, IntentArtifact).instruction == text


def test_a_reference_photo_is_measured_copied_and_followed(scenes, tmp_path):
    import cv2

    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    photo = tmp_path / "like_this.png"
    image = np.full((300, 400, 3), 210, np.uint8)
    cv2.circle(image, (290, 110), 60, (40, 60, 160), -1)  # a subject upper right
    cv2.imwrite(str(photo), image)
    config = load_config(cli_overrides=["parse-intent.instruction=The teddy, like the reference.",
                                        f"parse-intent.reference={photo}"])
    run_stage(get_stage("parse-intent"), run, config)
    intent = load_artifact(run, IntentArtifact)
    measured = intent.model_extra["reference"]["measured"]
    assert measured["center_uv"] == pytest.approx([290 / 400, 110 / 300], abs=0.01)
    assert (intent.g.u, intent.g.v) == pytest.approx(measured["center_uv"])
    assert (run / "parse-intent/reference.png").exists()
    config = load_config(cli_overrides=["parse-intent.instruction=The teddy, like the reference.",
                                        f"parse-intent.reference={tmp_path / 'missing.png'}"])
    with pytest.raises(InputError, match="missing.png: reference photo not found"):
        run_stage(get_stage("parse-intent"), run, config)
    assert load_artifact(run, IntentArtifact).g == intent.g  # the earlier intent is kept
