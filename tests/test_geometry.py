"""Property tests of the geometry core against the conventions of DESIGN.md §3."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from photoagent import geometry as g
from photoagent.reasoning.servo import servo_to_target

INTR = g.Intrinsics.from_fov(640, 480, vertical_fov_deg=55.0)

finite = st.floats(-3.0, 3.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
unit_quat = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: np.linalg.norm(q) > 0.1
).map(lambda q: np.array(q) / np.linalg.norm(q))


def rigid(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    return g.se3(g.quat_wxyz_to_matrix(q), t)


@given(unit_quat)
def test_quaternion_matrix_round_trip(q):
    R = g.quat_wxyz_to_matrix(q)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1)
    q2 = g.matrix_to_quat_wxyz(R)
    assert np.allclose(q2, q, atol=1e-7) or np.allclose(q2, -q, atol=1e-7)


@given(unit_quat)
def test_xyzw_boundary_matches_scipy(q):
    """scipy speaks x, y, z, w: the boundary helper is the one place that converts."""
    R_scipy = Rotation.from_quat(g.quat_wxyz_to_xyzw(q)).as_matrix()
    assert np.allclose(R_scipy, g.quat_wxyz_to_matrix(q), atol=1e-9)
    assert np.allclose(g.quat_xyzw_to_wxyz(g.quat_wxyz_to_xyzw(q)), q)


@given(unit_quat, vec3, vec3)
def test_se3_inverse_and_point_mapping(q, t, p):
    T = rigid(q, t)
    assert np.allclose(T @ g.invert(T), np.eye(4), atol=1e-9)
    back = g.transform_points(g.invert(T), g.transform_points(T, p[None]))
    assert np.allclose(back[0], p, atol=1e-9)


@given(angle, st.floats(-math.pi / 2, math.pi / 2))
def test_yaw_pitch_round_trip_with_zero_roll(yaw, pitch):
    R = g.rotation_from_yaw_pitch(yaw, pitch)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1)
    assert g.roll_of(R) == pytest.approx(0, abs=1e-12)
    yaw2, pitch2 = g.yaw_pitch_of(R)
    assert pitch2 == pytest.approx(pitch, abs=1e-7)
    assert np.allclose(g.rotation_from_yaw_pitch(yaw2, pitch2), R, atol=1e-7)


def test_look_at_axes_follow_opencv_and_z_up():
    T = g.look_at(eye=[0, 0, 1], target=[2, 0, 1])  # looking along +x, level
    right, down, forward = T[:3, 0], T[:3, 1], T[:3, 2]
    assert np.allclose(forward, [1, 0, 0]) and np.allclose(down, [0, 0, -1])
    assert np.allclose(right, [0, -1, 0])  # facing +x in a z-up world, right is -y


@given(vec3, vec3)
def test_look_at_centres_the_target_with_zero_roll(eye, target):
    if np.linalg.norm(target - eye) < 1e-3:
        return
    T = g.look_at(eye, target)
    uv, z = g.project(target, T, INTR)
    assert z[0] > 0 and np.allclose(uv[0], [INTR.cx, INTR.cy], atol=1e-6)
    assert g.roll_of(T[:3, :3]) == pytest.approx(0, abs=1e-9)


def test_look_at_straight_down_is_defined_and_uses_the_heading():
    T = g.look_at(eye=[0, 0, 2], target=[0, 0, 0], heading_if_vertical=math.pi / 2)
    assert np.allclose(T[:3, 2], [0, 0, -1])
    assert g.roll_of(T[:3, :3]) == pytest.approx(0, abs=1e-12)
    # Heading +y: the image's top edge points along +y in the world.
    assert np.allclose(-T[:3, 1], [0, 1, 0], atol=1e-12)


spherical = st.builds(
    g.Spherical,
    rho=st.floats(0.2, 4.0),
    theta=st.floats(-math.pi + 1e-3, math.pi - 1e-3),
    phi=st.floats(-math.pi / 2, math.pi / 2),
)


@given(vec3, spherical, angle)
def test_spherical_pose_round_trip(anchor, x, psi):
    T = g.spherical_to_look_at(anchor, x, psi)
    x2 = g.pose_to_spherical(T, anchor, psi)
    assert x2.rho == pytest.approx(x.rho, rel=1e-9)
    assert x2.phi == pytest.approx(x.phi, abs=1e-7)
    assert abs(g.wrap_angle(x2.theta - x.theta)) < 1e-6  # also at phi = +-90 deg
    assert g.roll_of(T[:3, :3]) == pytest.approx(0, abs=1e-9)


def test_theta_zero_is_in_front_of_the_subject():
    anchor, psi = np.array([1.0, 2.0, 0.5]), math.radians(30)
    T = g.spherical_to_look_at(anchor, g.Spherical(1.5, 0.0, 0.0), psi)
    offset = g.camera_center(T) - anchor
    assert np.allclose(offset / 1.5, [math.cos(psi), math.sin(psi), 0])
    # Positive theta is counter-clockwise seen from above.
    T90 = g.spherical_to_look_at(anchor, g.Spherical(1.5, math.pi / 2, 0.0), psi)
    offset90 = g.camera_center(T90) - anchor
    assert np.cross(offset, offset90)[2] > 0


def test_top_down_keeps_the_subject_upright_and_is_continuous():
    anchor, psi = np.zeros(3), math.radians(-40)
    top = g.spherical_to_look_at(anchor, g.Spherical(1.0, 0.0, math.pi / 2), psi)
    # The subject's front projects straight below the centre, as seen when rising from
    # the front: the subject stays upright in the frame.
    front = anchor + 0.1 * np.array([math.cos(psi), math.sin(psi), 0])
    uv, _ = g.project(front, top, INTR)
    assert uv[0, 0] == pytest.approx(INTR.cx, abs=1e-6) and uv[0, 1] > INTR.cy
    almost = g.spherical_to_look_at(anchor, g.Spherical(1.0, 0.0, math.radians(89.999)), psi)
    assert np.allclose(almost[:3, :3], top[:3, :3], atol=1e-4)


@given(st.floats(0.2, 4.0), st.floats(0.2, 5.0))
def test_rho_from_scale_scales_the_projected_size_by_s(rho0, s):
    anchor, x_axis_length = np.array([0.3, -0.2, 0.4]), 0.01
    sizes = []
    for rho in (rho0, g.rho_from_scale(rho0, s)):
        T = g.spherical_to_look_at(anchor, g.Spherical(rho, 0.4, 0.3), 0.0)
        ends = np.stack([anchor, anchor + x_axis_length * T[:3, 0]])  # fronto-parallel
        uv, _ = g.project(ends, T, INTR)
        sizes.append(np.linalg.norm(uv[1] - uv[0]))
    assert sizes[1] / sizes[0] == pytest.approx(s, rel=1e-9)
    with pytest.raises(ValueError):
        g.rho_from_scale(rho0, 0.0)


@given(unit_quat, vec3, st.tuples(st.floats(0, 640), st.floats(0, 480)), st.floats(0.1, 5.0))
def test_project_backproject_round_trip(q, t, uv, depth):
    T = rigid(q, t)
    p = g.backproject(np.array([uv]), np.array([depth]), T, INTR)
    uv2, z = g.project(p, T, INTR)
    assert np.allclose(uv2[0], uv, atol=1e-6) and z[0] == pytest.approx(depth)


def test_normalised_image_coordinates():
    assert np.allclose(INTR.to_normalized([[0, 0], [640, 480]]), [[0, 0], [1, 1]])
    assert np.allclose(INTR.to_pixels(INTR.to_normalized([[123.0, 45.0]])), [[123.0, 45.0]])


small_turn = st.floats(math.radians(-12), math.radians(12))
servo_case = st.tuples(
    vec3,  # anchor
    st.floats(0.3, 3.0),  # distance
    angle,  # azimuth of the camera around the anchor
    # Zero roll can put a ray of elevation e at normalised (x, y) only when
    # |sin e| <= sqrt((1 + y^2) / (1 + x^2 + y^2)); 55 deg keeps every target in the
    # box below reachable with this lens.
    st.floats(math.radians(-55), math.radians(55)),  # elevation
    st.floats(0.12, 0.88),  # u* (normalised)
    st.floats(0.12, 0.88),  # v* (normalised)
    small_turn,  # start pose: yaw off the look-at
    small_turn,  # start pose: pitch off the look-at
)


@settings(max_examples=200, deadline=None)
@given(servo_case)
def test_servo_lands_the_anchor_on_target_with_zero_roll(case):
    anchor, rho, azimuth, elevation, u, v, d_yaw, d_pitch = case
    look = g.spherical_to_look_at(anchor, g.Spherical(rho, azimuth, elevation), 0.0)
    yaw, pitch = g.yaw_pitch_of(look[:3, :3])
    T0 = g.se3(g.rotation_from_yaw_pitch(yaw + d_yaw, pitch + d_pitch), g.camera_center(look))
    target = INTR.to_pixels([u, v])
    result = servo_to_target(T0, anchor, target, INTR)
    uv, z = g.project(anchor, result.T_world_cam, INTR)
    assert result.final_error_px < 0.5 and result.iterations <= 20
    assert z[0] > 0 and np.linalg.norm(uv[0] - target) == pytest.approx(result.final_error_px)
    assert g.roll_of(result.T_world_cam[:3, :3]) == pytest.approx(0, abs=1e-9)
    assert np.allclose(g.camera_center(result.T_world_cam), g.camera_center(T0))


def test_servo_limits_each_update_to_five_percent_of_the_width():
    anchor = np.zeros(3)
    T = g.spherical_to_look_at(anchor, g.Spherical(1.0, 0.0, 0.2), 0.0)
    target = INTR.to_pixels([0.9, 0.15])  # far from the centre: many limited steps
    steps = 0
    while True:
        before, _ = g.project(anchor, T, INTR)
        one = servo_to_target(T, anchor, target, INTR, max_updates=1)
        if one.iterations == 0:
            break
        after, _ = g.project(anchor, one.T_world_cam, INTR)
        assert np.linalg.norm(after[0] - before[0]) <= 0.05 * INTR.width
        T, steps = one.T_world_cam, steps + 1
    assert steps > 5  # the limit was active


def test_servo_out_of_reach_gets_closer_and_reports_the_error():
    """Looking 80 deg down, zero roll cannot put the anchor near the left edge."""
    anchor = np.zeros(3)
    T0 = g.spherical_to_look_at(anchor, g.Spherical(1.0, 0.0, math.radians(80)), 0.0)
    target = INTR.to_pixels([0.1, 0.5])
    start = np.linalg.norm(g.project(anchor, T0, INTR)[0][0] - target)
    result = servo_to_target(T0, anchor, target, INTR)
    uv, _ = g.project(anchor, result.T_world_cam, INTR)
    assert 0.5 < result.final_error_px < start
    assert np.linalg.norm(uv[0] - target) == pytest.approx(result.final_error_px)
    assert g.roll_of(result.T_world_cam[:3, :3]) == pytest.approx(0, abs=1e-9)


def test_servo_near_the_optical_axis_is_diagonal():
    """Yaw moves u and pitch moves v, as in Sec. III-C's near-diagonal Jacobian."""
    anchor = np.zeros(3)
    T = g.spherical_to_look_at(anchor, g.Spherical(1.0, 0.0, 0.0), 0.0)
    yaw, pitch = g.yaw_pitch_of(T[:3, :3])
    uv0, _ = g.project(anchor, T, INTR)
    turned = g.se3(g.rotation_from_yaw_pitch(yaw + 0.01, pitch), g.camera_center(T))
    uv1, _ = g.project(anchor, turned, INTR)
    assert abs(uv1[0, 0] - uv0[0, 0]) > 100 * abs(uv1[0, 1] - uv0[0, 1])
    result = servo_to_target(T, anchor, INTR.to_pixels([0.6, 0.5]), INTR)
    yaw2, pitch2 = g.yaw_pitch_of(result.T_world_cam[:3, :3])
    assert yaw2 != pytest.approx(yaw) and pitch2 == pytest.approx(pitch, abs=1e-9)


