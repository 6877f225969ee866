"""The robot interface without hardware: the hand-eye helper, the safety checks with a
recording arm, and the real drivers with their transport replaced at the lowest layer
(the RTDE and xArm SDK calls, rosbridge's websocket protocol), checking the units and
frames each one receives."""

from __future__ import annotations

import math
import sys
import types

import cv2
import numpy as np
import pytest

from photoagent import handeye
from photoagent.config import load_config
from photoagent.geometry import camera_center, look_at
from photoagent.robots.base import Robot, Validation
from photoagent.robots.rosbridge import RosbridgeRobot
from photoagent.robots.safety import (
    Limits,
    Refused,
    SceneClearance,
    check_motion,
    execute,
    waypoints,
)
from photoagent.robots.ur import URRobot
from photoagent.robots.xarm import XArmRobot

CONFIG = load_config()
MOUNT = handeye.transform_from_config({"xyz": [0.02, -0.01, 0.12], "rpy_deg": [0, 0, 90]})
BASE = handeye.transform_from_config({"xyz": [0.5, -0.2, 0.7], "rpy_deg": [0, 0, 30]})
TARGET = look_at(np.array([0.6, 0.3, 1.1]), np.array([0.0, 0.0, 0.8]))


def expected_flange(T_world_cam: np.ndarray = TARGET) -> np.ndarray:
    """Written out independently of handeye.flange_target: base <- world <- cam <- flange."""
    T_cam_flange = np.linalg.inv(MOUNT)
    T_base_world = np.linalg.inv(BASE)
    return T_base_world @ T_world_cam @ T_cam_flange


def test_hand_eye_turns_a_camera_pose_into_a_flange_target_and_back():
    T = handeye.flange_target(TARGET, MOUNT, BASE)
    assert np.allclose(T, expected_flange())
    assert np.allclose(handeye.camera_pose(T, MOUNT, BASE), TARGET)
    # the camera sits 12 cm along the flange's z: the flange is 12 cm behind the camera
    flange_world = BASE @ T
    assert np.linalg.norm(flange_world[:3, 3] - TARGET[:3, 3]) == pytest.approx(
        np.linalg.norm([0.02, -0.01, 0.12]))


# ------------------------------------------------------------------------------ safety

class RecordingArm(Robot):
    """An arm that accepts every pose inside a reach sphere and records its motions."""

    name = "recording"
    hardware = True

    def __init__(self, start: np.ndarray, reach_m: float = 5.0) -> None:
        super().__init__({}, MOUNT, np.eye(4))
        self.pose, self.reach_m, self.moves, self.stops = start, reach_m, [], 0
        self.interrupt_at: int | None = None

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def joints(self) -> None:
        return None

    def camera_pose(self) -> np.ndarray:
        return self.pose

    def validate(self, T: np.ndarray) -> Validation:
        ok = np.linalg.norm(T[:3, 3]) <= self.reach_m
        return Validation(ok, "in reach" if ok else "out of reach")

    def move_to(self, T: np.ndarray) -> None:
        if self.interrupt_at == len(self.moves):
            raise KeyboardInterrupt
        self.moves.append(T)
        self.pose = T

    def stop(self) -> None:
        self.stops += 1


LIMITS = Limits(np.array([-2.0, -2.0, 0.05]), np.array([2.0, 2.0, 2.0]), 0.03, 0.25, 30.0)
START = look_at(np.array([1.0, -0.4, 1.2]), np.array([0.0, 0.0, 0.8]))
OPEN_SPACE = SceneClearance(np.array([[50.0, 50.0, 50.0]]), MOUNT, "one point far away")


def test_a_motion_is_split_into_steps_within_the_limits_and_ends_at_the_target():
    path = waypoints(START, TARGET, 0.25, 30.0)
    poses = [START, *path]
    steps = [np.linalg.norm(b[:3, 3] - a[:3, 3]) for a, b in zip(poses, poses[1:], strict=False)]
    assert len(path) == math.ceil(np.linalg.norm(TARGET[:3, 3] - START[:3, 3]) / 0.25)
    assert max(steps) <= 0.25 + 1e-9 and np.array_equal(path[-1], TARGET)
    arm = RecordingArm(START)
    execute(arm, check_motion(arm, TARGET, LIMITS, OPEN_SPACE))
    assert len(arm.moves) == len(path) and np.array_equal(arm.pose, TARGET)


