"""The embedded simulated world: scenes, rendering conventions, the arm's IK, evaluation."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from photoagent import geometry as g
from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.reasoning.servo import servo_to_target
from photoagent.sim.robot import MobilePanda
from photoagent.sim.scene import SCENES_DIR, load_scene, unique_labels
from photoagent.sim.world import SimWorld

CONFIG = load_config()
K = g.Intrinsics(320, 240, 260.0, 260.0, 161.5, 118.0)  # off-centre principal point
SCENES = sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))
PAPER_LABELS = {
    "banana": {"banana"}, "cabin": {"cleaning robot", "cabin"}, "cup_can": {"cup", "can"},
    "teddy_lab": {"teddy bear"}, "dolls_confrontation": {"doll"},
    "robodog_factory": {"robot dog", "box"}, "truck_warehouse": {"truck"},
    "girl_portrait": {"person"}, "girl_reading": {"person", "book"},
    "man_whiteboard": {"person", "whiteboard"}, "girl_library": {"person", "shelf"},
}


def test_the_papers_scenes_are_all_there():
    assert set(PAPER_LABELS) <= set(SCENES)


@pytest.mark.parametrize("name", SCENES)
def test_every_scene_loads_and_renders_its_subject(name):
    scene = load_scene(name)
    with SimWorld(scene) as world:
        labels = {o.label for o in world.objects}
        assert PAPER_LABELS.get(name, set()) <= labels
        subject = next(o for o in world.objects if o.label == scene.subject)
        spec = scene.capture
        x = g.Spherical(spec.radius, math.radians(spec.azimuth_deg),
                        math.radians(spec.elevation_deg))
        T = g.spherical_to_look_at(subject.center, x, 0.0)
        image = world.render(T, K)
        assert image.rgb.shape == (240, 320, 3) and image.rgb.std() > 10
        assert np.count_nonzero(image.instance == world.objects.index(subject)) > 50
        if name in ("girl_portrait", "dolls_confrontation"):
            assert subject.facing_yaw_deg is not None


def test_seed_jitters_poses_and_colours_within_the_stated_ranges():
    nominal, a, b = load_scene("cup_can"), load_scene("cup_can", 7), load_scene("cup_can", 7)
    assert a == b  # reproducible
    j = nominal.jitter
    moved = False
    for o0, o1 in zip(nominal.objects, a.objects, strict=True):
        dxy = np.abs(np.array(o1.position[:2]) - o0.position[:2])
        assert np.all(dxy <= j.position_m + 1e-12) and abs(o1.yaw_deg - o0.yaw_deg) <= j.yaw_deg
        if o0.color is not None:
            assert np.all(np.abs(np.array(o1.color) - o0.color) <= j.color + 1e-12)
        moved |= bool(dxy.max() > 1e-4)
    assert moved and load_scene("cup_can", 0) == nominal


def test_bad_scene_files_name_the_file_and_field(tmp_path):
    with pytest.raises(InputError, match="unknown scene 'nope'; known scenes: banana"):
        load_scene("nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nsubject: x\ncapture: {focus: [0, 0, 0], radius: 1}\n"
                   "objects: [{label: x, shape: can, position: [0, 0]}]\n")
    with pytest.raises(InputError, match=f"{bad}: field 'robot': Field required"):
        load_scene(str(bad))
    text = bad.read_text().replace("subject: x", "subject: y")
    bad.write_text(text + "robot: {base: [1, 0, 0]}\n")
    with pytest.raises(InputError, match="subject 'y' is not the label of an object"):
        load_scene(str(bad))


def test_labels_are_made_unique_in_order():
    assert unique_labels(["doll", "shelf", "doll", "doll"]) == ["doll", "shelf", "doll#2", "doll#3"]


def test_render_follows_the_opencv_camera_and_metric_depth():
    """An object's centre projects onto its own pixels, and depth is z along the axis."""
    scene = load_scene("cup_can")
    with SimWorld(scene) as world:
        can = next(o for o in world.objects if o.label == "can")
        T = g.look_at(can.center + np.array([0.5, 0.2, 0.3]), can.center)
        # Turn the camera so the can sits off-centre (tests cx, cy and the y-down axis).
        T = servo_to_target(T, can.center, K.to_pixels([0.3, 0.7]), K).T_world_cam
        image = world.render(T, K)
        u, v = np.round(K.to_pixels([0.3, 0.7])).astype(int)
        assert image.instance[v, u] == world.objects.index(can)
        _, z_centre = g.project(can.center, T, K)
        surface = image.depth[v, u]
        assert z_centre[0] - can.extent[0] <= surface <= z_centre[0]
        # The depth back-projects onto the can: within its box.
        p = g.backproject(np.array([[u, v]]), np.array([surface]), T, K)[0]
        assert np.all(np.abs(p - can.center) <= can.extent / 2 + 0.005)