def test_opengl_transforms_json_round_trip():
    """An identity OpenGL camera looks down world -z with y up."""
    frames = [("images/0.png", np.eye(4))]
    data = {"w": 640, "h": 480, "fl_x": 500.0, "fl_y": 500.0, "cx": 320, "cy": 240,
            "frames": [{"file_path": p, "transform_matrix": T.tolist()} for p, T in frames]}
    intr, read = g.read_transforms_json(data)
    T = read[0][1]
    assert np.allclose(T[:3, 2], [0, 0, -1]) and np.allclose(T[:3, 1], [0, -1, 0])
    back = g.write_transforms_json(intr, read)
    assert np.allclose(back["frames"][0]["transform_matrix"], np.eye(4))
    assert (back["w"], back["fl_x"]) == (640, 500.0)


def test_transforms_json_with_camera_angle():
    data = {"w": 400, "h": 300, "camera_angle_x": 2 * math.atan(0.5), "frames": []}
    intr, _ = g.read_transforms_json(data)
    assert intr.fx == pytest.approx(400.0) and (intr.cx, intr.cy) == (200.0, 150.0)


@given(unit_quat, vec3)
def test_colmap_round_trip_and_camera_centre(q, t):
    T_world_cam = rigid(q, t)
    R_cw, t_cw = g.pose_to_colmap(T_world_cam)
    assert np.allclose(-R_cw.T @ t_cw, t, atol=1e-9)  # C = -R^T t
    assert np.allclose(g.colmap_to_pose(R_cw, t_cw), T_world_cam, atol=1e-9)


def test_optical_axes_converge_on_the_point_they_look_at():
    target = np.array([0.3, -0.2, 0.8])
    poses = [g.look_at(target + [math.cos(a), math.sin(a), 0.5], target)
             for a in np.linspace(-0.6, 0.6, 6)]
    assert np.allclose(g.optical_axes_convergence(poses), target, atol=1e-9)
    with pytest.raises(ValueError):
        g.optical_axes_convergence([np.eye(4), g.se3(np.eye(3), [1, 0, 0])])
