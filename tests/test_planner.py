"""The offline planner on a made-up table scene: instructions that are not the paper's,
read into the anchor, g and criteria; the lexicon table itself; reference photos."""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import pytest

from photoagent.artifacts import DetectedObject
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, camera_center, look_at, project
from photoagent.reasoning.lexicon import PLACES, SHOTS, TERMS
from photoagent.reasoning.offline import Composition, PlannerScene, plan
from photoagent.reasoning.parsing import read
from photoagent.reasoning.reference import measure
from photoagent.reasoning.solver import anchor_frame, pose_at, spherical_from_g

K = Intrinsics.from_fov(640, 480, 42.0)
SERVO = {"max_shift_fraction": 0.05, "tolerance_px": 0.5, "max_updates": 20}
TABLE = 0.7


def thing(id_: str, label: str, xy: tuple[float, float], size: tuple[float, float, float],
          facing: float | None = None, on: float = TABLE) -> DetectedObject:
    return DetectedObject(id=id_, label=label, score=1.0, bbox_xyxy=[0.4, 0.4, 0.6, 0.6],
                          center_uv=[0.5, 0.5], center_world=[xy[0], xy[1], on + size[2] / 2],
                          extent=list(size), facing_yaw_deg=facing, in_reference_view=True)


@pytest.fixture
def table() -> PlannerScene:
    """A teddy facing +y, a cup, a can, two dolls facing each other; seen from +x."""
    objects = [
        thing("teddy_bear_1", "teddy bear", (0.0, 0.0), (0.12, 0.18, 0.25), facing=90.0),
        thing("cup_1", "cup", (0.05, 0.3), (0.09, 0.09, 0.1)),
        thing("can_1", "can", (-0.2, -0.25), (0.066, 0.066, 0.12)),
        thing("doll_1", "doll", (-0.3, 0.35), (0.08, 0.06, 0.3), facing=0.0),
        thing("doll_2", "doll", (-0.1, 0.35), (0.08, 0.06, 0.3), facing=180.0),
    ]
    T_ref = look_at(np.array([0.75, 0.0, 1.05]), np.array([0.0, 0.0, 0.8]))
    return PlannerScene(objects, K, T_ref, SERVO, support_heights=(TABLE,))


def solved_pose(p, scene: PlannerScene) -> np.ndarray:
    frame = anchor_frame(np.array(p.anchor_point_world),
                         None if p.anchor_facing_yaw_deg is None
                         else math.radians(p.anchor_facing_yaw_deg), scene.T_reference)
    x = spherical_from_g(frame, p.g.s, p.g.theta_deg, p.g.phi_deg)
    return pose_at(frame, x, (p.g.u, p.g.v), K, SERVO)[1].T_world_cam


def uv_of(obj: DetectedObject, T: np.ndarray) -> np.ndarray:
    uv, z = project(np.array(obj.center_world), T, K)
    assert z[0] > 0
    return K.to_normalized(uv[0])


@pytest.mark.parametrize("text, anchor, theta, phi", [
    ("Frame the plush from straight above.", "teddy_bear_1", 0.0, 90.0),
    ("Get the mug from its right side.", "cup_1", -90.0, None),  # the teddy is in the way
    ("Shoot the teddy from the left.", "teddy_bear_1", -90.0, None),
    ("The bear's left side, please.", "teddy_bear_1", 90.0, None),
    ("A rear view of my teddy at eye level.", "teddy_bear_1", 180.0, 3.0),
    ("Show the soda can from a high angle.", "can_1", 0.0, 45.0),
])
def test_directions_and_angles_name_the_anchor_and_viewpoint(table, text, anchor, theta, phi):
    p = plan(text, table)
    assert p.anchor == anchor
    # The worded azimuth, or within 15 deg of it when something is in the way (and said).
    assert p.g.theta_deg == pytest.approx(theta, abs=15.0)
    assert p.g.theta_deg == theta or any("moved the view" in n for n in p.notes)
    if phi is not None:
        assert p.g.phi_deg == pytest.approx(phi, abs=1e-6)
        assert p.criteria.worded_phi_deg == pytest.approx(phi, abs=1e-6)
    assert p.unknown_words == []


