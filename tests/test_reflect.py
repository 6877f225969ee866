"""The reflect stage: Algorithm 1 step by step on a made-up score, the composition
critic's terms, and on the sim scenes: a view the solver got wrong (a block hides the
subject) is improved by the ground truth, a view it got right is not made worse.

The end-to-end tests (a view already right, the paper's scenes) start from a user's run:
sensed, with learned perception (`sensed_scenes`). The tests that set a wrong pose by
hand and ask the loop to mend it start from the simulator's labels (`scenes`,
`detected_run`): they test the loop and the critic apart from what perception misses
(the learned model does not find the box on the robot dog, nor its contents: issue 42),
and name the objects by the oracle's ids ("can_1")."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
import yaml

from photoagent.artifacts import (
    CaptureArtifact,
    Criteria,
    DetectionsArtifact,
    IntentArtifact,
    Placement,
    ReflectArtifact,
    SolveArtifact,
)
from photoagent.config import load_config
from photoagent.geometry import Intrinsics, Spherical, look_at
from photoagent.reasoning import critic
from photoagent.reasoning.reflect import (
    REQUIREMENT_MET,
    REQUIREMENTS,
    Iteration,
    ReflectResult,
    Scored,
    Skipped,
    choose,
    perturbations,
    reflect,
)
from photoagent.rundir import RunSpec, load_artifact
from photoagent.sim.evaluate import evaluate_pose
from photoagent.sim.scene import SCENES_DIR, load_scene
from stages.registry import get_stage, run_stage
from tests.conftest import detected_run

DEG = math.radians(1)


def peak_score(target: Spherical):
    """A made-up critic: 5 at `target`, one point off per 8 deg of theta away from it."""
    calls = []

    def evaluate(x: Spherical, change: str, current) -> Scored:
        calls.append(x)
        score = 5.0 - abs(x.theta - target.theta) / (8 * DEG)
        return Scored(x, max(1.0, score), change)

    return evaluate, calls


def test_algorithm_1_climbs_single_axis_steps_and_returns_the_global_best():
    evaluate, calls = peak_score(Spherical(1.0, 22 * DEG, 0.3))
    result = reflect(Spherical(1.0, 0.0, 0.3), evaluate, iterations=3, epsilon=0.2,
                     d_rho_fraction=0.1, d_theta=8 * DEG, d_phi=8 * DEG)
    assert len(result.iterations) == 3 and all(len(i.candidates) == 7 for i in result.iterations)
    assert [round(i.candidates[i.best].x.theta / DEG) for i in result.iterations] == [8, 16, 24]
    assert round(result.best.x.theta / DEG) == 24 and result.stopped == "K = 3 iterations"
    assert len(calls) == len({(c.rho, c.theta, c.phi) for c in calls})  # nothing rendered twice


def test_algorithm_1_stops_when_the_gain_is_below_epsilon():
    evaluate, _ = peak_score(Spherical(1.0, 0.0, 0.3))
    result = reflect(Spherical(1.0, 0.0, 0.3), evaluate, 3, 0.2, 0.1, 8 * DEG, 8 * DEG)
    assert len(result.iterations) == 1 and result.stopped.startswith("gain 0.00")
    assert result.best.x == Spherical(1.0, 0.0, 0.3)


def test_no_iterations_keep_x0_scored():
    """K = 0 (reflection off) keeps the solved pose, scored, instead of failing."""
    evaluate, calls = peak_score(Spherical(1.0, 20 * DEG, 0.3))
    result = reflect(Spherical(1.0, 0.0, 0.3), evaluate, 0, 0.2, 0.1, 8 * DEG, 8 * DEG)
    assert result.best.x == Spherical(1.0, 0.0, 0.3) and len(calls) == 1
    assert result.stopped == "K = 0 iterations"


def test_infeasible_candidates_are_skipped_not_scored():
    evaluate, _ = peak_score(Spherical(1.0, 20 * DEG, 0.3))

    def arm_limited(x, change, current):
        return Skipped(x, "unreachable") if x.theta > 1 * DEG else evaluate(x, change, current)

    result = reflect(Spherical(1.0, 0.0, 0.3), arm_limited, 3, 0.2, 0.1, 8 * DEG, 8 * DEG)
    skipped = [c for c in result.iterations[0].candidates if isinstance(c, Skipped)]
    assert [c.x.theta / DEG for c in skipped] == pytest.approx([8.0])
    assert result.best.x.theta <= 0  # the better side was out of reach


def _candidate(rng: np.random.Generator, i: int) -> Scored:
    """A made-up scored candidate: a score, a coverage verdict and requirement terms
    that are met (0) or broken, at random."""
    terms = {t: float(rng.choice([0.0, 0.0, 0.2, 1.0])) for t in REQUIREMENTS}
    return Scored(Spherical(1.0 + i, 0.0, 0.0), float(rng.uniform(1, 5)), "",
                  {"terms": terms, "T": np.eye(4)}, covered=bool(rng.random() < 0.8))


def test_the_photo_is_never_worse_than_solves_view():
    """On many made-up reflections: the chosen candidate is solve's view, or one that
    scores `margin` above it, is covered where solve's is, and breaks no requirement
    solve's view meets; and the best candidate that passes is the one chosen."""
    rng = np.random.default_rng(0)
    margin, replaced = 0.25, 0
    for _ in range(500):
        candidates = [_candidate(rng, i) for i in range(int(rng.integers(1, 12)))]
        start = candidates[0]
        result = ReflectResult([Iteration(candidates, ["x*"] * len(candidates), 0)],
                               max(candidates, key=lambda c: c.rank), "K = 1 iterations")
        chosen, decisions = choose(result, start, margin, None)
        assert chosen is not None and len(decisions) == len(candidates)
        if chosen is start:
            continue
        replaced += 1
        assert chosen.covered or not start.covered
        assert chosen.score >= start.score + margin or (chosen.covered and not start.covered)
        for term in REQUIREMENTS:
            if start.extra["terms"][term] <= REQUIREMENT_MET:
                assert chosen.extra["terms"][term] <= REQUIREMENT_MET
        ahead = decisions[:[d.candidate for d in decisions].index(chosen)]
        assert all(d.outcome == "refused" and d.reason for d in ahead)
    assert 50 < replaced < 450  # both outcomes were exercised


