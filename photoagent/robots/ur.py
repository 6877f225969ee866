"""The `ur` driver: a Universal Robots arm through ur_rtde (RTDE control and receive).
Poses cross the boundary as UR poses [x, y, z, rx, ry, rz] of the flange in the base
frame (metres, rotation vector); the TCP is set to the flange, since the camera's
offset is ours (robot.camera_mount). moveL with the configured speed and acceleration."""

from __future__ import annotations

import numpy as np

from photoagent import handeye
from photoagent.geometry import se3
from photoagent.robots import register
from photoagent.robots.base import Robot, RobotError, Validation, require


def flange_rotvec(T_base_flange: np.ndarray) -> list[float]:
    """[x, y, z, rx, ry, rz]: metres and a rotation vector (rad), UR's pose."""
    from scipy.spatial.transform import Rotation

    return [*map(float, T_base_flange[:3, 3]),
            *map(float, Rotation.from_matrix(T_base_flange[:3, :3]).as_rotvec())]


def rotvec_flange(pose: list[float]) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return se3(Rotation.from_rotvec(pose[3:6]).as_matrix(), pose[:3])


@register
class URRobot(Robot):
    name = "ur"
    hardware = True
    control = receive = None

    def connect(self) -> None:
        rtde_control = require("rtde_control", "ur-rtde", self.name)
        rtde_receive = require("rtde_receive", "ur-rtde", self.name)
        host = self.conf["host"]
        try:
            self.control = rtde_control.RTDEControlInterface(host)
            self.receive = rtde_receive.RTDEReceiveInterface(host)
        except RuntimeError as e:
            raise RobotError(f"ur: cannot connect to {host} (arm.ur.host): {e}") from e
        self.control.setTcp([0.0] * 6)

    def disconnect(self) -> None:
        for link in (self.control, self.receive):
            if link is not None:
                link.disconnect()
        self.control = self.receive = None

    def joints(self) -> np.ndarray:
        return np.array(self.receive.getActualQ(), dtype=float)

    def camera_pose(self) -> np.ndarray:
        flange = rotvec_flange(self.receive.getActualTCPPose())
        return handeye.camera_pose(flange, self.T_flange_cam, self.T_world_base)

    def _pose(self, T_world_cam: np.ndarray) -> list[float]:
        return flange_rotvec(handeye.flange_target(T_world_cam, self.T_flange_cam,
                                                   self.T_world_base))

    def validate(self, T_world_cam: np.ndarray) -> Validation:
        pose = self._pose(T_world_cam)
        if not self.control.isPoseWithinSafetyLimits(pose):
            return Validation(False, "outside the controller's safety limits (planes, "
                              "orientation, reach)", detail={"pose": pose})
        q_near = self.receive.getActualQ()
        if not self.control.getInverseKinematicsHasSolution(pose, q_near):
            return Validation(False, "no inverse kinematics solution", detail={"pose": pose})
        q = np.array(self.control.getInverseKinematics(pose, q_near))
        return Validation(True, "controller IK and safety limits", q, {"pose": pose})

    def move_to(self, T_world_cam: np.ndarray) -> None:
        pose = self._pose(T_world_cam)
        if not self.control.moveL(pose, self.conf["speed"], self.conf["acceleration"]):
            raise RobotError(f"ur: moveL to {np.round(pose, 4).tolist()} failed")

    def stop(self) -> None:
        if self.control is not None:
            self.control.stopL(self.conf["stop_deceleration"])
