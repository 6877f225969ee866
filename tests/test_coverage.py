"""Where the world model can be trusted (issue 20): the coverage of a view, solve's
preference for covered views, the next-best views, and what solve and reflect record.
Small synthetic scenes (a textured floor of Gaussians) render in milliseconds; the stage
tests use the shared sim runs."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
import torch

from photoagent.artifacts import CaptureArtifact, ReflectArtifact, SolveArtifact
from photoagent.config import load_config
from photoagent.geometry import Intrinsics, Spherical, look_at, spherical_to_look_at
from photoagent.report import render_report
from photoagent.rundir import load_artifact
from photoagent.world.coverage import (
    CoverageMap,
    DepthView,
    SkyShell,
    coverage_figure,
    next_best_views,
    toward_captures,
    view_angle,
)
from photoagent.world.gaussians import Gaussians
from photoagent.world.model import WorldModel
from stages.registry import get_stage, run_stage
from tests.conftest import EXACT, ORACLE, TINY_WORLD

K = Intrinsics(64, 48, 60.0, 60.0, 32.0, 24.0)
SEEN = np.zeros(3)  # the capture looked here
UNSEEN = np.array([2.0, 0.0, 0.0])  # the same floor, where no capture view looked


def floor_model() -> WorldModel:
    """A textured floor z = 0 from x = -0.8 to 2.8, y = -0.8 to 0.8 (world, m)."""
    u, v = np.meshgrid(np.arange(-0.8, 2.8, 0.04), np.arange(-0.8, 0.8, 0.04))
    points = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1)
    colors = np.random.default_rng(3).uniform(0.2, 0.8, (len(points), 3))
    gaussians = Gaussians.from_points(points, colors, 0.03, sh_degree=0, opacity=0.98)
    return WorldModel(gaussians, [0.0, 0.0, 0.0], (K.width, K.height))


def above(point: np.ndarray, dx: float = 0.0, height: float = 0.6) -> np.ndarray:
    """T_world_cam [4, 4]: from `height` above `point` (shifted `dx` in x, a little back
    in y), looking at it."""
    return look_at(point + np.array([dx, -0.15, height]), point)


def depth_views(model: WorldModel, poses: list[np.ndarray], width: int = 48) -> list[DepthView]:
    """Capture views whose depth is the model's (the model is the truth here)."""
    small = K.scaled(width, round(width * K.height / K.width))
    views = []
    for T in poses:
        out = model.render(T, small)
        views.append(DepthView(T, small, np.where(out.alpha > 0.5, out.depth, 0.0)))
    return views


@pytest.fixture(scope="module")
def covered() -> CoverageMap:
    torch.manual_seed(0)
    model = floor_model()
    captured = [above(SEEN, dx) for dx in (-0.15, -0.05, 0.05, 0.15)]
    return CoverageMap(model, depth_views(model, captured), width=48)


def test_a_view_of_the_captured_space_is_covered_one_elsewhere_is_not(covered):
    inside = covered.score(above(SEEN, 0.02, 0.5), K)
    assert inside.share >= 0.9
    elsewhere = covered.score(above(UNSEEN, 0.0, 0.5), K)  # the floor, never looked at
    assert elsewhere.surface.mean() > 0.9 and elsewhere.share < 0.1
    away = covered.score(look_at(np.array([0.0, -0.15, 0.6]), np.array([0.0, -3.0, 1.2])), K)
    assert away.share < 0.1  # the sky over the floor: nothing built there, nobody saw it
    figure = coverage_figure(elsewhere)
    assert figure.shape == (4 * elsewhere.K.height, 4 * elsewhere.K.width, 3)
    red = (figure[..., 0] > 150) & (figure[..., 1] < 120)
    assert red.mean() > 0.5  # the uncovered frame is tinted


