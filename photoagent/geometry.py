"""The geometry core: SE(3), quaternions, look-at, the spherical camera parameterisation,
pinhole projection and frame conversions (the visual servo of Sec. III-C, built on
them, is photoagent/reasoning/servo.py).

Conventions (DESIGN.md §3), used everywhere:
- metres and radians; world frame right-handed with z up;
- camera frame OpenCV: x right, y down, z forward; intrinsics in pixels;
- `T_a_b` maps points in frame b into frame a; poses are `T_world_cam` (camera-to-world);
- quaternions are (w, x, y, z); `quat_xyzw_to_wxyz` / `quat_wxyz_to_xyzw` are the only
  converters for the scipy / ROS / pycolmap order.

A camera with zero roll (its x axis horizontal) is fully described by the azimuth `yaw`
of its optical axis in the world xy-plane and the elevation `pitch` of that axis
(pitch = -pi/2 looks straight down). `rotation_from_yaw_pitch` builds it and stays
defined at pitch = +-pi/2, where yaw sets how the image is turned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

# An optical axis whose horizontal part is shorter than this is treated as vertical.
_VERTICAL_EPS = 1e-9


# --------------------------------------------------------------------------- SE(3)


def se3(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Build a 4x4 transform from a rotation `R` [3, 3] and a translation `t` [3]."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform [4, 4], without a general matrix inverse."""
    R = T[:3, :3]
    t = T[:3, 3]
    return se3(R.T, -R.T @ t)


def transform_points(T_a_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """Map points [N, 3] in frame b into frame a."""
    points_b = np.asarray(points_b, dtype=float)
    return points_b @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def camera_center(T_world_cam: np.ndarray) -> np.ndarray:
    """The camera's position [3] in the world."""
    return np.asarray(T_world_cam, dtype=float)[:3, 3].copy()


# --------------------------------------------------------------------- quaternions


def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix [3, 3] from a quaternion (w, x, y, z); normalises q first."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) with w >= 0 from a rotation matrix [3, 3] (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    trace = np.trace(R)
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_xyzw_to_wxyz(q_xyzw: np.ndarray) -> np.ndarray:
    """Boundary helper: scipy / ROS / pycolmap order (x, y, z, w) to ours (w, x, y, z)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float)
    return np.array([w, x, y, z])


def quat_wxyz_to_xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    """Boundary helper: ours (w, x, y, z) to scipy / ROS / pycolmap order (x, y, z, w)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float)
    return np.array([x, y, z, w])


# ------------------------------------------------------------ zero-roll orientation


def rotation_from_yaw_pitch(yaw: float, pitch: float) -> np.ndarray:
    """R_world_cam [3, 3] of a zero-roll camera whose optical axis has azimuth `yaw` and
    elevation `pitch` (radians; pitch is clipped to [-pi/2, pi/2])."""
    pitch = float(np.clip(pitch, -math.pi / 2, math.pi / 2))
    forward = np.array(
        [math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)]
    )
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(forward, right)
    return np.stack([right, down, forward], axis=1)


def yaw_pitch_of(R_world_cam: np.ndarray) -> tuple[float, float]:
    """(yaw, pitch) of a camera's optical axis; for a vertical axis the yaw comes from the
    camera's x axis, so it inverts `rotation_from_yaw_pitch` everywhere."""
    R = np.asarray(R_world_cam, dtype=float)
    forward, right = R[:, 2], R[:, 0]
    pitch = math.asin(float(np.clip(forward[2], -1.0, 1.0)))
    if math.hypot(forward[0], forward[1]) > _VERTICAL_EPS:
        yaw = math.atan2(forward[1], forward[0])
    else:
        yaw = math.atan2(right[0], -right[1])
    return yaw, pitch


def roll_of(R_world_cam: np.ndarray) -> float:
    """Elevation of the camera's x axis above the horizontal plane (0 for a level horizon)."""
    return math.asin(float(np.clip(np.asarray(R_world_cam)[2, 0], -1.0, 1.0)))