def test_a_better_score_that_cuts_the_subject_does_not_replace_a_whole_one():
    whole = {"cut": 0.0, "placement": 0.0, "required": 0.0}
    start = Scored(Spherical(1.0, 0.0, 0.0), 3.5, "", {"terms": whole, "T": np.eye(4)})
    cut = Scored(Spherical(0.8, 0.0, 0.0), 4.5, "", {"terms": {**whole, "cut": 0.25},
                                                     "T": np.eye(4)})
    near = Scored(Spherical(1.1, 0.0, 0.0), 3.6, "", {"terms": whole, "T": np.eye(4)})
    result = ReflectResult([Iteration([start, cut, near], ["x*", "rho -", "rho +"], 1)], cut,
                           "K = 1 iterations")
    chosen, decisions = choose(result, start, 0.25, None)
    assert chosen is start
    assert [(d.outcome, d.check) for d in decisions] == [
        ("refused", "cut"), ("refused", "margin"), ("chosen", "")]
    assert choose(result, start, 0.0, None)[0] is near  # no margin: the whole one gains
    assert choose(result, Skipped(start.x, "out of reach"), 0.25, None)[0] is cut  # no x0


def hidden_below(theta_free: float):
    """A made-up critic over a scene where a board hides the subject from every view
    turned less than `theta_free` round it: the hidden share falls as theta grows."""
    def evaluate(x: Spherical, change: str, current) -> Scored:
        occluded = float(np.clip((theta_free - x.theta) / theta_free, 0.0, 1.0))
        return Scored(x, 5.0 - 3.0 * occluded, change, {"terms": {"occluded": occluded}})

    return evaluate