def test_the_sky_shell_is_seen_by_direction_not_by_its_depth():
    """A photo set's sky is a shell of Gaussians far away whose rendered depth is no
    measurement (training moves them): two views that looked the same way and saw sky
    there cover it; a view that saw something near in that direction does not."""
    radius = 10.0
    i = np.arange(30000) + 0.5
    z = 1 - 2 * i / len(i)
    a = np.pi * (1 + 5**0.5) * i
    points = radius * np.stack([np.sqrt(1 - z**2) * np.cos(a), np.sqrt(1 - z**2) * np.sin(a),
                                z], axis=1)
    colors = np.random.default_rng(5).uniform(0.3, 0.9, (len(points), 3))
    model = WorldModel(Gaussians.from_points(points, colors, 0.15, sh_degree=0, opacity=0.98),
                       [0.0, 0.0, 0.0], (K.width, K.height))
    poses = [look_at(np.array([dx, 0.0, 0.3]), np.array([dx, 10.0, 2.0])) for dx in (-0.3, 0.3)]
    noisy = [DepthView(v.T_world_cam, v.K, (v.depth * f).astype(np.float32))  # moved in
             for v, f in zip(depth_views(model, poses), (0.85, 0.9), strict=True)]
    sky = SkyShell(np.zeros(3), radius)
    T = look_at(np.array([0.0, 0.0, 0.3]), np.array([0.0, 10.0, 2.0]))
    assert CoverageMap(model, noisy, width=48, sky=sky).score(T, K).share >= 0.9
    assert CoverageMap(model, noisy, width=48).score(T, K).share < 0.5  # depth disagrees
    walled = [DepthView(v.T_world_cam, v.K, np.where(v.depth > 0, 1.0, 0.0).astype(np.float32))
              for v in noisy]  # each saw a wall 1 m ahead
    assert CoverageMap(model, walled, width=48, sky=sky).score(T, K).share < 0.1


def test_the_back_of_a_surface_is_not_covered_by_views_of_its_front(covered):
    """From under the floor the renderer shows the same Gaussians, but no capture view
    saw that side: uncovered."""
    below = look_at(np.array([0.0, -0.15, -0.5]), SEEN)
    seen = covered.score(below, K)
    assert seen.surface.mean() > 0.9 and seen.share < 0.1


def test_next_best_views_raise_the_target_views_coverage(covered):
    target = covered.score(above(UNSEEN, 0.0, 0.5), K)
    proposed = next_best_views(covered, target, UNSEEN, 0.0, 0.9, 4)
    assert 2 <= len(proposed) <= 4  # one new view is not enough: two must see a pixel
    assert proposed[-1].coverage_after >= 0.9
    assert all(b.coverage_after >= a.coverage_after
               for a, b in zip(proposed, proposed[1:], strict=False))
    # Taking them (the model is the truth here) covers the target as predicted.
    taken = CoverageMap(covered.model, covered.views + depth_views(
        covered.model, [v.T_world_cam for v in proposed]), width=48)
    assert taken.score(target.T_world_cam, K).share >= 0.85 > 0.1 > target.share
    record = proposed[0].to_json()
    assert set(record) >= {"T_world_cam", "x", "camera_world", "why", "gain",
                           "coverage_after"}


@pytest.fixture(scope="module")
def behind(scenes, tmp_path_factory):
    """teddy_lab solved and reflected for a view from behind the teddy, which the
    capture's arc (in front of it) never saw."""
    run = tmp_path_factory.mktemp("coverage") / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    text = "Photograph the teddy from behind."
    config = load_config(cli_overrides=[*TINY_WORLD, *EXACT, *ORACLE, "reflect.K=1",
                                        f"parse-intent.instruction={json.dumps(text)}"])
    for stage in ("parse-intent", "solve", "reflect"):
        run_stage(get_stage(stage), run, config)
    return run, config