def test_the_worded_direction_is_recorded_for_the_critic_and_only_when_worded(table):
    rear = plan("A rear view of my teddy at eye level.", table).criteria
    assert (rear.worded_theta_deg, rear.worded_phi_deg) == (180.0, 3.0)
    free = plan("Center the teddy bear.", table).criteria
    assert free.worded_theta_deg is None and free.worded_phi_deg is None


def test_a_subject_without_a_front_takes_directions_from_the_first_view(table):
    p = plan("Get the mug from its right side.", table)
    assert p.anchor_facing_yaw_deg is None
    assert any("no known front" in n for n in p.notes)


def test_closer_shot_sizes_mean_larger_scale(table):
    scales = [plan(f"{words} of the teddy", table).g.s
              for words in ("An extreme close-up", "A close-up", "A full shot", "A wide shot")]
    assert scales == sorted(scales, reverse=True)
    T = solved_pose(plan("A close-up of the teddy", table), table)
    teddy = table.objects[0]
    corners = np.array([np.add(teddy.center_world, np.multiply(teddy.extent, s) / 2)
                        for s in itertools.product((-1, 1), repeat=3)])
    uv, _ = project(corners, T, K)
    span = (uv.max(0) - uv.min(0)) / [K.width, K.height]
    assert 0.6 < span.max() <= 1.0  # the close-up fills most of the frame, all of it inside


def test_a_low_angle_keeps_the_camera_above_the_table(table):
    p = plan("A low angle shot of the can", table)
    T = solved_pose(p, table)
    assert camera_center(T)[2] >= TABLE + 0.04
    assert any("elevation raised" in n for n in p.notes)


def test_placement_words_set_the_anchor_uv_and_its_region(table):
    p = plan("Put the teddies in the lower right corner.", table)
    assert (p.g.u, p.g.v) == PLACES["lower-right quadrant"].uv
    T = solved_pose(p, table)
    u, v = uv_of(table.objects[0], T)
    assert u > 0.5 and v > 0.5


def test_a_second_object_is_placed_by_moving_the_view(table):
    table.objects.pop(0)  # the teddy stands between the mug and the can: see the next test
    p = plan("Keep the mug centred and put the soda can at the top left.", table)
    assert p.anchor == "cup_1" and (p.g.u, p.g.v) == (0.5, 0.5)
    placed = p.criteria.placements[1]
    assert placed.object == "can_1" and placed.name == "upper-left quadrant"
    T = solved_pose(p, table)
    u, v = uv_of(table.objects[1], T)
    assert u < 0.5 and v < 0.5, (u, v)
    assert "can_1" in p.criteria.in_frame


def test_a_placed_object_is_not_put_behind_another(table):
    """Where the can would be upper-left, the teddy hides it: the planner keeps the can in
    sight and whole (in the upper half) rather than in its quadrant and unseen."""
    p = plan("Keep the mug centred and put the soda can at the top left.", table)
    T = solved_pose(p, table)
    teddy, can = table.objects[0], table.objects[2]
    sight = camera_center(T) + np.linspace(0, 1, 200)[:, None] * (
        np.array(can.center_world) - camera_center(T))
    inside = np.all(np.abs(sight - teddy.center_world) <= np.divide(teddy.extent, 2), axis=1)
    assert not inside.any()
    u, v = uv_of(can, T)
    assert 0.05 < u < 0.95 and v < 0.5, (u, v)


def test_mood_words_are_defaults_that_explicit_words_override(table):
    dramatic = plan("A dramatic photo of the teddy", table)
    assert dramatic.criteria.shot == "medium"
    assert dramatic.g.u != 0.5  # off-centre
    assert dramatic.g.phi_deg < 10  # low (raised only to clear the table)
    overridden = plan("A dramatic top-down photo of the teddy, centred", table)
    assert overridden.g.phi_deg == 90.0 and (overridden.g.u, overridden.g.v) == (0.5, 0.5)