def look_at(eye: np.ndarray, target: np.ndarray, heading_if_vertical: float = 0.0) -> np.ndarray:
    """T_world_cam [4, 4] of a zero-roll camera at `eye` looking at `target` (world z up).

    When the view is straight up or down the up vector is degenerate; the camera then
    takes the azimuth `heading_if_vertical` (radians) for its optical axis as if tilted by
    an infinitesimal amount, which fixes how the image is turned.
    """
    eye = np.asarray(eye, dtype=float)
    direction = np.asarray(target, dtype=float) - eye
    distance = np.linalg.norm(direction)
    if distance == 0:
        raise ValueError("look_at: eye and target coincide")
    forward = direction / distance
    pitch = math.asin(float(np.clip(forward[2], -1.0, 1.0)))
    if math.hypot(forward[0], forward[1]) > _VERTICAL_EPS:
        yaw = math.atan2(forward[1], forward[0])
    else:
        yaw = heading_if_vertical
    return se3(rotation_from_yaw_pitch(yaw, pitch), eye)


# --------------------------------------------------------- spherical parameterisation


@dataclass(frozen=True)
class Spherical:
    """Camera position around an anchor: distance `rho` (m), azimuth `theta` from the
    subject's facing (rad, counter-clockwise seen from above), elevation `phi` (rad)."""

    rho: float
    theta: float
    phi: float

    def to_json(self) -> dict[str, float]:
        return {
            "rho": self.rho,
            "theta_deg": math.degrees(self.theta),
            "phi_deg": math.degrees(self.phi),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Spherical:
        return cls(float(d["rho"]), math.radians(d["theta_deg"]), math.radians(d["phi_deg"]))


def rotation_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """The angle (deg) of the rotation between R_a and R_b [3, 3]."""
    cos = (np.trace(R_a.T @ R_b) - 1) / 2
    return math.degrees(math.acos(float(np.clip(cos, -1.0, 1.0))))


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def spherical_to_position(anchor: np.ndarray, x: Spherical, facing_yaw: float) -> np.ndarray:
    """p_cam = a + rho (cos phi cos(psi+theta), cos phi sin(psi+theta), sin phi)."""
    azimuth = facing_yaw + x.theta
    offset = np.array(
        [
            math.cos(x.phi) * math.cos(azimuth),
            math.cos(x.phi) * math.sin(azimuth),
            math.sin(x.phi),
        ]
    )
    return np.asarray(anchor, dtype=float) + x.rho * offset


def spherical_to_look_at(anchor: np.ndarray, x: Spherical, facing_yaw: float) -> np.ndarray:
    """T_world_cam looking from the spherical position at the anchor with zero roll.

    At phi = +-90 deg the image keeps the orientation of the limit approached from azimuth
    psi + theta, so with theta = 0 a top-down photo shows the subject upright (its front
    towards the bottom edge) and the pose is continuous in phi.
    """
    eye = spherical_to_position(anchor, x, facing_yaw)
    return look_at(eye, anchor, heading_if_vertical=facing_yaw + x.theta + math.pi)


def pose_to_spherical(T_world_cam: np.ndarray, anchor: np.ndarray, facing_yaw: float) -> Spherical:
    """Spherical coordinates of a camera's position around the anchor (PoseToSpherical of
    Algorithm 1). Directly above or below the anchor the azimuth is read from the camera's
    heading, inverting `spherical_to_look_at`."""
    offset = camera_center(T_world_cam) - np.asarray(anchor, dtype=float)
    rho = float(np.linalg.norm(offset))
    if rho == 0:
        raise ValueError("pose_to_spherical: the camera sits on the anchor")
    phi = math.asin(float(np.clip(offset[2] / rho, -1.0, 1.0)))
    if math.hypot(offset[0], offset[1]) > _VERTICAL_EPS * rho:
        azimuth = math.atan2(offset[1], offset[0])
    else:
        azimuth = yaw_pitch_of(T_world_cam[:3, :3])[0] - math.pi
    return Spherical(rho, wrap_angle(azimuth - facing_yaw), phi)


def rho_from_scale(rho0: float, s: float) -> float:
    """Distance that scales the anchor's on-screen size by `s` (Eq. rho_scale_correct)."""
    if s <= 0:
        raise ValueError(f"scale ratio s must be > 0, got {s}")
    return rho0 / s


# ------------------------------------------------------------------------ pinhole


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels for an image of `width` x `height`."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    @classmethod
    def from_fov(cls, width: int, height: int, vertical_fov_deg: float) -> Intrinsics:
        f = 0.5 * height / math.tan(math.radians(vertical_fov_deg) / 2)
        return cls(width, height, f, f, width / 2, height / 2)

    def to_json(self) -> dict[str, float]:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Intrinsics:
        return cls(int(d["width"]), int(d["height"]), float(d["fx"]), float(d["fy"]),
                   float(d["cx"]), float(d["cy"]))

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same camera for an image resized to `width` x `height`."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(width, height, self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy)

    def within(self, max_side: int) -> Intrinsics:
        """The same camera for the image shrunk so its longer side is at most `max_side`
        (never enlarged)."""
        scale = min(1.0, max_side / max(self.width, self.height))
        return self.scaled(round(self.width * scale), round(self.height * scale))

    def to_normalized(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixel coordinates [..., 2] to the JSON convention: (0,0) top-left, (1,1) bottom-right."""
        return np.asarray(uv_px, dtype=float) / np.array([self.width, self.height])

    def to_pixels(self, uv_norm: np.ndarray) -> np.ndarray:
        """Normalised image coordinates [..., 2] to pixels."""
        return np.asarray(uv_norm, dtype=float) * np.array([self.width, self.height])


def project(
    points_world: np.ndarray, T_world_cam: np.ndarray, intrinsics: Intrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points [N, 3] to pixels [N, 2] and camera-frame depths z [N].

    Points behind the camera (z <= 0) come back with their depth; their pixels are
    meaningless and the caller filters on depth.
    """
    points_cam = transform_points(invert(T_world_cam), np.atleast_2d(points_world))
    z = points_cam[:, 2]
    safe_z = np.where(np.abs(z) > 1e-12, z, 1e-12)
    u = intrinsics.fx * points_cam[:, 0] / safe_z + intrinsics.cx
    v = intrinsics.fy * points_cam[:, 1] / safe_z + intrinsics.cy
    return np.stack([u, v], axis=1), z


def backproject(
    uv_px: np.ndarray, depth: np.ndarray, T_world_cam: np.ndarray, intrinsics: Intrinsics
) -> np.ndarray:
    """World points [N, 3] of pixels [N, 2] at camera-frame depths z [N]."""
    uv_px = np.atleast_2d(np.asarray(uv_px, dtype=float))
    depth = np.asarray(depth, dtype=float).reshape(-1)
    x = (uv_px[:, 0] - intrinsics.cx) / intrinsics.fx * depth
    y = (uv_px[:, 1] - intrinsics.cy) / intrinsics.fy * depth
    return transform_points(T_world_cam, np.stack([x, y, depth], axis=1))


def optical_axes_convergence(poses: list[np.ndarray]) -> np.ndarray:
    """The point [3] closest, in least squares, to the optical axes of the cameras
    `T_world_cam` (where a capture trajectory was aimed)."""
    A, b = np.zeros((3, 3)), np.zeros(3)
    for T in poses:
        c, d = T[:3, 3], T[:3, 2] / np.linalg.norm(T[:3, 2])
        P = np.eye(3) - np.outer(d, d)  # projects onto the plane normal to the axis
        A += P
        b += P @ c
    if np.linalg.matrix_rank(A) < 3:
        raise ValueError("optical_axes_convergence: the axes are parallel")
    return np.linalg.solve(A, b)


# ------------------------------------------------------------- frame conversions

# OpenGL cameras (nerfstudio, instant-ngp, Blender) look down -z with y up: flip y and z.
_OPENGL_FROM_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])