def test_a_hidden_subject_brings_views_around_the_occluder_on_its_free_side():
    result = reflect(Spherical(1.0, 0.0, 0.3), hidden_below(30 * DEG), iterations=1,
                     epsilon=0.2, d_rho_fraction=0.1, d_theta=8 * DEG, d_phi=8 * DEG)
    it = result.iterations[0]
    around = [c for c in it.changes if "occluder" in c]
    assert around == ["theta +2 (around the occluder)", "phi +2 (over the occluder)",
                      "theta +3 (around the occluder)", "phi +3 (over the occluder)"]
    assert round(result.best.x.theta / DEG) == 24  # three steps round, not one
    # A subject hidden less than OCCLUDED_SHARE keeps the seven.
    result = reflect(Spherical(1.0, 25 * DEG, 0.3), hidden_below(30 * DEG), iterations=1,
                     epsilon=0.2, d_rho_fraction=0.1, d_theta=8 * DEG, d_phi=8 * DEG)
    assert len(result.iterations[0].candidates) == 7


def test_perturbations_are_the_seven_single_axis_candidates():
    x = Spherical(1.0, 0.0, 85 * DEG)
    changes = perturbations(x, 0.1, 8 * DEG, 8 * DEG)
    assert [c for c, _ in changes] == ["x*", "rho +", "rho -", "theta +", "theta -", "phi +",
                                       "phi -"]
    assert changes[5][1].phi == pytest.approx(math.pi / 2)  # clipped at straight down


def test_the_critic_sees_occlusion_placement_scale_and_required_objects():
    K = Intrinsics.from_fov(320, 240, 42.0)
    anchor = (np.array([-0.05, -0.05, 0.0]), np.array([0.05, 0.05, 0.2]))
    other = (np.array([0.4, 0.4, 0.0]), np.array([0.5, 0.5, 0.1]))
    criteria = Criteria(shot="close-up", target_fill=0.5, anchor_whole=True,
                        in_frame=["a", "b"], placements=[Placement(object="a", u=0.5, v=0.5)])
    scene = critic.CriticScene("a", {"a": anchor, "b": other}, criteria, K)
    T = look_at(np.array([0.6, 0.0, 0.1]), np.array([0.0, 0.0, 0.1]))
    far = np.full((240, 320), 5.0, np.float32)
    alpha = np.ones((240, 320), np.float32)
    clear = critic.measure(scene, T, far, alpha)
    assert clear["occluded"] == 0 and clear["placement"] < 0.02 and clear["required"] == 1
    blocked = far.copy()
    blocked[:, :] = 0.2  # something 0.2 m from the camera covers the view
    assert critic.measure(scene, T, blocked, alpha)["occluded"] > 0.9
    unseen = critic.measure(scene, T, far, np.zeros_like(alpha))
    assert unseen["render_confidence"] == pytest.approx(0.9)
    good, bad = critic.judge(clear), critic.judge(critic.measure(scene, T, blocked, alpha))
    assert 1 <= bad.score < good.score <= 5 and "subject hidden" in bad.explanation