@pytest.mark.parametrize("target, words", [
    (look_at(np.array([0.6, 0.3, 2.4]), np.array([0.0, 0.0, 0.8])), "outside the workspace"),
    (look_at(np.array([0.6, 0.3, 1.1]), np.array([0.0, 0.0, 0.8])), "from the scene's points"),
    (look_at(np.array([1.9, 1.2, 1.1]), np.array([0.0, 0.0, 0.8])), "out of reach"),
])
def test_refused_motions_say_why_and_nothing_moves(target, words):
    arm = RecordingArm(START, reach_m=2.3)
    # a scene point 2 cm in front of the target camera
    scene = SceneClearance(np.array([camera_center(TARGET) + 0.02 * TARGET[:3, 2]]), MOUNT, "test")
    with pytest.raises(Refused, match=words) as refused:
        check_motion(arm, target, LIMITS, scene)
    # The target is checked first: no path to it is tried, and the refusal names it.
    assert "the target" in str(refused.value) and "waypoint" not in str(refused.value)
    assert refused.value.check in ("workspace", "clearance", "reach")
    assert arm.moves == []


def test_a_blocked_straight_path_goes_up_and_over():
    middle = (camera_center(START) + camera_center(TARGET)) / 2
    scene = SceneClearance(np.array([middle]), MOUNT, "test")  # something between the two poses
    arm = RecordingArm(START)
    limits = Limits(LIMITS.workspace_min, LIMITS.workspace_max, 0.03, 0.25, 30.0, (0.3,))
    motion = check_motion(arm, TARGET, limits, scene)
    heights = [T[2, 3] for T in motion.waypoints]
    assert max(heights) == pytest.approx(max(START[2, 3], TARGET[2, 3]) + 0.3)
    assert np.array_equal(motion.waypoints[-1], TARGET)
    assert all(c["clearance_m"] >= 0.03 for c in motion.checks)
    with pytest.raises(Refused, match="straight: .*scene's points"):
        check_motion(arm, TARGET, LIMITS, scene)  # no lifts configured


def test_ctrl_c_during_a_motion_stops_the_arm():
    arm = RecordingArm(START)
    motion = check_motion(arm, TARGET, LIMITS, OPEN_SPACE)
    arm.interrupt_at = 1
    with pytest.raises(KeyboardInterrupt):
        execute(arm, motion)
    assert arm.stops == 1 and len(arm.moves) == 1


# ----------------------------------------------------------------------------- drivers

def rotation_from_rotvec(v) -> np.ndarray:
    return cv2.Rodrigues(np.array(v, dtype=float))[0]


def fake_rtde(monkeypatch, start_flange: np.ndarray, reachable: bool = True) -> dict:
    """rtde_control / rtde_receive replaced by recorders of every call; the TCP pose the
    receive side reports follows the moveL commands."""
    calls: dict = {"control": [], "receive": [],
                   "tcp": [*start_flange[:3, 3], *cv2.Rodrigues(start_flange[:3, :3])[0].ravel()]}

    class Control:
        def __init__(self, host):
            calls["host"] = host

        def __getattr__(self, name):
            def call(*args):
                calls["control"].append((name, args))
                if name in ("isPoseWithinSafetyLimits", "getInverseKinematicsHasSolution"):
                    return reachable
                if name == "getInverseKinematics":
                    return [0.1] * 6
                if name == "moveL":
                    calls["tcp"] = list(args[0])
                return True
            return call

    class Receive:
        def __init__(self, host):
            pass

        def getActualTCPPose(self):
            return list(calls["tcp"])

        def getActualQ(self):
            return [0.0] * 6

        def disconnect(self):
            calls["receive"].append(("disconnect", ()))

    monkeypatch.setitem(sys.modules, "rtde_control",
                        types.SimpleNamespace(RTDEControlInterface=Control))
    monkeypatch.setitem(sys.modules, "rtde_receive",
                        types.SimpleNamespace(RTDEReceiveInterface=Receive))
    return calls


