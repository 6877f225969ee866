"""The critic's silhouettes (world/silhouettes.py) against the judge's: a world model made
of the true scene's surfaces (every pixel of true depth from a ring of views, fused as
reconstruct's RGB-D initialisation fuses them), the objects' true boxes as their
detections, and the judge's measurements of the same views (photoagent/sim/evaluate.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from photoagent import geometry as g
from photoagent.artifacts import Criteria, Placement
from photoagent.geometry import Intrinsics
from photoagent.reasoning import critic
from photoagent.sim.evaluate import evaluate_pose
from photoagent.sim.scene import load_scene, unique_labels
from photoagent.sim.world import SimWorld
from photoagent.world.gaussians import Gaussians
from photoagent.world.init import RGBDView, fused_points
from photoagent.world.model import WorldModel
from photoagent.world.silhouettes import ObjectSilhouettes
from tests.test_judge import teddy_behind_a_board

K = Intrinsics.from_fov(320, 240, 55.0)
FUSION = {"depth_trunc": 8.0, "edge_ratio": None, "cell_pixels": 1.0, "scale_fraction": 0.5}


def true_world_model(world: SimWorld, focus: np.ndarray) -> tuple[WorldModel, dict]:
    """The scene's surfaces seen from 12 views around `focus` (two rings, 0.9 m out),
    as opaque Gaussians; and the objects' true boxes by their unique labels, as detect's
    would be."""
    views = []
    for azimuth in range(0, 360, 60):
        for elevation in (15, 45):
            x = g.Spherical(0.9, math.radians(azimuth), math.radians(elevation))
            T = g.spherical_to_look_at(focus, x, 0.0)
            seen = world.render(T, K)
            depth = np.where(np.isfinite(seen.depth), seen.depth, 0).astype(np.float32)
            views.append(RGBDView(seen.rgb, depth, T))
    fused = fused_points(views, K, 200_000, FUSION)
    gaussians = Gaussians.from_points(fused.points, fused.colors, fused.scales, opacity=0.95)
    labels = unique_labels([o.label for o in world.objects])
    boxes = {label: (o.center - o.extent / 2, o.center + o.extent / 2)
             for label, o in zip(labels, world.objects, strict=True)}
    return WorldModel(gaussians, [0.0, 0.0, 0.0], (K.width, K.height)), boxes


def silhouettes_of(model: WorldModel, boxes: dict, scene) -> ObjectSilhouettes:
    return ObjectSilhouettes.from_boxes(model.gaussians, boxes,
                                        support_heights=[scene.support.height])


def views_of(center: np.ndarray) -> list[np.ndarray]:
    """Three views none of the fused ones is: near, off to a side, from higher."""
    return [g.spherical_to_look_at(center, g.Spherical(rho, math.radians(theta),
                                                       math.radians(phi)), 0.0)
            for rho, theta, phi in ((0.5, 20, 25), (0.7, -75, 10), (0.6, 140, 55))]


@pytest.fixture(scope="module")
def teddy_scene():
    scene, teddy, eye = teddy_behind_a_board()
    with SimWorld(scene) as world:
        model, boxes = true_world_model(world, teddy.center)
    return scene, model, boxes, teddy, eye


def test_silhouette_centres_and_spans_match_the_judges(teddy_scene):
    scene, model, boxes, teddy, eye = teddy_scene
    shapes = silhouettes_of(model, boxes, scene)
    for T in [g.look_at(eye, teddy.center), *views_of(teddy.center)]:
        truth = evaluate_pose(scene, T, K, T)["objects"]["teddy bear"]
        view = model.render(T, K)
        seen = shapes.measure(["teddy bear"], T, K, view.depth, view.alpha)
        if truth["center_uv"] is None:  # the board hides all of it
            assert seen.visible_box_uv is None and seen.hidden == 1
        else:
            assert np.allclose(seen.center_uv, truth["center_uv"], atol=0.02), (seen, truth)
        assert seen.span == pytest.approx(truth["span"], rel=0.1)
        assert seen.hidden == pytest.approx(truth["occluded_frac"], abs=0.05)


def test_the_critic_reads_the_board_in_front_of_the_teddy_from_pixels(teddy_scene):
    """From the first capture view the board hides most of the teddy: the silhouette
    critic says so as the judge does; from the side it is clear, whole and centred."""
    scene, model, boxes, teddy, eye = teddy_scene
    criteria = Criteria(shot="medium", target_fill=0.5, anchor_whole=True,
                        placements=[Placement(object="teddy bear", u=0.5, v=0.5)])
    silhouettes = silhouettes_of(model, boxes, scene)
    scene_c = critic.CriticScene("teddy bear", boxes, criteria, K, silhouettes)
    assert critic.measured_by(scene_c) == {"teddy bear": "silhouette"}
    side = teddy.center + 0.8 * np.array([0.0, 1.0, 0.35]) / np.linalg.norm([0, 1, 0.35])
    for T, hidden in ((g.look_at(eye, teddy.center), True),
                      (g.look_at(side, teddy.center), False)):
        view = model.render(T, K)
        terms = critic.measure(scene_c, T, view.depth, view.alpha)
        truth = evaluate_pose(scene, T, K, T)["objects"]["teddy bear"]
        assert (terms["occluded"] > 0.5) == hidden
        assert terms["occluded"] == pytest.approx(truth["occluded_frac"], abs=0.05)
        assert terms["cut"] == 0 and terms["placement"] < 0.05


def test_an_object_without_gaussians_falls_back_to_its_box(teddy_scene):
    scene, model, boxes, teddy, _ = teddy_scene
    nowhere = {**boxes, "ghost": (teddy.center + 5.0, teddy.center + 5.1)}
    criteria = Criteria(shot="medium", target_fill=0.5, anchor_whole=True,
                        in_frame=["ghost"])
    scene_c = critic.CriticScene("teddy bear", nowhere, criteria, K,
                                 silhouettes_of(model, nowhere, scene))
    assert critic.measured_by(scene_c) == {"teddy bear": "silhouette", "ghost": "box"}
    T = g.look_at(teddy.center + np.array([0.0, 0.8, 0.3]), teddy.center)
    view = model.render(T, K)
    assert critic.measure(scene_c, T, view.depth, view.alpha)["required"] == 1


def test_what_rests_on_the_subject_is_part_of_its_silhouette():
    """The cabin on the cleaning robot hides the robot's top from an oblique camera: the
    robot is not occluded (the judge agrees), while the debris inside the bin is."""
    scene = load_scene("cabin")
    with SimWorld(scene) as world:
        robot = next(o for o in world.objects if o.label == "cleaning robot")
        model, boxes = true_world_model(world, robot.center)
    T = g.look_at(robot.center + np.array([0.7, 0.0, 0.45]), robot.center)
    criteria = Criteria(shot="medium", target_fill=0.5, anchor_whole=True)
    scene_c = critic.CriticScene("cleaning robot", boxes, criteria, K,
                                 silhouettes_of(model, boxes, scene))
    assert critic.resting_on("cleaning robot", boxes)[:2] == ["cleaning robot", "cabin"]
    view = model.render(T, K)
    truth = evaluate_pose(scene, T, K, T)["objects"]
    assert critic.measure(scene_c, T, view.depth, view.alpha)["occluded"] < 0.05
    assert truth["cleaning robot"]["occluded_frac"] < 0.05
    debris = scene_c.silhouettes.measure(["debris"], T, K, view.depth, view.alpha)
    assert debris.hidden > 0.25 and truth["debris"]["occluded_frac"] > 0.25