def test_the_critic_holds_a_view_to_the_worded_direction():
    """An eye-level rear view (theta 180, phi 3): within the tolerance it costs nothing;
    from 25 deg up, or turned 40 deg, it is off the worded viewpoint (points off, not a
    requirement the gate keeps: walking round an occluder may be worth it); a view nobody
    worded turns freely."""
    from photoagent.reasoning.solver import AnchorFrame

    K = Intrinsics.from_fov(320, 240, 42.0)
    anchor = (np.array([-0.05, -0.05, 0.0]), np.array([0.05, 0.05, 0.2]))
    frame = AnchorFrame(np.array([0.0, 0.0, 0.1]), 0.0, 0.6)
    worded = Criteria(shot="medium", target_fill=0.5, anchor_whole=True,
                      worded_theta_deg=180.0, worded_phi_deg=3.0)
    depth, alpha = np.full((240, 320), 5.0, np.float32), np.ones((240, 320), np.float32)

    def off(criteria: Criteria, theta_deg: float, phi_deg: float) -> float:
        x = Spherical(0.6, math.radians(theta_deg), math.radians(phi_deg))
        T = look_at(frame.point + x.rho * np.array([
            math.cos(x.phi) * math.cos(x.theta), math.cos(x.phi) * math.sin(x.theta),
            math.sin(x.phi)]), frame.point)
        scene = critic.CriticScene("a", {"a": anchor}, criteria, K, frame=frame)
        return critic.measure(scene, T, depth, alpha)["viewpoint"]

    assert off(worded, 180.0, 3.0) == pytest.approx(0.0, abs=1e-6)
    assert off(worded, -172.0, 10.0) == pytest.approx(0.0, abs=1e-6)  # across +-180
    assert off(worded, 180.0, 25.0) == pytest.approx(12.0, abs=1e-3)
    assert off(worded, 140.0, 3.0) == pytest.approx(25.0, abs=1e-3)
    free = worded.model_copy(update={"worded_theta_deg": None, "worded_phi_deg": None})
    assert off(free, 90.0, 60.0) == 0.0
    assert "viewpoint" not in REQUIREMENTS


def test_what_rests_on_the_subject_is_part_of_it_not_in_its_way():
    """Seen from straight above, a bin on a robot covers the robot's top: no occlusion.
    The same bin held 10 cm above the robot is in the way."""
    K = Intrinsics.from_fov(320, 240, 42.0)
    robot = (np.array([-0.15, -0.15, 0.0]), np.array([0.15, 0.15, 0.1]))
    criteria = Criteria(shot="medium", target_fill=0.5, anchor_whole=True)
    T = look_at(np.array([0.0, 0.001, 1.0]), np.zeros(3))
    alpha = np.ones((240, 320), np.float32)
    resting = (np.array([-0.08, -0.08, 0.1]), np.array([0.08, 0.08, 0.22]))
    lifted = (np.array([-0.08, -0.08, 0.2]), np.array([0.08, 0.08, 0.32]))
    for box, hides in ((resting, False), (lifted, True)):
        depth = np.full((240, 320), 0.9, np.float32)  # the robot's top
        depth[90:150, 120:200] = 1.0 - box[1][2]  # the bin's top is seen instead
        scene = critic.CriticScene("robot", {"robot": robot, "bin": box}, criteria, K)
        assert (critic.measure(scene, T, depth, alpha)["occluded"] > 0.05) == hides
    assert critic.resting_on("robot", {"robot": robot, "bin": resting}) == ["robot", "bin"]
    assert critic.resting_on("robot", {"robot": robot, "bin": lifted}) == ["robot"]


def occluded_teddy(tmp_path) -> str:
    """teddy_lab with a block 0.28 m from the teddy at azimuth -30 deg (the teddy faces
    +x, where the capture arc is): it hides the teddy from there, not from the arc's
    middle."""
    scene = yaml.safe_load((SCENES_DIR / "teddy_lab.yaml").read_text())
    scene["name"] = "teddy_occluded"
    scene["objects"].append({"label": "block", "shape": "block",
                             "params": {"size": [0.08, 0.08, 0.27]}, "position": [0.29, -0.14],
                             "color": [0.3, 0.3, 0.35], "jitter": False})
    path = tmp_path / "teddy_occluded.yaml"
    path.write_text(yaml.safe_dump(scene))
    return str(path)


def truth(run, pose, label: str = "teddy bear") -> dict:
    capture = load_artifact(run, CaptureArtifact)
    K = Intrinsics.from_json(capture.intrinsics.model_dump())
    reference = np.array(capture.frames[capture.reference_view].T_world_cam)
    scene = load_scene(capture.scene, capture.seed)
    return evaluate_pose(scene, np.array(pose), K, reference)["objects"][label]