def opengl_to_opencv_pose(c2w_opengl: np.ndarray) -> np.ndarray:
    """A camera-to-world matrix of an OpenGL camera to our T_world_cam (OpenCV camera)."""
    return np.asarray(c2w_opengl, dtype=float) @ _OPENGL_FROM_OPENCV


def opencv_to_opengl_pose(T_world_cam: np.ndarray) -> np.ndarray:
    """Our T_world_cam to the camera-to-world matrix of an OpenGL camera."""
    return np.asarray(T_world_cam, dtype=float) @ _OPENGL_FROM_OPENCV


def colmap_to_pose(R_cam_world: np.ndarray, t_cam_world: np.ndarray) -> np.ndarray:
    """COLMAP's world-to-camera (R, t) to T_world_cam; the camera centre is -R^T t."""
    return invert(se3(R_cam_world, t_cam_world))


def pose_to_colmap(T_world_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """T_world_cam to COLMAP's world-to-camera (R [3, 3], t [3])."""
    T_cam_world = invert(T_world_cam)
    return T_cam_world[:3, :3], T_cam_world[:3, 3]


def read_transforms_json(data: dict[str, Any]) -> tuple[Intrinsics, list[tuple[str, np.ndarray]]]:
    """Intrinsics and (file_path, T_world_cam) frames of a nerfstudio / instant-ngp
    transforms.json (shared intrinsics at the top level; per-frame ones are not supported)."""
    width, height = int(data["w"]), int(data["h"])
    if "fl_x" in data:
        fx = float(data["fl_x"])
        fy = float(data.get("fl_y", fx))
    else:
        fx = 0.5 * width / math.tan(0.5 * float(data["camera_angle_x"]))
        fy = fx
    intrinsics = Intrinsics(
        width, height, fx, fy, float(data.get("cx", width / 2)), float(data.get("cy", height / 2))
    )
    frames = [
        (str(f["file_path"]), opengl_to_opencv_pose(np.array(f["transform_matrix"], dtype=float)))
        for f in data["frames"]
    ]
    return intrinsics, frames


def write_transforms_json(
    intrinsics: Intrinsics, frames: list[tuple[str, np.ndarray]]
) -> dict[str, Any]:
    """A nerfstudio transforms.json dict (OpenGL cameras) for the given frames."""
    return {
        "camera_model": "OPENCV",
        "w": intrinsics.width,
        "h": intrinsics.height,
        "fl_x": intrinsics.fx,
        "fl_y": intrinsics.fy,
        "cx": intrinsics.cx,
        "cy": intrinsics.cy,
        "frames": [
            {"file_path": path, "transform_matrix": opencv_to_opengl_pose(T).tolist()}
            for path, T in frames
        ],
    }


def azimuth_to_camera(point: np.ndarray, T_world_cam: np.ndarray) -> float:
    """The yaw (world xy-plane, radians) of the direction from `point` [3] to the camera."""
    to_camera = camera_center(T_world_cam)[:2] - np.asarray(point)[:2]
    return math.atan2(float(to_camera[1]), float(to_camera[0]))


def facing_relative(facing_yaw: float, point: np.ndarray, T_world_cam: np.ndarray) -> float:
    """A facing yaw relative to the camera: the facing minus the azimuth from `point` [3]
    (the object) to the camera, wrapped to [-pi, pi); 0 when it faces the camera."""
    return wrap_angle(facing_yaw - azimuth_to_camera(point, T_world_cam))


def facing_from_relative(relative: float, point: np.ndarray, T_world_cam: np.ndarray) -> float:
    """The world facing yaw of an object at `point` [3] facing `relative` to the camera."""
    return wrap_angle(relative + azimuth_to_camera(point, T_world_cam))


def trimmed_bounds(points: np.ndarray, floor_z: float | None = None, trim: float = 0.005
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(low [3], high [3]) of world points [N, 3] with the `trim` share cut at each end of
    each axis; `floor_z`, the top of what the points rest on, lowers the bottom to it when
    they stop within 5 cm of it (views never see an underside) and reach above it."""
    lo = np.quantile(points, trim, axis=0)
    hi = np.quantile(points, 1.0 - trim, axis=0)
    if floor_z is not None and lo[2] - floor_z < 0.05 and hi[2] > floor_z:
        lo[2] = floor_z
    return lo, hi