def test_ur_sends_flange_poses_in_metres_and_rotation_vectors(monkeypatch):
    calls = fake_rtde(monkeypatch, expected_flange(START))
    with URRobot(CONFIG["arm"]["ur"], MOUNT, BASE) as arm:
        assert np.allclose(arm.camera_pose(), START)
        motion = check_motion(arm, TARGET, LIMITS, OPEN_SPACE)
        execute(arm, motion)
    assert calls["host"] == CONFIG["arm"]["ur"]["host"]
    assert calls["control"][0] == ("setTcp", ([0.0] * 6,))  # TCP = flange
    moves = [args for name, args in calls["control"] if name == "moveL"]
    assert len(moves) == len(motion.waypoints)
    pose, speed, acceleration = moves[-1]
    assert np.allclose(pose[:3], expected_flange()[:3, 3])  # metres, base frame
    assert np.allclose(rotation_from_rotvec(pose[3:]), expected_flange()[:3, :3])
    assert (speed, acceleration) == (CONFIG["arm"]["ur"]["speed"],
                                     CONFIG["arm"]["ur"]["acceleration"])


def test_ur_refuses_what_its_controller_cannot_reach(monkeypatch):
    calls = fake_rtde(monkeypatch, expected_flange(START), reachable=False)
    with URRobot(CONFIG["arm"]["ur"], MOUNT, BASE) as arm:
        with pytest.raises(Refused, match="safety limits"):
            check_motion(arm, TARGET, LIMITS, OPEN_SPACE)
    assert not [c for c in calls["control"] if c[0] == "moveL"]


def test_xarm_sends_millimetres_and_degrees(monkeypatch):
    calls = []
    start = expected_flange(START)

    class XArmAPI:
        def __init__(self, host, is_radian=False):
            calls.append(("connect", host, is_radian))

        def __getattr__(self, name):
            def call(*args, **kwargs):
                calls.append((name, args, kwargs))
                if name == "get_position":
                    rpy = _rpy_deg(start[:3, :3])
                    return 0, [*(1000 * start[:3, 3]), *rpy]
                if name == "is_tcp_limit":
                    return 0, False
                if name in ("get_inverse_kinematics", "get_servo_angle"):
                    return 0, [0.0] * 6
                return 0
            return call

    wrapper = types.SimpleNamespace(XArmAPI=XArmAPI)
    monkeypatch.setitem(sys.modules, "xarm", types.SimpleNamespace(wrapper=wrapper))
    monkeypatch.setitem(sys.modules, "xarm.wrapper", wrapper)
    with XArmRobot(CONFIG["arm"]["xarm"], MOUNT, BASE) as arm:
        assert np.allclose(arm.camera_pose(), START, atol=1e-9)
        execute(arm, check_motion(arm, TARGET, LIMITS, OPEN_SPACE))
    name, args, kwargs = [c for c in calls if c[0] == "set_position"][-1]
    x, y, z, roll, pitch, yaw = args
    assert np.allclose([x, y, z], 1000 * expected_flange()[:3, 3])  # millimetres
    assert np.allclose(_matrix_from_rpy_deg(roll, pitch, yaw), expected_flange()[:3, :3])
    assert kwargs["is_radian"] is False and kwargs["wait"] is True
    assert kwargs["speed"] == CONFIG["arm"]["xarm"]["speed_mm_s"]
    assert ("set_tcp_offset", ([0.0] * 6,), {}) in calls