@pytest.fixture(scope="module")
def teddy_robot():
    scene = load_scene("teddy_lab")
    world = SimWorld(scene)
    x, y, yaw = scene.robot.base
    robot = MobilePanda(world, np.array([x, y, math.radians(yaw)]), CONFIG["robot"])
    yield scene, world, robot
    world.close()


def test_ik_reaches_a_view_within_a_millimetre_and_half_a_degree(teddy_robot):
    scene, world, robot = teddy_robot
    teddy = world.objects[0]
    T = g.spherical_to_look_at(teddy.center, g.Spherical(0.6, math.radians(15), 0.4), 0.0)
    result = robot.solve(T)
    assert result.reachable, result.reason
    assert result.pos_err_m < 1e-3 and result.rot_err_deg < 0.5 and not result.base_moved
    reached = robot.move_to(result)
    assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) < 1e-3
    assert np.all(result.joints >= robot.lower) and np.all(result.joints <= robot.upper)


def test_ik_moves_the_base_only_when_the_arm_cannot_reach(teddy_robot, monkeypatch):
    scene, world, robot = teddy_robot
    teddy = world.objects[0]
    behind = g.spherical_to_look_at(teddy.center, g.Spherical(0.6, math.radians(180), 0.3), 0.0)
    result = robot.solve(behind)
    assert result.reachable and result.base_moved, result.reason
    assert np.allclose(robot.base, [*scene.robot.base[:2], math.radians(scene.robot.base[2])])
    monkeypatch.setitem(robot.conf, "allow_base_motion", False)
    refused = robot.solve(behind)
    assert not refused.reachable and "unreachable: residual" in refused.reason


def test_forward_kinematics_in_numpy_is_pybullets(teddy_robot):
    """IK's batched forward kinematics (the URDF's chain in numpy) gives the camera pose
    pybullet's own gives, for any base and joints, to pybullet's float precision."""
    scene, world, robot = teddy_robot
    rng = np.random.default_rng(3)
    bases = rng.uniform([-2, -2, -math.pi], [2, 2, math.pi], (20, 3))
    joints = rng.uniform(robot.lower, robot.upper, (20, 7))
    for base, q in zip(bases, joints, strict=True):
        robot.set_configuration(base, q)
        assert np.abs(robot.camera_poses(base, q[None])[0] - robot.camera_pose()).max() < 1e-6
    robot.set_configuration(robot.base, robot.joints)


def test_ik_refuses_a_pose_inside_the_table(teddy_robot):
    scene, world, robot = teddy_robot
    inside = g.look_at([0.3, 0.0, 0.6], [0.0, 0.0, 0.6])  # below the table top
    result = robot.solve(inside)
    assert not result.reachable and ("collision" in result.reason
                                     or "unreachable" in result.reason)
    with pytest.raises(ValueError, match="unreachable"):
        robot.move_to(result)


@pytest.mark.parametrize("azimuth, elevation", [(0, 20), (60, 10), (-100, 35), (100, 0)])
def test_eval_reports_the_cameras_angles_around_the_subject(azimuth, elevation):
    """A figure's angles are measured from its head: "eye level" is the eyes' height."""
    from photoagent.sim.evaluate import evaluate_pose

    scene = load_scene("girl_portrait")
    with SimWorld(scene) as world:
        person = world.objects[0]
        facing = math.radians(person.facing_yaw_deg)
        T = g.spherical_to_look_at(
            world.head_center(person),
            g.Spherical(2.5, math.radians(azimuth), math.radians(elevation)), facing)
    result = evaluate_pose(scene, T, K, reference_T=T, anchor="person")
    o = result["objects"]["person"]
    assert o["azimuth_deg"] == pytest.approx((azimuth + 180) % 360 - 180, abs=1e-6)
    assert o["elevation_deg"] == pytest.approx(elevation, abs=1e-6)
    assert o["distance_m"] == pytest.approx(2.5, abs=1e-9)
    assert o["area_frac"] > 0.01 and abs(result["camera"]["roll_deg"]) < 1e-9
    assert set(o) >= {"center_uv", "area_frac", "whole_in_frame", "occluded_frac",
                      "azimuth_deg", "elevation_deg", "distance_m", "span"}


def test_eval_measures_a_figure_by_its_visible_box_and_its_head():
    """A head shot centres the head (`head_uv`) and cuts the figure; aimed at the body's
    middle, the whole visible figure's box is centred and the head is high in the
    frame."""
    from photoagent.sim.evaluate import evaluate_pose

    scene = load_scene("girl_portrait")
    with SimWorld(scene) as world:
        person = world.objects[0]
        skull = world.head_center(person)
        facing = math.radians(person.facing_yaw_deg)
    view = g.Spherical(1.2, 0.0, math.radians(5))
    at_head = evaluate_pose(scene, g.spherical_to_look_at(skull, view, facing), K, np.eye(4))
    o = at_head["objects"]["person"]
    assert o["figure"] and o["whole_in_frame"] is False  # a head shot crops
    assert o["head_uv"] == pytest.approx([0.5, 0.5], abs=0.02)
    assert o["center_uv"][1] > 0.6  # the visible body's box hangs below the head
    far = g.Spherical(3.2, 0.0, math.radians(5))
    at_body = evaluate_pose(scene, g.spherical_to_look_at(person.center, far, facing), K,
                            np.eye(4))["objects"]["person"]
    assert at_body["whole_in_frame"] and at_body["feet_in_frame"]
    assert at_body["center_uv"] == pytest.approx([0.5, 0.5], abs=0.03)
    assert at_body["head_uv"][1] < 0.3


