"""Forward kinematics of a serial chain read from its URDF, in numpy: the chain pybullet
loads, computed for many configurations at once. IK's numerical Jacobian asks for the
pose of a configuration and of its seven nudged copies at every step, which through
pybullet costs 8 x 8 calls (set seven joints, read the link); here it is one batch.
tests/test_sim_robot.py checks it against pybullet's own forward kinematics.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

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