def _matrix_from_rpy_deg(roll, pitch, yaw) -> np.ndarray:
    """The xArm convention, written out: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = np.radians([roll, pitch, yaw])
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _rpy_deg(R: np.ndarray) -> list[float]:
    pitch = math.asin(-R[2, 0])
    return [math.degrees(math.atan2(R[2, 1], R[2, 2])), math.degrees(pitch),
            math.degrees(math.atan2(R[1, 0], R[0, 0]))]


class WireFactory:
    """roslibpy's websocket transport replaced: what would go on the wire is recorded,
    and a robot side answers: MoveIt IK succeeds, a published target is reached."""

    instances: list[WireFactory] = []

    def __init__(self, url, headers=None):
        self.url, self.sent, self.listeners = url, [], {}
        self.is_connected = True
        self.manager = types.SimpleNamespace(run=lambda: None)
        self.flange = expected_flange(START)
        WireFactory.instances.append(self)

    @staticmethod
    def create_url(host, port, is_secure):
        return f"ws://{host}:{port}"

    def connect(self):
        pass

    def on(self, name, callback):
        self.listeners.setdefault(name, []).append(callback)

    def off(self, name, callback):
        self.listeners[name].remove(callback)

    def remove_all_listeners(self, name):
        self.listeners.pop(name, None)

    def emit(self, name, *args):
        for callback in list(self.listeners.get(name, [])):
            callback(*args)

    def on_ready(self, callback):
        callback(self)

    # the protocol object: what goes over the websocket
    def send_ros_message(self, message):
        m = dict(message)
        self.sent.append(m)
        conf = CONFIG["arm"]["rosbridge"]
        if m["op"] == "subscribe" and m["topic"] == conf["pose_topic"]:
            self.emit(m["topic"], self._pose_message())
        if m["op"] == "publish" and m["topic"] == conf["topic"]:
            from photoagent.robots.rosbridge import pose_matrix

            self.flange = pose_matrix(m["msg"]["pose"])
            self.emit(conf["pose_topic"], self._pose_message())  # on the way, then there
            self.emit(conf["result_topic"], {"data": "succeeded"})
            self.emit(conf["pose_topic"], self._pose_message())

    def send_ros_service_request(self, message, callback, errback):
        self.sent.append(dict(message))
        callback({"error_code": {"val": 1},
                  "solution": {"joint_state": {"name": ["j1", "j2"], "position": [0.1, 0.2]}}})

    def send_close(self):
        self.is_connected = False

    def _pose_message(self):
        from photoagent.robots.rosbridge import pose_stamped

        return pose_stamped(self.flange, "base_link")


def test_rosbridge_publishes_pose_stamped_with_xyzw_quaternions(monkeypatch):
    import roslibpy.ros

    monkeypatch.setattr(roslibpy.ros, "select_factory", lambda transport=None: WireFactory)
    conf = CONFIG["arm"]["rosbridge"]
    with RosbridgeRobot(conf, MOUNT, BASE) as arm:
        assert np.allclose(arm.camera_pose(), START)
        motion = check_motion(arm, TARGET, LIMITS, OPEN_SPACE)
        execute(arm, motion)
        assert np.allclose(arm.camera_pose(), TARGET)
    wire = WireFactory.instances[-1]
    assert wire.url == f"ws://{conf['host']}:{conf['port']}"
    ik = [m for m in wire.sent if m["op"] == "call_service"]
    # The target is validated first (check_target), then every waypoint, itself the last.
    assert len(ik) == 1 + len(motion.waypoints) and ik[0]["service"] == conf["ik_service"]
    assert ik[0]["args"]["ik_request"]["avoid_collisions"] is True
    published = [m for m in wire.sent if m["op"] == "publish" and m["topic"] == conf["topic"]]
    assert len(published) == len(motion.waypoints)
    pose = published[-1]["msg"]["pose"]
    q = pose["orientation"]
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    assert np.allclose(R, expected_flange()[:3, :3])  # x, y, z, w: ROS order
    assert np.allclose([pose["position"][k] for k in "xyz"], expected_flange()[:3, 3])
    assert published[-1]["msg"]["header"]["frame_id"] == conf["frame_id"]


def test_a_missing_driver_package_says_how_to_install_it(monkeypatch):
    from photoagent.robots.base import RobotError

    monkeypatch.setitem(sys.modules, "rtde_control", None)  # import fails
    with pytest.raises(RobotError, match="pip install ur-rtde"):
        URRobot(CONFIG["arm"]["ur"], MOUNT, BASE).connect()


