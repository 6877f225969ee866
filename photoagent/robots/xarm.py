"""The `xarm` driver: a UFACTORY xArm / Lite6 through xarm-python-sdk. The SDK speaks
millimetres and degrees (roll, pitch, yaw: extrinsic x, y, z) of the flange in the base
frame; the conversion happens here and only here. Every SDK call returns a code: not 0
is an error."""

from __future__ import annotations

import numpy as np

from photoagent import handeye
from photoagent.geometry import se3
from photoagent.robots import register
from photoagent.robots.base import Robot, RobotError, Validation, require


def flange_mm_deg(T_base_flange: np.ndarray) -> list[float]:
    """[x, y, z] mm and [roll, pitch, yaw] deg, the SDK's pose."""
    from scipy.spatial.transform import Rotation

    rpy = Rotation.from_matrix(T_base_flange[:3, :3]).as_euler("xyz", degrees=True)
    return [*(1000.0 * T_base_flange[:3, 3]).tolist(), *rpy.tolist()]


def mm_deg_flange(pose: list[float]) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", pose[3:6], degrees=True).as_matrix()
    return se3(R, np.array(pose[:3], dtype=float) / 1000.0)


@register
class XArmRobot(Robot):
    name = "xarm"
    hardware = True
    arm = None

    def _check(self, code: int, what: str) -> None:
        if code != 0:
            raise RobotError(f"xarm: {what} failed with code {code}")

    def connect(self) -> None:
        wrapper = require("xarm.wrapper", "xarm-python-sdk", self.name)
        try:
            self.arm = wrapper.XArmAPI(self.conf["host"], is_radian=False)
        except Exception as e:  # the SDK raises plain exceptions on a refused socket
            raise RobotError(f"xarm: cannot connect to {self.conf['host']} "
                             f"(arm.xarm.host): {e}") from e
        self._check(self.arm.clean_error(), "clean_error")
        self._check(self.arm.motion_enable(enable=True), "motion_enable")
        self._check(self.arm.set_tcp_offset([0.0] * 6), "set_tcp_offset")
        self._check(self.arm.set_mode(0), "set_mode(position)")
        self._check(self.arm.set_state(0), "set_state(ready)")

    def disconnect(self) -> None:
        if self.arm is not None:
            self.arm.disconnect()
        self.arm = None

    def joints(self) -> np.ndarray:
        code, angles = self.arm.get_servo_angle(is_radian=False)
        self._check(code, "get_servo_angle")
        return np.radians(np.array(angles, dtype=float))

    def camera_pose(self) -> np.ndarray:
        code, pose = self.arm.get_position(is_radian=False)
        self._check(code, "get_position")
        return handeye.camera_pose(mm_deg_flange(pose), self.T_flange_cam, self.T_world_base)

    def _pose(self, T_world_cam: np.ndarray) -> list[float]:
        return flange_mm_deg(handeye.flange_target(T_world_cam, self.T_flange_cam,
                                                   self.T_world_base))

    def validate(self, T_world_cam: np.ndarray) -> Validation:
        pose = self._pose(T_world_cam)
        code, limited = self.arm.is_tcp_limit(pose, is_radian=False)
        if code != 0 or limited:
            return Validation(False, "outside the controller's TCP limits",
                              detail={"pose_mm_deg": pose})
        code, angles = self.arm.get_inverse_kinematics(pose, input_is_radian=False,
                                                        return_is_radian=True)
        if code != 0:
            return Validation(False, f"no inverse kinematics solution (code {code})",
                              detail={"pose_mm_deg": pose})
        return Validation(True, "controller IK and TCP limits", np.array(angles, dtype=float),
                          {"pose_mm_deg": pose})

    def move_to(self, T_world_cam: np.ndarray) -> None:
        x, y, z, roll, pitch, yaw = self._pose(T_world_cam)
        code = self.arm.set_position(x, y, z, roll, pitch, yaw, speed=self.conf["speed_mm_s"],
                                     mvacc=self.conf["acceleration_mm_s2"], is_radian=False,
                                     wait=True, timeout=self.conf["timeout_s"])
        self._check(code, f"set_position({x:.1f}, {y:.1f}, {z:.1f} mm, "
                          f"{roll:.1f}, {pitch:.1f}, {yaw:.1f} deg)")

    def stop(self) -> None:
        if self.arm is not None:
            self.arm.emergency_stop()


