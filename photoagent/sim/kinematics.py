"""Forward kinematics of a serial chain read from its URDF, in numpy: the chain pybullet
loads, computed for many configurations at once. IK's numerical Jacobian asks for the
pose of a configuration and of its seven nudged copies at every step, which through
pybullet costs 8 x 8 calls (set seven joints, read the link); here it is one batch.
tests/test_sim_robot.py checks it against pybullet's own forward kinematics. Also the
pose error IK drives to zero, and the points that fill each link's hull (for clearances).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True)
class Chain:
    """The joints from a root link to a tip link: each its fixed origin in the parent
    link [4, 4] and, for a revolute joint, its unit axis [3] (None: fixed)."""

    origins: tuple[np.ndarray, ...]
    axes: tuple[np.ndarray | None, ...]

    @classmethod
    def from_urdf(cls, path: Path, root: str, tip: str) -> Chain:
        joints = {j.find("child").get("link"): j for j in ET.parse(path).getroot().iter("joint")}
        chain = []
        link = tip
        while link != root:
            if link not in joints:
                raise ValueError(f"{path}: no joint leads to link {link!r} from {root!r}")
            chain.append(joints[link])
            link = chain[-1].find("parent").get("link")
        origins, axes = [], []
        for joint in reversed(chain):
            origin = joint.find("origin")
            T = np.eye(4)
            if origin is not None:
                T[:3, :3] = _rpy_matrix(*map(float, origin.get("rpy", "0 0 0").split()))
                T[:3, 3] = [float(v) for v in origin.get("xyz", "0 0 0").split()]
            origins.append(T)
            if joint.get("type") == "fixed":
                axes.append(None)
            elif joint.get("type") == "revolute":
                axis = np.array([float(v) for v in joint.find("axis").get("xyz").split()])
                axes.append(axis / np.linalg.norm(axis))
            else:
                raise ValueError(f"{path}: joint {joint.get('name')!r} is "
                                 f"{joint.get('type')}: only revolute and fixed chains")
        return cls(tuple(origins), tuple(axes))

    @property
    def dof(self) -> int:
        return sum(a is not None for a in self.axes)

    def tip_poses(self, T_world_root: np.ndarray, q: np.ndarray) -> np.ndarray:
        """[K, 4, 4] T_world_tip for the configurations q [K, dof] (rad)."""
        q = np.atleast_2d(q)
        T = np.broadcast_to(T_world_root, (len(q), 4, 4)).copy()
        j = 0
        for origin, axis in zip(self.origins, self.axes, strict=True):
            T = T @ origin
            if axis is not None:
                T[:, :3, :3] = T[:, :3, :3] @ _axis_rotations(axis, q[:, j])
                j += 1
        return T


def _axis_rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """[K, 3, 3] rotations by `angles` [K] about the unit `axis` [3] (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


BODY_SAMPLES = 600  # points filling each link's hull (MobilePanda.body_points)


def link_samples(pb: Any, client: int, arm: int) -> dict[int, np.ndarray]:
    """Per link with a collision hull: its vertices and `BODY_SAMPLES` random points
    between them ([P, 3], the link's COM frame, where pybullet gives them)."""
    rng = np.random.default_rng(0)
    filled = {}
    for link in range(-1, pb.getNumJoints(arm, physicsClientId=client)):
        count, vertices = pb.getMeshData(arm, link, physicsClientId=client)
        if count == 0:
            continue
        vertices = np.array(vertices)
        pairs = rng.integers(0, len(vertices), (BODY_SAMPLES, 2))
        share = rng.uniform(0, 1, (BODY_SAMPLES, 1))
        between = vertices[pairs[:, 0]] * share + vertices[pairs[:, 1]] * (1 - share)
        filled[link] = np.vstack([vertices, between])  # inside: the hull is convex
    return filled


def pose_error(T: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """[6] position error (m) and rotation error (axis-angle, rad) from T to T_target."""
    R = T_target[:3, :3] @ T[:3, :3].T
    cos = float(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))
    angle = math.acos(cos)
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-7:
        rot = 0.5 * skew
    elif math.pi - angle < 1e-4:  # near a half turn the skew part vanishes: use the diagonal
        axis = np.sqrt(np.clip((np.diag(R) + 1) / 2, 0, None))
        axis *= np.sign(np.where(skew == 0, 1, skew)) if np.any(skew) else 1
        rot = angle * axis / np.linalg.norm(axis)
    else:
        rot = angle / (2 * math.sin(angle)) * skew
    return np.concatenate([T_target[:3, 3] - T[:3, 3], rot])