def test_solve_and_reflect_record_coverage_and_say_when_it_cannot_be_met(behind):
    """solve keeps the worded view from behind though the capture never saw it, says T*
    lies outside covered space, proposes next-best views that raise T*'s coverage and
    asks to look first; reflect records each candidate's coverage."""
    run, _ = behind
    coverage = load_artifact(run, SolveArtifact).model_extra["coverage"]
    assert coverage["enabled"] and coverage["min_share"] == 0.9
    assert not coverage["met_inside_covered_space"]
    assert coverage["T_star"]["share"] < 0.9 and "below 90%" in coverage["statement"]
    # Coverage does not move the worded view, nor does it alone make the robot look;
    # where the robot cannot take the worded view (the path round the teddy crosses floor
    # nobody saw), solve asks to look first.
    look = load_artifact(run, SolveArtifact).model_extra["look_first"]
    if coverage["change"] == "as solved":
        assert not look["needed"] and look["why"] == []
    else:
        assert look["needed"] and look["views"] == len(coverage["next_best_views"])
        assert any("path" in why or "touches space" in why for why in look["why"])
    views = coverage["next_best_views"]
    assert views and views[-1]["coverage_after"] > coverage["T_star"]["share"]
    assert (run / coverage["figure"]).exists()
    reflected = load_artifact(run, ReflectArtifact)
    candidates = [c for it in reflected.iterations for c in it.model_dump()["candidates"]]
    least = reflected.model_extra["coverage"]["covered_from"]  # T*'s share: it stays covered
    assert least <= 0.9 and all(0 <= c["coverage"] <= 1 and c["covered"] == (c["coverage"] >= least)
                                for c in candidates)
    chosen = [c for c in candidates if c["x"] == reflected.x_star.model_dump()]
    assert reflected.model_extra["coverage"]["T_star"]["share"] == pytest.approx(
        chosen[0]["coverage"], abs=1e-3)
    assert (run / reflected.model_extra["coverage"]["figure"]).exists()
    assert "lies partly outside covered space" in render_report(run)
    # Each candidate records the pose it was rendered from (what `photoagent view` draws).
    point = np.array(load_artifact(run, SolveArtifact).model_extra["anchor_frame"]["point_world"])
    for c in candidates:
        eye = np.array(c["T_world_cam"])[:3, 3]
        assert np.linalg.norm(eye - point) == pytest.approx(c["x"]["rho"], rel=1e-3)


@pytest.mark.slow
def test_capture_more_takes_the_next_best_views_and_reconstruct_reruns(scenes, tmp_path):
    """A close-up asked to be 97% covered: solve proposes views near the front, the sim
    arm takes them, the capture grows by the views it took and records them, and the
    world model built from the old capture is out of date."""
    from stages.capture import capture_more
    from stages.registry import out_of_date

    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    config = load_config(cli_overrides=[*TINY_WORLD, *EXACT, *ORACLE,
                                        "solve.coverage.min_share=0.97",
                                        "parse-intent.instruction='A close-up of the teddy.'"])
    for stage in ("parse-intent", "solve"):
        run_stage(get_stage(stage), run, config)
    proposed = load_artifact(run, SolveArtifact).model_extra["coverage"]["next_best_views"]
    assert proposed
    before = load_artifact(run, CaptureArtifact)
    after = capture_more(run, config)
    added = after.model_extra["more"][-1]
    assert added["proposed"] == len(proposed)
    assert len(added["taken"]) + len(added["skipped"]) == added["proposed"]
    assert len(after.frames) == len(before.frames) + len(added["taken"]) > len(before.frames)
    assert len(after.views) == len(after.frames)
    for frame in after.frames[len(before.frames):]:
        assert (run / frame.rgb).exists() and (run / frame.depth).exists()
    assert load_artifact(run, CaptureArtifact) == after  # its outputs verify
    assert out_of_date(get_stage("reconstruct"), run, config) is not None


def test_views_toward_the_captures_keep_the_line_of_sight_and_reach_covered_space(covered):
    """A wanted view from far off, whose frame reaches over floor nobody saw: coming
    closer along its line of sight, least departure first, reaches covered space; a view
    from the other side of the subject is never turned round to the capture's side."""
    psi = 0.0
    wanted = Spherical(2.0, math.radians(-90), math.radians(55))
    poses = [v.T_world_cam for v in covered.views]
    options = toward_captures(wanted, poses, SEEN, psi)
    assert covered.score(spherical_to_look_at(SEEN, wanted, psi), K).share < 0.5
    departures = [abs(math.log(x.rho / wanted.rho)) + view_angle(x, wanted) for _, x in options]
    assert departures == sorted(departures)
    shares = [covered.score(spherical_to_look_at(SEEN, x, psi), K).share for _, x in options]
    assert max(shares) >= 0.9
    opposite = Spherical(0.6, math.radians(90), math.radians(20))  # the capture looked from -y
    assert all(view_angle(x, opposite) <= math.radians(30) + 1e-9
               for _, x in toward_captures(opposite, poses, SEEN, psi))
