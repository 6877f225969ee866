"""The one feasibility check (photoagent/robots/feasibility.py): planning and execute
agree on which poses the robot can take; solve takes the best photo within reach and
says what it traded; reflect never chooses a candidate the robot cannot reach."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from photoagent.artifacts import CaptureArtifact
from photoagent.config import load_config
from photoagent.geometry import Spherical, look_at
from photoagent.reasoning.reflect import Iteration, ReflectResult, Scored, choose
from photoagent.reasoning.servo import ServoResult
from photoagent.reasoning.solver import AnchorFrame, choose_pose, inside_workspace
from photoagent.robots import open_robot
from photoagent.robots.base import Validation
from photoagent.robots.feasibility import Feasibility, Verdict
from photoagent.robots.safety import CHECKS, Limits, Refused, SceneClearance, check_motion
from photoagent.rundir import CACHE, load_artifact
from photoagent.views import sim_arm_start
from photoagent.world.gaussians import read_points
from tests.conftest import EXACT, ORACLE, TINY_WORLD

# Quick plans: a pose the planner cannot reach costs a second, not five.
QUICK = [*TINY_WORLD, *EXACT, *ORACLE, "robot.motion.timeout_s=1.0"]


def test_a_view_outside_the_workspace_comes_inside_on_its_line_of_sight():
    frame = AnchorFrame(np.array([1.5, 0.0, 0.5]), 0.0, 1.0)  # facing +x, toward the wall
    far = Spherical(2.0, 0.0, math.radians(20))  # its camera at x = 3.38, outside
    near = Spherical(0.5, math.radians(90), 0.0)
    lower, upper = np.array([-2.0, -2.0, 0.05]), np.array([2.0, 2.0, 2.0])
    options = inside_workspace([("as solved", far), ("sideways", near)], frame, lower, upper)
    assert options[0] == ("as solved", far)  # first, so that its verdict names the box
    inside = options[1][1]
    assert inside.theta == far.theta and inside.phi == far.phi and inside.rho < far.rho
    eye = frame.point + inside.rho * np.array([math.cos(inside.phi), 0.0, math.sin(inside.phi)])
    assert np.all(eye <= upper) and eye[0] == pytest.approx(upper[0] - 0.01)
    assert [x.rho for _, x in options[2:5]] == pytest.approx(
        [0.9 * inside.rho, 0.8 * inside.rho, 0.65 * inside.rho])
    assert options[-1] == ("sideways", near)  # inside already: kept as it is


class _Arm:
    """A stand-in for Feasibility: poses named by the camera's x coordinate."""

    def __init__(self, no_target: set[float], no_path: set[float]) -> None:
        self.no_target, self.no_path, self.planned = no_target, no_path, []

    def target(self, T: np.ndarray) -> Verdict:
        ok = T[0, 3] not in self.no_target
        return Verdict(ok, "target" if ok else "reach", "" if ok else "out of reach",
                       Validation(ok, ""))

    def motion(self, T: np.ndarray) -> Verdict:
        self.planned.append(T[0, 3])
        if not self.target(T).ok:
            return self.target(T)
        ok = T[0, 3] not in self.no_path
        return Verdict(ok, "path", "" if ok else "no joint-space path")


def test_solve_takes_the_best_scoring_view_within_reach_and_plans_it():
    """x* cannot be taken; of the alternatives the arm can take, the best-scoring one
    whose path passes is chosen, and x* is scored for the record of what was traded."""
    xs = {"as solved": 0.0, "unreachable": 1.0, "fair": 2.0, "best, no path": 3.0,
          "best": 4.0}
    scores = {0.0: 4.5, 2.0: 3.0, 3.0: 4.2, 4.0: 4.2}
    options = [(change, Spherical(1.0 + x, 0.0, 0.0)) for change, x in xs.items()]

    def pose(x: Spherical) -> ServoResult:
        T = np.eye(4)
        T[0, 3] = x.rho - 1.0
        return ServoResult(T, 0, 0.0)

    def score(t) -> None:
        t.score, t.terms = scores[t.result.T_world_cam[0, 3]], {}

    arm = _Arm(no_target={0.0, 1.0}, no_path={3.0})
    chosen, tried = choose_pose(options, pose, arm, score)
    assert chosen.change == "best" and chosen.verdict.ok and chosen.verdict.check == "path"
    assert tried[0].score == 4.5 and not tried[0].feasible  # x*: refused, scored
    assert [t.change for t in tried] == list(xs)
    assert 3.0 in arm.planned and 2.0 not in arm.planned  # the fair one was never needed
    # With no arm, x* is taken as it is.
    chosen, tried = choose_pose(options, pose, None, score)
    assert chosen.change == "as solved" and len(tried) == 1