def test_a_plural_frames_the_group_and_a_facing_pair_is_seen_side_on(table):
    p = plan("The toys facing off, with tension.", table)
    assert p.group == ["doll_1", "doll_2"]
    assert abs(p.g.theta_deg) == 90.0  # both faces in profile
    assert sorted(p.criteria.in_frame) == ["doll_1", "doll_2"]
    middle = np.mean([o.center_world for o in table.objects[3:]], axis=0)
    assert np.allclose(p.anchor_point_world[:2], middle[:2], atol=1e-3)


def test_possessive_heads_and_pronouns_pick_the_subject(table):
    person = thing("person_1", "person", (-1.2, -0.8), (0.3, 0.5, 1.6), facing=0.0, on=0.0)
    scene = PlannerScene([*table.objects, person], K, table.T_reference, SERVO)
    assert plan("Capture her from behind", scene).anchor == "person_1"
    assert plan("the doll's cup, close up", scene).anchor == "cup_1"


def test_unknown_words_are_reported(table):
    p = plan("Photograph the teddy bear with a flurbish glow", table)
    assert p.unknown_words == ["flurbish", "glow"]
    assert any("flurbish" in n for n in p.notes)


def test_a_subject_outside_the_noun_table_is_the_likely_subject_in_the_users_words(table):
    p = plan("Photograph the giraffe", table)
    assert p.unknown_words == [] and p.anchor == "teddy_bear_1"
    assert any("'giraffe'" in n and "likely subject" in n for n in p.notes)
    # detect named the likely subject in the user's words: the parser finds it by them
    renamed = [thing("red_tractor_1", "red tractor", (0.0, 0.0), (0.3, 0.2, 0.2)),
               *table.objects[1:]]
    scene = PlannerScene(renamed, K, table.T_reference, SERVO, support_heights=(TABLE,))
    p = plan("Take a full shot of the red tractor.", scene)
    assert p.anchor == "red_tractor_1" and not any("likely subject" in n for n in p.notes)


def test_an_absent_object_is_refused_with_what_was_found(table):
    with pytest.raises(InputError, match="names 'cat'.*only: can, cup, doll, teddy bear"):
        plan("Photograph the cat", table)


def test_a_reference_photo_sets_placement_and_scale(table):
    reference = Composition(center_uv=(0.3, 0.6), fill=0.4, horizon_tilt_deg=2.0)
    p = plan("Photograph the teddy like the reference", table, reference)
    assert (p.g.u, p.g.v) == (0.3, 0.6) and p.criteria.target_fill == 0.4
    assert any("reference photo sets" in n and "zero roll" in n for n in p.notes)
    assert plan("Photograph the teddy", table).g.s > p.g.s  # 0.4 fill is farther than medium


def test_reference_composition_is_measured():
    image = np.full((480, 640, 3), 200, np.uint8)
    cv2.fillPoly(image, [np.array([[0, 320], [640, 280], [640, 480], [0, 480]])], (90, 120, 60))
    cv2.rectangle(image, (100, 80), (220, 260), (200, 30, 30), -1)
    c = measure(image)
    assert c.center_uv == pytest.approx((160 / 640, 170 / 480), abs=0.01)
    assert c.fill == pytest.approx(180 / 480, abs=0.02)
    assert c.horizon_tilt_deg == pytest.approx(math.degrees(math.atan2(40, 640)), abs=0.5)
    plain = np.full((240, 320, 3), 128, np.uint8)
    cv2.circle(plain, (240, 60), 30, (20, 20, 200), -1)
    c = measure(plain)
    assert c.horizon_tilt_deg is None and c.center_uv == pytest.approx((0.75, 0.25), abs=0.01)


def test_the_lexicon_table_is_consistent():
    phrases = [p for t in TERMS for p in t.phrases]
    assert len(phrases) == len(set(phrases)), "a phrase in two terms"
    for term in TERMS:
        assert term.why, term.phrases
        for slot, value in term.sets.items():
            assert slot in ("shot", "phi_deg", "theta_deg", "place")
            if slot == "shot":
                assert value in SHOTS
            if slot == "place":
                assert value in PLACES
            if slot == "theta_deg" and isinstance(value, str):
                assert value in ("profile", "three-quarter")
    assert read("a close-up, top-down").unknown == []
