"""The visual servo of Sec. III-C: turn a camera in place until an anchor point lands
on its target pixel (image-based servoing on the anchor's projection, yaw and pitch only,
roll kept at zero)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    camera_center,
    project,
    rotation_from_yaw_pitch,
    se3,
    yaw_pitch_of,
)


@dataclass(frozen=True)
class ServoResult:
    T_world_cam: np.ndarray  # [4, 4] the corrected pose; same position, zero roll
    iterations: int  # updates applied
    final_error_px: float  # |(u, v) - (u*, v*)| after the last update


def servo_to_target(
    T_world_cam: np.ndarray,
    anchor: np.ndarray,
    target_px: np.ndarray,
    intrinsics: Intrinsics,
    max_shift_fraction: float = 0.05,
    tolerance_px: float = 0.5,
    max_updates: int = 20,
) -> ServoResult:
    """Turn the camera in place (yaw about world z, pitch about its x axis, roll kept at 0)
    until the anchor projects to `target_px`: the image-based visual servo of Sec. III-C.

    The image Jacobian of the anchor's pixel with respect to (yaw, pitch) comes from the
    point-feature interaction matrix; near the optical axis it is diagonal (yaw moves u,
    pitch moves v), and keeping its small off-diagonal terms lets the loop also converge
    for steep views. The gain is limited so one update moves the anchor by at most
    `max_shift_fraction` of the image width, and an update that would not reduce the
    error is retried at half the gain, so the error never grows. A target that zero roll
    cannot reach ends with the closest placement found and its error.
    """
    target_px = np.asarray(target_px, dtype=float).reshape(2)
    position = camera_center(T_world_cam)
    yaw, pitch = yaw_pitch_of(T_world_cam[:3, :3])
    max_shift = max_shift_fraction * intrinsics.width
    damping = 1e-3 * max(intrinsics.fx, intrinsics.fy)

    def pose_and_error(yaw: float, pitch: float) -> tuple[np.ndarray, np.ndarray]:
        T = se3(rotation_from_yaw_pitch(yaw, pitch), position)
        uv, z = project(anchor, T, intrinsics)
        if z[0] <= 0:
            raise ValueError("servo_to_target: the anchor is behind the camera")
        return T, uv[0] - target_px

    T, error = pose_and_error(yaw, pitch)
    backoff = 1.0  # halved after an update that would not reduce the error
    updates = 0
    while np.linalg.norm(error) >= tolerance_px and updates < max_updates:
        J = _anchor_jacobian(T[:3, :3], error + target_px, intrinsics)
        gain = backoff * min(1.0, max_shift / float(np.linalg.norm(error)))
        step = -gain * np.linalg.solve(J.T @ J + damping**2 * np.eye(2), J.T @ error)
        for _ in range(3):  # the Jacobian is linear; hold the shift limit on the real motion
            new_yaw = yaw + step[0]
            new_pitch = float(np.clip(pitch + step[1], -math.pi / 2, math.pi / 2))
            new_T, new_error = pose_and_error(new_yaw, new_pitch)
            shift = float(np.linalg.norm(new_error - error))
            if shift <= max_shift:
                break
            step *= 0.999 * max_shift / shift
        updates += 1
        if np.linalg.norm(new_error) < np.linalg.norm(error):
            yaw, pitch, T, error = new_yaw, new_pitch, new_T, new_error
        else:
            # The target is out of reach with zero roll (a steep view asked to put the
            # anchor far off-centre), or the linearisation overshot: shorten the step.
            backoff *= 0.5
    return ServoResult(T, updates, float(np.linalg.norm(error)))


def _anchor_jacobian(R_world_cam: np.ndarray, uv_px: np.ndarray, K: Intrinsics) -> np.ndarray:
    """d(u, v)/d(yaw, pitch) [2, 2] in pixels per radian for a static point at `uv_px`."""
    x = (uv_px[0] - K.cx) / K.fx
    y = (uv_px[1] - K.cy) / K.fy
    # Camera angular velocity of a unit yaw rate (about world z) and of a unit pitch rate
    # (about the camera x axis), in the camera frame.
    omega_yaw = R_world_cam.T @ np.array([0.0, 0.0, 1.0])
    omega_pitch = np.array([1.0, 0.0, 0.0])
    # Rotational part of the point-feature interaction matrix (Chaumette & Hutchinson).
    L = np.array([[x * y, -(1 + x * x), y], [1 + y * y, -x * y, -x]])
    J_norm = np.stack([L @ omega_yaw, L @ omega_pitch], axis=1)
    return np.diag([K.fx, K.fy]) @ J_norm