def test_reflect_never_chooses_a_candidate_the_robot_cannot_reach():
    def scored(x: float, score: float) -> Scored:
        T = np.eye(4)
        T[0, 3] = x
        return Scored(Spherical(1.0 + x, 0.0, 0.0), score, "", {"T": T, "terms": {}})

    best, second, start = scored(3.0, 4.8), scored(4.0, 4.1), scored(5.0, 3.0)
    result = ReflectResult([Iteration([start, best, second], ["x*", "rho +", "rho -"], 1)],
                           best, "K = 1 iterations")
    arm = _Arm(no_target=set(), no_path={3.0})
    chosen, decisions = choose(result, start, 0.25, arm.motion)
    assert chosen is second
    assert [(d.candidate, d.outcome, d.check) for d in decisions] == [
        (best, "refused", "path"), (second, "chosen", ""), (start, "below the chosen", "")]
    assert choose(result, start, 0.25, None)[0] is best  # no arm: the best beats solve's
    # Solve's own view has no path (nor any the gate passes): the best reachable one is
    # taken, saying what it trades, rather than no photo.
    close = scored(6.0, 3.1)
    result = ReflectResult([Iteration([start, best, close], ["x*", "rho +", "rho -"], 1)],
                           best, "K = 1 iterations")
    chosen, decisions = choose(result, start, 0.25, _Arm(set(), {3.0, 5.0}).motion)
    assert chosen is close and decisions[1].check == "margin"
    assert decisions[1].outcome == "chosen" and "have no path" in decisions[1].reason
    arm = _Arm(no_target=set(), no_path={3.0, 5.0, 6.0})
    chosen, decisions = choose(result, start, 0.25, arm.motion)
    assert chosen is None and all(d.check in ("path", "margin") for d in decisions)


@pytest.fixture(scope="module")
def teddy(scenes):
    """teddy_lab's run with the config of these tests, and the teddy's centre."""
    run = scenes["teddy_lab"]
    detections = json.loads((run / "detect/detections.json").read_text())
    teddy = next(o for o in detections["objects"] if o["label"] == "teddy bear")
    return run, load_config(cli_overrides=QUICK), np.array(teddy["center_world"])


def _robot(run, config):
    capture = load_artifact(run, CaptureArtifact)
    return open_robot("sim", config, sim_arm_start(capture, run),
                      run / "reconstruct/points.ply", run / CACHE)


@pytest.mark.slow
def test_execute_and_planning_agree_on_random_poses(teddy):
    """200 random views of the teddy, checked by planning (Feasibility, as solve and
    reflect do) and then, in a fresh connection told what planning found, by execute's
    own check_motion: every pose planning accepts, execute accepts; every pose refused
    before the path, execute refuses for the same check."""
    run, config, centre = teddy
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(200):
        rho, theta = rng.uniform(0.25, 2.8), rng.uniform(-math.pi, math.pi)
        phi = rng.uniform(math.radians(-15), math.radians(85))
        eye = centre + rho * np.array([math.cos(phi) * math.cos(theta),
                                       math.cos(phi) * math.sin(theta), math.sin(phi)])
        poses.append(look_at(eye, centre))
    points = read_points(run / "reconstruct/points.ply")
    with _robot(run, config) as robot:
        feasibility = Feasibility.from_config(robot, config, points, "points.ply")
        planned = [feasibility.motion(T) for T in poses]
    checks = {v.check for v in planned}
    assert sum(v.ok for v in planned) >= 10 and {"workspace", "reach"} <= checks
    assert {v.check for v in planned if not v.ok} <= set(CHECKS)  # each names its check
    with _robot(run, config) as robot:
        limits = Limits.from_config(config["execute"]["safety"])
        clearance = SceneClearance(points, robot.T_flange_cam, "points.ply")
        for T, verdict in zip(poses, planned, strict=True):
            if verdict.check == "path" and not verdict.ok:
                continue  # the planner's own word, not execute's rule: see below
            if verdict.ok:
                robot.seed_ik(T, verdict.solution())
            try:
                check_motion(robot, T, limits, clearance)
                assert verdict.ok, verdict.reason
            except Refused as e:
                assert not verdict.ok and e.check == verdict.check, (verdict.reason, str(e))


@pytest.mark.slow
def test_the_base_stands_off_for_a_far_subject(teddy):
    """A view from the teddy's side, out of the arm's reach from where the capture left
    it: the base drives, stands off the subject (not under it) and the path is planned,
    with its cost."""
    run, _, centre = teddy
    config = load_config(cli_overrides=[*TINY_WORLD, *EXACT, *ORACLE])
    points = read_points(run / "reconstruct/points.ply")
    with _robot(run, config) as robot:
        start = robot.base()
        toward = (centre[:2] - start[:2]) / np.linalg.norm(centre[:2] - start[:2])
        side = centre[:2] + 0.7 * np.array([-toward[1], toward[0]])
        T = look_at(np.array([*side, centre[2] + 0.3]), centre)
        verdict = Feasibility.from_config(robot, config, points, "points.ply").motion(T)
    assert verdict.ok, verdict.reason
    detail = verdict.validation.detail
    assert detail["base_moved"] and verdict.cost["base_m"] > 0.3
    stands = np.array(detail["base"][:2])
    assert np.linalg.norm(stands - centre[:2]) > 0.3  # off the subject, not under it
    assert verdict.cost["duration_s"] > 0 and verdict.path is not None
