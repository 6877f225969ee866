"""The judge, v2 (photoagent/sim/evaluate.py `check`, `judge_checks`): each check passes
at its bound and fails just outside it, on hand-made measurements; and on rendered
poses of the true scene, a subject hidden behind a board fails whatever it was asked,
a figure's close-up is its head's, and centring measures what the photo shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from photoagent import geometry as g
from photoagent.config import load_config
from photoagent.sim import evaluate as judge
from photoagent.sim.capture import arc_views, camera_intrinsics
from photoagent.sim.evaluate import check, evaluate_pose, judge_checks
from photoagent.sim.scene import ObjectSpec, load_scene
from photoagent.sim.world import SimWorld

CONFIG = load_config()
K = camera_intrinsics(CONFIG["camera"])


def seen(**changes) -> dict:
    """The measurements of an object seen whole, clear and centred, with `changes`."""
    metrics = {"center_uv": [0.5, 0.5], "box_uv": [0.3, 0.3, 0.7, 0.7], "figure": False,
               "head_uv": None, "head_height": 0.0, "head_hidden": 1.0, "feet_in_frame": False,
               "area_frac": 0.1, "occluded_frac": 0.0, "whole_in_frame": True,
               "azimuth_deg": 0.0, "elevation_deg": 20.0, "distance_m": 1.0,
               "camera_pitch_deg": -20.0, "span": 0.4}
    return {**metrics, **changes}


FIGURE = {"figure": True, "head_uv": [0.5, 0.3], "head_height": 0.25, "head_hidden": 0.0}

# (kind, arg, measurements that pass at the bound, measurements just outside it)
BOUNDS = [
    ("visible", "", seen(occluded_frac=0.25), seen(occluded_frac=0.26)),
    ("visible", "", seen(area_frac=0.005), seen(area_frac=0.0049)),
    ("full", "", seen(), seen(whole_in_frame=False)),
    ("full", "", seen(occluded_frac=0.25), seen(occluded_frac=0.3)),
    ("center", "", seen(center_uv=[0.56, 0.44]), seen(center_uv=[0.561, 0.5])),
    ("center", "", seen(center_uv=[0.5, 0.56]), seen(center_uv=[0.5, 0.439])),
    ("region", "upper-right quadrant", seen(center_uv=[0.5, 0.5]),
     seen(center_uv=[0.49, 0.3])),
    ("close-up", "", seen(span=0.6), seen(span=0.59)),
    ("close-up", "", seen(**{**FIGURE, "head_height": 0.2}),
     seen(**{**FIGURE, "head_height": 0.19})),
    ("close-up", "", seen(**FIGURE), seen(**FIGURE, feet_in_frame=True)),
    ("close-up", "", seen(**{**FIGURE, "head_hidden": 0.25}),
     seen(**{**FIGURE, "head_hidden": 0.26})),
    ("top-down", "", seen(elevation_deg=75.0), seen(elevation_deg=74.9)),
    ("high-angle", "", seen(elevation_deg=25.0), seen(elevation_deg=24.9)),
    ("high-angle", "", seen(elevation_deg=75.0), seen(elevation_deg=75.1)),
    ("eye-level", "", seen(elevation_deg=12.0), seen(elevation_deg=12.1)),
    ("eye-level", "", seen(elevation_deg=-12.0), seen(elevation_deg=-12.1)),
    ("low-angle", "", seen(elevation_deg=0.0, camera_pitch_deg=0.0),
     seen(elevation_deg=0.1, camera_pitch_deg=0.0)),
    ("low-angle", "", seen(elevation_deg=-10.0, camera_pitch_deg=5.0),
     seen(elevation_deg=-10.0, camera_pitch_deg=-0.1)),
    ("front", "", seen(azimuth_deg=-25.0), seen(azimuth_deg=25.1)),
    ("behind", "", seen(azimuth_deg=155.0), seen(azimuth_deg=-154.9)),
    ("side", "", seen(azimuth_deg=65.0), seen(azimuth_deg=64.9)),
    ("side", "", seen(azimuth_deg=-115.0), seen(azimuth_deg=-115.1)),
    ("side", "left", seen(azimuth_deg=90.0), seen(azimuth_deg=-90.0)),
    ("side", "right", seen(azimuth_deg=-90.0), seen(azimuth_deg=90.0)),
    ("roomy", "", seen(span=0.15), seen(span=0.14)),
    ("roomy", "", seen(span=0.6), seen(span=0.61)),
    ("roomy", "", seen(span=0.3), seen(span=0.3, whole_in_frame=False)),
]


@pytest.mark.parametrize("kind, arg, passes, fails", BOUNDS,
                         ids=[f"{b[0]}-{i}" for i, b in enumerate(BOUNDS)])
def test_each_check_passes_at_its_bound_and_fails_just_outside(kind, arg, passes, fails):
    assert check(kind, passes, arg) and not check(kind, fails, arg)


def test_a_figure_is_centred_by_its_visible_box_and_in_a_close_up_by_its_head():
    figure = seen(**FIGURE, center_uv=[0.5, 0.52])  # the body's box centred, the head high
    assert check("center", figure) and not check("center", figure, head=True)
    close = {"A": figure}
    assert not judge_checks([["close-up", "A"], ["center", "A"]], close)["center A"]
    assert judge_checks([["full", "A"], ["center", "A"]], close)["center A"]


def test_left_of_wants_a_box_that_ends_left_of_the_others_middle_both_visible():
    a, b = seen(box_uv=[0.1, 0.3, 0.49, 0.6]), seen(box_uv=[0.3, 0.3, 0.7, 0.6])
    assert judge.left_of(a, b)
    assert not judge.left_of(seen(box_uv=[0.1, 0.3, 0.51, 0.6]), b)  # past B's middle
    assert not judge.left_of(a, {**b, "occluded_frac": 0.5})  # B mostly hidden


def test_every_named_object_must_be_visible_whatever_was_asked():
    objects = {"cup": seen(occluded_frac=0.8), "can": seen(center_uv=[0.4, 0.5])}
    results = judge_checks([["center", "cup"], ["region", "can", "right"]], objects)
    assert results == {"center cup": True, "region can right": False,
                       "visible cup": False, "visible can": True}
    assert judge_checks([["visible", "can"]], objects) == {"visible can": True}


def test_an_unknown_check_or_side_is_an_error_not_a_pass():
    with pytest.raises(ValueError, match="unknown check"):
        check("artsy", seen())
    with pytest.raises(ValueError, match="expected one of left, right"):
        check("side", seen(azimuth_deg=90.0), "port")


# ------------------------------------------------------------------ rendered poses


def teddy_behind_a_board():
    """teddy_lab with a board between the capture arc's first view and the teddy, as
    PhotoBench's occlusion missions have it; the first view's eye."""
    scene = load_scene("teddy_lab")
    x = arc_views(scene, CONFIG["capture"])[0]
    first = g.spherical_to_look_at(np.array(scene.capture.focus), x, 0.0)
    eye = g.camera_center(first)
    with SimWorld(scene) as world:
        teddy = next(o for o in world.objects if o.label == "teddy bear")
    towards = (eye - teddy.center)[:2] / np.linalg.norm((eye - teddy.center)[:2])
    xy = teddy.center[:2] + 0.15 * towards
    board = ObjectSpec(label="board", shape="block", jitter=False,
                       params={"size": [0.03, 0.4, 0.45]}, position=xy.round(3).tolist(),
                       yaw_deg=math.degrees(math.atan2(towards[1], towards[0])))
    return scene.model_copy(update={"objects": [*scene.objects, board]}), teddy, eye


def test_a_teddy_hidden_behind_a_board_fails_centre_though_it_is_centred():
    """The issue's case: the camera left where the first view stood, only turned to the
    teddy (aimed at its centre), most of it hidden. From the side the board does not hide
    it, and it is centred and whole."""
    scene, teddy, eye = teddy_behind_a_board()
    checks = [["center", "teddy bear"], ["full", "teddy bear"]]
    hidden = evaluate_pose(scene, g.look_at(eye, teddy.center), K, np.eye(4))["objects"]
    assert hidden["teddy bear"]["occluded_frac"] > 0.5
    judged = judge_checks(checks, hidden)
    assert not judged["visible teddy bear"] and not judged["full teddy bear"]
    side = teddy.center + 0.8 * np.array([0.0, 1.0, 0.35]) / np.linalg.norm([0, 1, 0.35])
    clear = evaluate_pose(scene, g.look_at(side, teddy.center), K, np.eye(4))["objects"]
    assert all(judge_checks(checks, clear).values()), clear["teddy bear"]


def test_a_close_up_is_absolute_not_a_share_of_the_first_view():
    scene = load_scene("cup_can")
    with SimWorld(scene) as world:
        cup = next(o for o in world.objects if o.label == "cup")
    near = g.look_at(cup.center + 0.16 * np.array([0.8, 0.0, 0.6]), cup.center)
    far = g.look_at(cup.center + 0.5 * np.array([0.8, 0.0, 0.6]), cup.center)
    up_close = evaluate_pose(scene, near, K, near)["objects"]["cup"]
    away = evaluate_pose(scene, far, K, far)["objects"]["cup"]
    assert up_close["span"] >= judge.CLOSE_UP_SPAN and check("close-up", up_close)
    assert not check("close-up", away)  # the same however the capture began


def girl_portrait_views() -> tuple:
    """girl_portrait and two views of its person from the front: a head shot from 0.7 m
    and the whole figure from 3.2 m."""
    scene = load_scene("girl_portrait")
    with SimWorld(scene) as world:
        person = world.objects[0]
        head = world.head_center(person)
        facing = math.radians(person.facing_yaw_deg)
    portrait = g.spherical_to_look_at(head, g.Spherical(0.7, 0.0, math.radians(5)), facing)
    standing = g.spherical_to_look_at(person.center, g.Spherical(3.2, 0.0, 0.0), facing)
    return scene, portrait, standing


def test_a_figures_close_up_is_its_head_large_and_its_feet_out_of_frame():
    scene, portrait, standing = girl_portrait_views()
    close = evaluate_pose(scene, portrait, K, portrait)["objects"]["person"]
    whole = evaluate_pose(scene, standing, K, standing)["objects"]["person"]
    assert close["head_height"] >= judge.CLOSE_UP_HEAD and not close["feet_in_frame"]
    assert judge_checks([["close-up", "person"], ["eye-level", "person"]],
                        {"person": close}) == {"close-up person": True,
                                               "eye-level person": True,
                                               "visible person": True}
    assert whole["feet_in_frame"] and not check("close-up", whole)


def test_what_rests_on_a_subject_is_part_of_its_photo_not_in_its_way():
    """The cabin (a bin) on the cleaning robot hides the robot's top from an oblique
    camera; the robot is still seen whole: the bin is its load, not an occluder."""
    scene = load_scene("cabin")
    with SimWorld(scene) as world:
        robot = next(o for o in world.objects if o.label == "cleaning robot")
    T = g.look_at(robot.center + np.array([0.7, 0.0, 0.45]), robot.center)
    objects = evaluate_pose(scene, T, K, T)["objects"]
    robot_seen, cabin = objects["cleaning robot"], objects["cabin"]
    assert cabin["area_frac"] > 0.2 * robot_seen["area_frac"]  # the bin covers a part
    assert robot_seen["occluded_frac"] < 0.05 and check("full", robot_seen)
    assert objects["debris"]["occluded_frac"] > 0.25  # the bin's walls do hide its load


def test_a_figures_judgement_is_plain_json():
    """Results files hold every judgement: plain bools and floats, no numpy scalars."""
    import json

    scene, portrait, _ = girl_portrait_views()
    objects = evaluate_pose(scene, portrait, K, portrait)["objects"]
    checks = [["close-up", "person"], ["eye-level", "person"], ["center", "person"]]
    assert json.loads(json.dumps([objects, judge_checks(checks, objects)]))
