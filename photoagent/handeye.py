"""Hand-eye: where the camera sits on the flange, and the one conversion every driver
(photoagent/robots/) and the simulated arm (photoagent/sim/robot.py) make at their
boundary between a camera pose in the world and a flange pose in the arm's base frame.

    T_base_flange = inv(T_world_base) @ T_world_cam @ inv(T_flange_cam)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from photoagent.geometry import se3


def transform_from_config(conf: dict[str, Any]) -> np.ndarray:
    """A [4, 4] transform from config: `xyz` (m) and `rpy_deg` (extrinsic x, y, z)."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", conf["rpy_deg"], degrees=True).as_matrix()
    return se3(R, conf["xyz"])


def flange_target(T_world_cam: np.ndarray, T_flange_cam: np.ndarray,
                  T_world_base: np.ndarray | None = None) -> np.ndarray:
    """T_base_flange that puts the camera at T_world_cam (base = world when None)."""
    T = T_world_cam @ np.linalg.inv(T_flange_cam)
    return T if T_world_base is None else np.linalg.inv(T_world_base) @ T


def camera_pose(T_base_flange: np.ndarray, T_flange_cam: np.ndarray,
                T_world_base: np.ndarray | None = None) -> np.ndarray:
    """T_world_cam of a flange pose in the base frame: the inverse of `flange_target`."""
    T = T_base_flange @ T_flange_cam
    return T if T_world_base is None else T_world_base @ T