def solve_then_reflect(run, instruction: str, edit_g: dict | None = None):
    config = load_config(cli_overrides=[f"parse-intent.instruction={json.dumps(instruction)}"])
    run_stage(get_stage("parse-intent"), run, config)
    if edit_g:  # as an LMM might answer: g asks for the view the block hides
        path = run / IntentArtifact.FILE
        data = json.loads(path.read_text())
        data["g"].update(edit_g)
        path.write_text(json.dumps(data))
    run_stage(get_stage("solve"), run, config)
    run_stage(get_stage("reflect"), run, config)
    return load_artifact(run, SolveArtifact), load_artifact(run, ReflectArtifact)


@pytest.mark.slow
def test_reflection_uncovers_a_hidden_subject(tmp_path):
    run = tmp_path / "occluded"
    detected_run(run, RunSpec(scene=occluded_teddy(tmp_path)))
    solved, reflected = solve_then_reflect(run, "A three-quarter view of the teddy.",
                                           {"theta_deg": -30.0, "phi_deg": 8.0})
    before, after = truth(run, solved.T_star), truth(run, reflected.T_star)
    assert before["occluded_frac"] > 0.3
    assert after["occluded_frac"] < before["occluded_frac"] - 0.2, (before, after)
    assert reflected.chosen.score > reflected.model_extra["initial_score"]
    assert (run / "reflect/sheet.png").exists()
    images = [c.image for it in reflected.iterations for c in it.candidates]
    assert all((run / image).exists() for image in images)


@pytest.mark.slow
def test_reflection_keeps_a_view_that_is_already_right(sensed_scenes, tmp_path):
    run = tmp_path / "teddy"
    shutil.copytree(sensed_scenes["teddy_lab"], run)
    solved, reflected = solve_then_reflect(run, "Give the teddy bear a close-up shot.")
    before, after = truth(run, solved.T_star), truth(run, reflected.T_star)
    assert after["whole_in_frame"] and after["occluded_frac"] <= before["occluded_frac"] + 0.05
    offset = [np.hypot(*(np.subtract(m["center_uv"], 0.5))) for m in (before, after)]
    assert offset[1] <= offset[0] + 0.05
    assert after["area_frac"] >= 0.8 * before["area_frac"]


@pytest.mark.slow
def test_the_lmm_critic_scores_explains_and_feeds_its_words_forward(scenes, tmp_path):
    from tests.chat_server import ChatServer, completion

    run = tmp_path / "teddy"
    shutil.copytree(scenes["teddy_lab"], run)
    # Coverage ranks uncovered candidates last whatever the critic says: off here, where
    # the critic's words are under test.
    uncovered = "solve.coverage.enabled=false"
    config = load_config(cli_overrides=["parse-intent.instruction=A close-up of the teddy.",
                                        uncovered])
    run_stage(get_stage("parse-intent"), run, config)
    run_stage(get_stage("solve"), run, config)

    def answer(body: dict) -> dict:
        text = body["messages"][1]["content"][0]["text"]
        if "changed by theta +" in text and "centred bear" in text:
            return completion(json.dumps({"score": 4, "explanation": "turning left showed "
                                          "the face; the mug still distracts"}))
        if "the current view x*" in text and "none (the first view)" in text:
            return completion(json.dumps({"score": 3, "explanation": "a centred bear, "
                                          "seen a little from the side"}))
        return completion(json.dumps({"score": 2, "explanation": "worse than before"}))

    with ChatServer([answer] * 40) as server:
        config = load_config(cli_overrides=["reflect.critic=lmm", uncovered,
                                            f"lmm.base_url={server.base_url}"])
        run_stage(get_stage("reflect"), run, config)
    reflected = load_artifact(run, ReflectArtifact)
    # The second iteration's x* and its "theta -" (the first x*) are not asked again.
    assert len(server.requests) == 7 + 5
    assert all(r["messages"][1]["content"][1]["type"] == "image_url" for r in server.requests)
    first = reflected.iterations[0]
    assert first.candidates[first.best].model_extra["change"] == "theta +"
    assert reflected.chosen.explanation.startswith("turning left showed")
    assert len(list((run / "reflect/lmm").glob("*.json"))) == 12

    config = load_config(cli_overrides=["reflect.critic=replay", uncovered])
    run_stage(get_stage("reflect"), run, config)  # the server is gone
    assert load_artifact(run, ReflectArtifact).x_star == reflected.x_star