def test_eval_centre_and_span_are_the_silhouettes_not_the_box():
    """An object nothing hides: its centre and span are those of its pixels' box in the
    photo, whatever its 3D box projects to."""
    from photoagent.sim.evaluate import check, evaluate_pose

    scene = load_scene("cup_can")
    with SimWorld(scene) as world:
        index = next(i for i, o in enumerate(world.objects) if o.label == "cup")
        cup = world.objects[index]
        T = g.look_at(cup.center + [0.35, 0.25, 0.3], cup.center)
        v, u = np.nonzero(world.render(T, K).instance == index)
        corners = np.array([cup.center + 0.5 * cup.extent * np.array(s)
                            for s in itertools.product((-1, 1), repeat=3)])
        box_uv, _ = g.project(corners, T, K)
    o = evaluate_pose(scene, T, K, T)["objects"]["cup"]
    assert o["occluded_frac"] < 0.01 and not o["figure"]
    width, height = (u.max() - u.min() + 1) / K.width, (v.max() - v.min() + 1) / K.height
    assert o["span"] == pytest.approx(max(width, height), abs=1e-9)
    assert o["center_uv"] == pytest.approx([(u.min() + u.max() + 1) / 2 / K.width,
                                            (v.min() + v.max() + 1) / 2 / K.height], abs=1e-9)
    box_span = ((box_uv.max(0) - box_uv.min(0)) / [K.width, K.height]).max()
    assert o["span"] < 0.9 * box_span  # the box of a rotated mug is larger than the mug
    json.dumps([o, check("center", o), check("full", o)])  # results files hold them


def test_the_judge_imports_nothing_from_the_agent():
    """The judge's definitions are its own: importing it (the truth's evaluation, the
    benchmark's judge, oracle search, missions and tables) and loading the missions'
    definitions (with the instruction set's phrasings) load no module of the agent's
    reasoning or perception."""
    code = ("import sys, photoagent.sim.evaluate, photoagent.bench.judge, "
            "photoagent.bench.oracle, photoagent.bench.missions, photoagent.bench.tables; "
            "photoagent.bench.missions.load_suite(); "
            "print(sorted(m for m in sys.modules if "
            "m.startswith(('photoagent.reasoning', 'photoagent.perception'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "[]"


def test_eval_sees_the_backdrop_hide_the_person_from_behind():
    from photoagent.sim.evaluate import evaluate_pose

    scene = load_scene("girl_portrait")
    with SimWorld(scene) as world:
        person = world.objects[0]
        T = g.spherical_to_look_at(person.center, g.Spherical(2.5, math.pi, 0.0),
                                   math.radians(person.facing_yaw_deg))
    o = evaluate_pose(scene, T, K, reference_T=T)["objects"]["person"]
    assert o["area_frac"] == 0 and o["occluded_frac"] == 1.0 and o["whole_in_frame"]


def test_eval_measures_occlusion_and_framing():
    from photoagent.sim.evaluate import evaluate_pose

    scene = load_scene("cup_can")
    with SimWorld(scene) as world:
        cup = next(o for o in world.objects if o.label == "cup")
        book = next(o for o in world.objects if o.label == "book")
    # Look at the book over the cup, low and close: the cup hides part of the book.
    eye = cup.center + 0.35 * (cup.center - book.center) / np.linalg.norm(cup.center - book.center)
    T = g.look_at(eye + [0, 0, 0.01], book.center)
    result = evaluate_pose(scene, T, K, reference_T=T)
    assert result["objects"]["book"]["occluded_frac"] > 0.05
    far = evaluate_pose(scene, g.look_at(cup.center + [1.0, 0, 0.6], cup.center), K, T)
    cup = far["objects"]["cup"]
    assert cup["whole_in_frame"] and cup["occluded_frac"] < 0.05


def test_the_judges_regions_hold_the_planners_placements():
    """The judge keeps its own regions, apart from the planner's lexicon: each placement
    the planner aims at lies in the judge's region of that name."""
    from photoagent.reasoning.lexicon import PLACES
    from photoagent.sim.evaluate import REGIONS

    aimed = {name: place.uv for name, place in PLACES.items() if place.uv is not None}
    assert set(aimed) == set(REGIONS)
    for name, (u, v) in aimed.items():
        u0, v0, u1, v1 = REGIONS[name]
        assert u0 <= u <= u1 and v0 <= v <= v1, name
