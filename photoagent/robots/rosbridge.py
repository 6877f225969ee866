"""The `rosbridge` driver: any ROS arm behind rosbridge_server, through roslibpy.

- The target: the flange pose in the base frame (`frame_id`) as a
  geometry_msgs/PoseStamped (quaternion x, y, z, w) on `topic`; the robot side moves
  and answers a std_msgs/String on `result_topic`: "succeeded", or why not.
- Validation: MoveIt's GetPositionIK service (`ik_service`, collision-aware).
- The current pose: the flange's PoseStamped on `pose_topic`.
- Stop: std_msgs/Empty on `stop_topic`.
"""

from __future__ import annotations

import queue
import threading
from typing import Any

import numpy as np

from photoagent import handeye
from photoagent.geometry import (
    matrix_to_quat_wxyz,
    quat_wxyz_to_matrix,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    se3,
)
from photoagent.robots import register
from photoagent.robots.base import Robot, RobotError, Validation, require

SUCCEEDED = "succeeded"
_MOVEIT_SUCCESS = 1  # moveit_msgs/MoveItErrorCodes.SUCCESS


def pose_stamped(T_base_flange: np.ndarray, frame_id: str) -> dict[str, Any]:
    x, y, z, w = quat_wxyz_to_xyzw(matrix_to_quat_wxyz(T_base_flange[:3, :3])).tolist()
    px, py, pz = (float(v) for v in T_base_flange[:3, 3])
    return {"header": {"frame_id": frame_id, "stamp": {"secs": 0, "nsecs": 0}},
            "pose": {"position": {"x": px, "y": py, "z": pz},
                     "orientation": {"x": x, "y": y, "z": z, "w": w}}}


def pose_matrix(pose: dict[str, Any]) -> np.ndarray:
    """A geometry_msgs/Pose as [4, 4]."""
    p, q = pose["position"], pose["orientation"]
    wxyz = quat_xyzw_to_wxyz(np.array([q["x"], q["y"], q["z"], q["w"]], dtype=float))
    return se3(quat_wxyz_to_matrix(wxyz), [p["x"], p["y"], p["z"]])


@register
class RosbridgeRobot(Robot):
    name = "rosbridge"
    hardware = True
    ros = None

    def connect(self) -> None:
        roslibpy = require("roslibpy", "roslibpy", self.name)
        c = self.conf
        try:
            self.ros = roslibpy.Ros(host=c["host"], port=c["port"])
            self.ros.run(timeout=c["connect_timeout_s"])
        except Exception as e:  # roslibpy raises its own timeout and twisted errors
            raise RobotError(f"rosbridge: cannot connect to ws://{c['host']}:{c['port']} "
                             f"(arm.rosbridge.host/port): {e}") from e
        self._lib = roslibpy
        self._results: queue.Queue[str] = queue.Queue()
        self._flange: np.ndarray | None = None
        # Poses stream in; after a motion only one that came after its result is current.
        self._poses = threading.Condition()
        self._pose_count, self._fresh_after = 0, 0
        self.target = roslibpy.Topic(self.ros, c["topic"], "geometry_msgs/PoseStamped")
        self.stopper = roslibpy.Topic(self.ros, c["stop_topic"], "std_msgs/Empty")
        self.result = roslibpy.Topic(self.ros, c["result_topic"], "std_msgs/String")
        self.result.subscribe(self._on_result)
        self.state = roslibpy.Topic(self.ros, c["pose_topic"], "geometry_msgs/PoseStamped")
        self.state.subscribe(self._on_pose)

    def _on_result(self, message: dict[str, Any]) -> None:
        with self._poses:
            self._fresh_after = self._pose_count
        self._results.put(str(message.get("data", "")))

    def _on_pose(self, message: dict[str, Any]) -> None:
        with self._poses:
            self._flange = pose_matrix(message["pose"])
            self._pose_count += 1
            self._poses.notify_all()

    def disconnect(self) -> None:
        if self.ros is not None:
            for topic in (self.result, self.state):
                topic.unsubscribe()
            self.ros.close()
        self.ros = None

    def joints(self) -> None:
        return None  # the arm's joint names are the ROS side's; MoveIt's IK returns them

    def camera_pose(self) -> np.ndarray:
        with self._poses:
            fresh = self._poses.wait_for(lambda: self._pose_count > self._fresh_after,
                                         self.conf["timeout_s"])
        if not fresh:
            raise RobotError(f"rosbridge: no pose on {self.conf['pose_topic']} within "
                             f"{self.conf['timeout_s']} s")
        return handeye.camera_pose(self._flange, self.T_flange_cam, self.T_world_base)

    def _target(self, T_world_cam: np.ndarray) -> dict[str, Any]:
        return pose_stamped(handeye.flange_target(T_world_cam, self.T_flange_cam,
                                                  self.T_world_base), self.conf["frame_id"])

    def validate(self, T_world_cam: np.ndarray) -> Validation:
        c = self.conf
        request = {"ik_request": {"group_name": c["group"], "ik_link_name": c["ik_link"],
                                  "pose_stamped": self._target(T_world_cam),
                                  "avoid_collisions": True,
                                  "timeout": {"secs": 1, "nsecs": 0}}}
        answer: dict[str, Any] = {}
        done = threading.Event()

        def reply(response: dict[str, Any]) -> None:
            answer.update(response)
            done.set()

        def failed(error: Any) -> None:
            answer["error"] = str(error)
            done.set()

        service = self._lib.Service(self.ros, c["ik_service"], "moveit_msgs/GetPositionIK")
        service.call(self._lib.ServiceRequest(request), reply, failed)
        if not done.wait(c["timeout_s"]):
            return Validation(False, f"no answer from {c['ik_service']} in {c['timeout_s']} s")
        if "error" in answer:
            return Validation(False, f"{c['ik_service']} failed: {answer['error']}")
        code = answer.get("error_code", {}).get("val")
        if code != _MOVEIT_SUCCESS:
            return Validation(False, f"no collision-free IK solution ({c['ik_service']} "
                              f"error code {code})")
        joints = answer["solution"]["joint_state"]
        return Validation(True, f"MoveIt IK with collisions ({c['ik_service']})",
                          np.array(joints["position"], dtype=float),
                          {"joint_names": list(joints["name"])})

    def move_to(self, T_world_cam: np.ndarray) -> None:
        while not self._results.empty():  # an answer to an earlier motion is not ours
            self._results.get_nowait()
        self.target.publish(self._lib.Message(self._target(T_world_cam)))
        try:
            result = self._results.get(timeout=self.conf["timeout_s"])
        except queue.Empty:
            self.stop()
            raise RobotError(f"rosbridge: no result on {self.conf['result_topic']} within "
                             f"{self.conf['timeout_s']} s; sent a stop") from None
        if result != SUCCEEDED:
            raise RobotError(f"rosbridge: the robot side answered {result!r}")

    def stop(self) -> None:
        if self.ros is not None:
            self.stopper.publish(self._lib.Message({}))
