"""The execute stage on the simulated arm: the reflected pose is reached within 5 mm and
1 deg and photographed by the true scene renderer; unreachable and colliding poses are
refused before anything moves; a real arm (its RTDE calls replaced) dry-runs unless
told --yes."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from photoagent import handeye
from photoagent.artifacts import CaptureArtifact, ExecuteArtifact, ReflectArtifact
from photoagent.config import load_config
from photoagent.geometry import Intrinsics, look_at
from photoagent.images import read_rgb
from photoagent.robots import open_robot
from photoagent.robots.safety import Limits, Refused, SceneClearance, check_motion
from photoagent.rundir import load_artifact
from photoagent.sim.evaluate import check, evaluate_pose
from photoagent.sim.scene import load_scene
from photoagent.views import sim_arm_start
from photoagent.world.gaussians import read_points
from stages.registry import get_stage, run_stage
from tests.test_robots import fake_rtde

TEDDY = "Give the teddy bear a close-up shot."


@pytest.fixture(scope="module")
def reflected(sensed_scenes, tmp_path_factory):
    """teddy_lab up to reflect, once for this module, as a user's run: sensed, learned
    perception."""
    run = tmp_path_factory.mktemp("execute") / "teddy"
    shutil.copytree(sensed_scenes["teddy_lab"], run)
    config = load_config(cli_overrides=[f"parse-intent.instruction={json.dumps(TEDDY)}"])
    for stage in ("parse-intent", "solve", "reflect"):
        run_stage(get_stage(stage), run, config)
    return run


def fresh(reflected, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(reflected, run)
    return run


def test_handheld_says_where_to_stand_and_shows_the_view_and_the_map(reflected, tmp_path):
    """No arm: nothing moves; the guidance is T* seen from the first photo's camera, the
    preview is reflect's render at T*, the map and the baseline photo are written."""
    from photoagent.geometry import camera_center
    from photoagent.robots.handheld import relative_move

    run = fresh(reflected, tmp_path)
    run_stage(get_stage("execute"), run, load_config(cli_overrides=["execute.driver=handheld"]))
    executed = load_artifact(run, ExecuteArtifact)
    extra = executed.model_extra
    assert executed.driver == "handheld" and executed.photo is None
    reflect = load_artifact(run, ReflectArtifact)
    capture = load_artifact(run, CaptureArtifact)
    T_first = np.array(capture.frames[capture.reference_view or 0].T_world_cam)
    right, forward, up, *_ = relative_move(T_first, np.array(reflect.T_star))
    guidance = extra["guidance"]
    assert guidance["unit"] == "m" and guidance["text"].startswith("Stand ")
    assert (guidance["right"], guidance["forward"], guidance["up"]) == pytest.approx(
        (right, forward, up), abs=1e-4)
    assert np.linalg.norm([right, forward, up]) == pytest.approx(np.linalg.norm(
        camera_center(np.array(reflect.T_star)) - camera_center(T_first)), abs=1e-6)
    assert np.array_equal(read_rgb(run / extra["preview"]), read_rgb(run / reflect.chosen.image))
    assert read_rgb(run / extra["map"]).shape[2] == 3
    assert np.array_equal(read_rgb(run / extra["baseline"]),
                          read_rgb(run / capture.frames[capture.reference_view or 0].rgb))


def test_the_sim_arm_reaches_the_reflected_pose_and_takes_the_photo(reflected, tmp_path):
    run = fresh(reflected, tmp_path)
    run_stage(get_stage("execute"), run, load_config())
    executed = load_artifact(run, ExecuteArtifact)
    assert executed.driver == "sim" and not executed.dry_run
    assert executed.pos_err_m < 0.005 and executed.rot_err_deg < 1.0
    assert np.allclose(executed.T_target, load_artifact(run, ReflectArtifact).T_star)
    photo, baseline = read_rgb(run / executed.photo), read_rgb(run / "execute/baseline.png")
    capture = load_artifact(run, CaptureArtifact)
    assert photo.shape == baseline.shape == (capture.intrinsics.height,
                                            capture.intrinsics.width, 3)
    assert np.array_equal(baseline, read_rgb(run / capture.frames[0].rgb))
    K = Intrinsics.from_json(capture.intrinsics.model_dump())
    scene, first = load_scene(capture.scene, capture.seed), \
        np.array(capture.frames[0].T_world_cam)
    # The photo shows what reflect chose: the teddy as at T* (judged where the camera
    # truly was), whole and clear. Whether T* is a close-up by the judge is solve's and
    # reflect's to meet (tests/test_solve.py lists it under issue 41).
    true_pose = np.array(json.loads((run / "execute/truth/pose.json").read_text())["T_world_cam"])
    teddy = evaluate_pose(scene, true_pose, K, first)["objects"]["teddy bear"]
    chosen = evaluate_pose(scene, np.array(executed.T_target), K, first)["objects"]["teddy bear"]
    assert abs(teddy["span"] - chosen["span"]) < 0.05 and teddy["whole_in_frame"], teddy
    assert teddy["occluded_frac"] < 0.05 and check("visible", teddy), teddy
    assert all(w["valid"] and w["in_workspace"] for w in executed.model_extra["waypoints"])
    # It took T* as reflect's arm did (reflect.json records that base and those joints).
    took = load_artifact(run, ReflectArtifact).model_extra["validation"]
    assert took["reachable"]
    assert np.allclose(executed.model_extra["base"][:2], took["base"][:2], atol=1e-6)
    # Before the photo, its depth was registered to the world model: on T* by then.
    registered = executed.model_extra["registration"]
    assert executed.model_extra["reached_by"] == "registration"
    assert registered[-1]["registered"] and registered[-1]["fitness"] > 0.8
    assert registered[-1]["off_target_mm"] <= 1000 * load_config()[
        "execute"]["registration"]["tolerance_m"] + 1e-9


