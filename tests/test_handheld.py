"""The photographer without an arm: where to stand for T*, told from the first photo's
camera in words and numbers, and the top-down map that marks it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from photoagent.errors import InputError
from photoagent.geometry import look_at
from photoagent.images import read_rgb
from photoagent.robots import HANDHELD, driver_name
from photoagent.robots.handheld import METRES, SUBJECT_DISTANCES, guidance, top_down_map


def heading(yaw_deg: float) -> np.ndarray:
    return np.array([math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg)), 0.0])


def test_a_move_left_lower_and_turned_right_is_told_in_words_and_numbers():
    eye = np.array([0.0, 0.0, 1.5])
    T_ref = look_at(eye, eye + heading(90))  # looking along +y: its left is -x
    target_eye = eye + np.array([-2.1, 0.0, -0.4])
    T_target = look_at(target_eye, target_eye + heading(90 - 25))  # turned 25 deg right
    g = guidance(T_ref, T_target, metric=True, subject=np.array([0.0, 3.0, 1.0]))
    assert g.unit == METRES
    assert (g.right, g.forward, g.up) == pytest.approx((-2.1, 0.0, -0.4), abs=1e-9)
    assert g.turn_right_deg == pytest.approx(25.0) and g.tilt_up_deg == pytest.approx(0.0)
    assert g.text == ("Stand 2.1 m to the left of where the first photo was taken, 0.4 m "
                      "lower, turned 25° right.")


def test_a_portrait_first_photo_and_a_tilt_down_are_told_from_gravity():
    eye = np.array([1.0, 1.0, 1.2])
    T_ref = look_at(eye, eye + heading(0))  # looking along +x
    roll = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    T_portrait = T_ref @ roll  # the phone held on its side: same heading, rolled 90 deg
    ahead = eye + np.array([0.5, 0.0, 0.0])
    T_target = look_at(ahead, ahead + heading(0) + np.array([0, 0, -math.tan(math.radians(20))]))
    g = guidance(T_portrait, T_target, metric=True, subject=np.array([3.0, 1.0, 0.5]))
    assert (g.right, g.forward, g.up) == pytest.approx((0.0, 0.5, 0.0), abs=1e-9)
    assert g.tilt_up_deg == pytest.approx(-20.0)
    assert g.text == ("Stand 0.5 m in front of where the first photo was taken, tilted 20° "
                      "down.")


def test_without_metric_scale_distances_are_in_first_photo_subject_distances():
    eye = np.zeros(3)
    subject = np.array([0.0, 2.0, 0.0])  # the first photo stood 2 world units away
    T_ref = look_at(eye, subject)
    T_target = look_at(np.array([1.0, 0.0, 0.0]), subject)
    g = guidance(T_ref, T_target, metric=False, subject=subject, subject_name="the castle")
    assert g.unit == SUBJECT_DISTANCES and g.subject_distance == pytest.approx(2.0)
    assert g.right == pytest.approx(0.5)
    assert g.text.startswith("Stand 0.5 d to the right of where the first photo was taken")
    assert "d is the first photo's distance to the castle" in g.text
    with pytest.raises(ValueError, match="sits on the subject"):
        guidance(T_ref, T_target, metric=False, subject=eye)


def test_the_map_marks_the_cameras_the_subject_and_where_to_stand(tmp_path):
    rng = np.random.default_rng(0)
    points = rng.normal([0.0, 3.0, 0.5], 0.3, (2000, 3))
    cameras = [look_at(np.array([x, 0.0, 1.0]), np.array([0.0, 3.0, 0.5]))
               for x in (-1.0, 0.0, 1.0)]
    T_target = look_at(np.array([2.5, 2.0, 1.0]), np.array([0.0, 3.0, 0.5]))
    path = tmp_path / "map.png"
    top_down_map(path, points, None, cameras, cameras[1], T_target, np.array([0.0, 3.0, 0.5]),
                 "the fox", 1.0, "m")
    image = read_rgb(path)
    red = (image[..., 0] > 180) & (image[..., 1] < 90) & (image[..., 2] < 90)
    blue = (image[..., 2] > 150) & (image[..., 0] < 80)
    assert red.sum() > 50 and blue.sum() > 50  # T* and the first photo are drawn
    # T* stands to the right of the first photo: its red lies right of the blue.
    assert np.nonzero(red)[1].mean() > np.nonzero(blue)[1].mean()


def test_handheld_is_the_default_driver_of_a_capture_that_is_not_simulated():
    assert driver_name("auto", False, "execute.driver", handheld=True) == HANDHELD
    assert driver_name("auto", True, "execute.driver", handheld=True) == "sim"
    assert driver_name(HANDHELD, True, "execute.driver", handheld=True) == HANDHELD
    with pytest.raises(InputError, match="expected auto, none or one of"):
        driver_name(HANDHELD, False, "capture.driver")  # capture needs an arm or a source