@pytest.mark.parametrize("scene, instruction", [
    ("cup_can", "Center the cup and put the can in the upper-right quadrant."),
    ("robodog_factory", "Carefully photograph the contents of the box on the robotic dog."),
    ("dolls_confrontation", "Take a photo of the toys with visual tension."),
])
@pytest.mark.slow
def test_the_paper_scenes_are_not_made_worse(sensed_scenes, tmp_path, scene, instruction):
    """The paper's reflection scenes as a user's run has them (sensed, learned
    perception): our planner's view search already gives a pose the truth finds right, so
    reflection must keep its qualities (and not lower the score)."""
    run = tmp_path / scene
    shutil.copytree(sensed_scenes[scene], run)
    solved, reflected = solve_then_reflect(run, instruction)
    intent = load_artifact(run, IntentArtifact)
    label = next(o.label for o in load_artifact(run, DetectionsArtifact).objects
                 if o.id == intent.anchor)
    before = truth(run, solved.T_star, label)
    after = truth(run, reflected.T_star, label)
    assert after["occluded_frac"] <= before["occluded_frac"] + 0.05
    target = (intent.g.u, intent.g.v)
    offset = [np.hypot(*(np.subtract(m["center_uv"], target))) for m in (before, after)]
    assert offset[1] <= offset[0] + 0.05
    assert reflected.chosen.score >= reflected.model_extra["initial_score"]


@pytest.mark.parametrize("scene, instruction, g, label", [
    # One doll hides the other when seen along their line (theta 0 instead of side on).
    ("dolls_confrontation", "Take a photo of the toys with visual tension.",
     {"theta_deg": 0.0}, "doll"),
    # The box's contents stay hidden by its walls from phi 30 (the planner asked for 70).
    ("robodog_factory", "Carefully photograph the contents of the box on the robotic dog.",
     {"phi_deg": 30.0}, "contents"),
])
@pytest.mark.slow
def test_reflection_improves_an_analytical_pose_that_is_off(scenes, tmp_path, scene,
                                                            instruction, g, label):
    run = tmp_path / scene
    shutil.copytree(scenes[scene], run)
    solved, reflected = solve_then_reflect(run, instruction, g)
    before, after = truth(run, solved.T_star, label), truth(run, reflected.T_star, label)
    assert after["occluded_frac"] < before["occluded_frac"] - 0.2, (before, after)
    assert after["area_frac"] > before["area_frac"]


@pytest.mark.slow
def test_reflection_moves_a_placed_object_towards_its_region(scenes, tmp_path):
    """cup_can as an LMM might answer it: turned 24 deg too little round the cup, so the
    can sits left of the upper-right quadrant and half behind the cup's rim. The photo
    places it better than that view would: reflection moves it, or solve already did
    (where the arm cannot take the worded view, solve takes the best-scoring one within
    reach)."""
    run = tmp_path / "cup_can"
    shutil.copytree(scenes["cup_can"], run)
    solved, reflected = solve_then_reflect(
        run, "Center the cup and put the can in the upper-right quadrant.", {"theta_deg": 56.0})
    can = next(p for p in load_artifact(run, IntentArtifact).criteria.placements
               if p.object == "can_1")
    before, after = truth(run, solved.T0, "can"), truth(run, reflected.T_star, "can")

    def miss(seen: dict) -> float:  # a can the photo does not show is nowhere in it
        return math.inf if seen["center_uv"] is None else can.miss(seen["center_uv"])

    assert after["center_uv"] is not None and miss(after) < miss(before) - 0.03, (before, after)
    # Not hidden on the way: the cup's rim may take a sliver (2.1% since the planning scene
    # holds what the capture left unseen and some candidates became unreachable).
    assert after["occluded_frac"] <= before["occluded_frac"] + 0.03
    assert reflected.chosen.score >= reflected.model_extra["initial_score"]