def sim_arm(run):
    config = load_config()
    capture = load_artifact(run, CaptureArtifact)
    points = read_points(run / "reconstruct/points.ply")
    T_flange_cam = handeye.transform_from_config(config["robot"]["camera_mount"])
    return (open_robot("sim", config, sim_arm_start(capture, run), run / "reconstruct/points.ply"),
            Limits.from_config(config["execute"]["safety"]),
            SceneClearance(points, T_flange_cam, "points.ply"))


def test_unreachable_and_colliding_poses_are_refused_before_any_motion(reflected):
    robot, limits, clearance = sim_arm(reflected)
    teddy = np.array(json.loads((reflected / "parse-intent/intent.json").read_text())
                     ["anchor_point_world"])
    beyond_reach = look_at(np.array([teddy[0] + 0.3, teddy[1], 1.98]), teddy)  # too high
    inside_teddy = look_at(teddy + [0.01, 0.0, 0.0], teddy)
    # The camera in the table's top (0.7 m), which the world model's points hold.
    in_table_top = look_at(np.array([teddy[0] + 0.25, teddy[1], 0.69]), teddy)
    with robot:
        start, base = robot.camera_pose(), robot.base()
        for target, why in [(beyond_reach, "cannot take it"),
                            (inside_teddy, "from the scene's points"),
                            (in_table_top, "from the scene's points")]:
            with pytest.raises(Refused, match=why):
                check_motion(robot, target, limits, clearance)
            assert np.allclose(robot.camera_pose(), start) and np.allclose(robot.base(), base)


def test_a_refused_motion_leaves_the_run_as_it_was(reflected, tmp_path):
    run = fresh(reflected, tmp_path)
    path = run / ReflectArtifact.FILE
    data = json.loads(path.read_text())
    T = np.array(data["T_star"])
    T[2, 3] += 1.2  # above the arm's reach
    data["T_star"] = T.tolist()
    path.write_text(json.dumps(data))
    with pytest.raises(Refused) as refused:
        run_stage(get_stage("execute"), run, load_config())
    assert refused.value.exit_code == 7 and not (run / "execute").exists()
    assert load_artifact(run, ReflectArtifact).T_star == T.tolist()


def test_a_real_arm_dry_runs_unless_told_yes(reflected, tmp_path, monkeypatch):
    run = fresh(reflected, tmp_path)
    config = load_config()
    mount = handeye.transform_from_config(config["robot"]["camera_mount"])
    first_view = np.array(load_artifact(run, CaptureArtifact).frames[0].T_world_cam)
    calls = fake_rtde(monkeypatch, handeye.flange_target(first_view, mount))
    run_stage(get_stage("execute"), run, load_config(cli_overrides=["execute.driver=ur"]))
    dry = load_artifact(run, ExecuteArtifact)
    assert dry.dry_run and dry.T_reached is None and dry.photo is None
    assert not [c for c in calls["control"] if c[0] == "moveL"]
    assert [c for c in calls["control"] if c[0] == "isPoseWithinSafetyLimits"]

    run_stage(get_stage("execute"), run,
              load_config(cli_overrides=["execute.driver=ur", "execute.confirmed=true"]))
    moved = load_artifact(run, ExecuteArtifact)
    assert not moved.dry_run and [c for c in calls["control"] if c[0] == "moveL"]
    assert moved.pos_err_m < 1e-6 and moved.photo is None  # no camera configured


def found_in(screenshot: np.ndarray, image: np.ndarray) -> float:
    """The best normalised correlation of `image`, at any of a range of scales, in the
    screenshot (both grey, at half size)."""
    import cv2

    page = cv2.cvtColor(cv2.resize(screenshot, None, fx=0.5, fy=0.5), cv2.COLOR_RGB2GRAY)
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    best = 0.0
    for scale in np.linspace(0.3, 0.6, 16):  # the page shows photos at 60-120% of 640 px
        template = cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        if template.shape[0] < page.shape[0] and template.shape[1] < page.shape[1]:
            best = max(best, float(cv2.matchTemplate(page, template,
                                                     cv2.TM_CCOEFF_NORMED).max()))
    return best


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="needs Debian's chromium (make sysdeps installs it)")
def test_the_report_shows_both_photos_in_a_headless_browser(reflected, tmp_path):
    import subprocess

    from photoagent.report import write_report

    run = fresh(reflected, tmp_path)
    run_stage(get_stage("execute"), run, load_config())
    report = write_report(run)
    text = report.read_text()
    assert "http" not in text.replace("http-equiv", "")  # self-contained: nothing to fetch
    assert TEDDY in text and "Stage timings" in text and "reflect" in text
    shot = tmp_path / "report.png"
    subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu",
                    "--hide-scrollbars", "--window-size=1280,2400", f"--screenshot={shot}",
                    report.as_uri()], check=True, capture_output=True, timeout=120)
    screenshot = read_rgb(shot)
    photo = read_rgb(run / "execute/photo.png")
    scores = [found_in(screenshot, image) for image in
              (photo, read_rgb(run / "execute/baseline.png"), photo[::-1].copy())]
    assert scores[0] > 0.9 and scores[1] > 0.9, scores
    assert scores[2] < 0.7, scores  # the photo upside down is not on the page
