"""Motion as the robot knows it: the planning scene from the world model's points, joint
paths from RRT-Connect timed within the limits, and the sim arm that plans in its own
knowledge and moves in the true world, where a contact stops it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from photoagent import handeye
from photoagent.artifacts import CaptureArtifact
from photoagent.config import load_config
from photoagent.geometry import Intrinsics, look_at
from photoagent.robots import open_robot
from photoagent.robots.base import PathBlocked
from photoagent.robots.joint_motion import BASE_NAMES, JOINT_NAMES
from photoagent.robots.occlusion import DepthView, LidarScan
from photoagent.robots.planning_scene import PlanningScene, PlanningWorld
from photoagent.robots.safety import Limits, SceneClearance, check_motion, execute
from photoagent.robots.sim import Collided, SimRobot
from photoagent.robots.trajectory import NoPath, plan_path, time_parametrise
from photoagent.rundir import load_artifact
from photoagent.views import sim_arm_start
from photoagent.world.gaussians import read_points

CONF = load_config()["robot"]["planning_scene"]


def test_the_timed_trajectory_keeps_to_the_limits_and_passes_every_waypoint():
    path = np.array([[0.0, 0.0], [1.0, 0.2], [1.0, -0.5], [0.3, 0.0]])
    v_max, a_max = np.array([0.5, 1.0]), np.array([1.0, 3.0])
    traj = time_parametrise(("a", "b"), path, v_max, a_max, 0.001)
    dt = np.diff(traj.times)[:, None]
    velocity = np.diff(traj.positions, axis=0) / dt
    acceleration = np.diff(velocity, axis=0) / dt[1:]
    assert np.all(np.abs(velocity) <= v_max * 1.01)
    assert np.all(np.abs(acceleration) <= a_max * 1.05)
    assert np.allclose(traj.positions[traj.path_samples], path)
    assert np.all(np.abs(velocity[[0, -1]]) < 0.02 * v_max)  # starts and ends at rest
    # One coordinate at its limit sets the segment's time: not slower than it must be.
    single = time_parametrise(("a",), np.array([[0.0], [4.0]]), np.array([0.5]),
                              np.array([100.0]), 0.01)
    assert single.duration_s == pytest.approx(1.5 * 4.0 / 0.5)


def test_rrt_connect_goes_around_an_obstacle_and_refuses_a_colliding_goal():
    """The path clears a wall between its checked states too. The planner checks each
    edge every `resolution` of the space (here 0.0057), so it keeps a margin of two such
    steps, as the robot's clearance does; OMPL's generator is one per process, seeded by
    whichever test planned first, so the path must hold whatever the draw."""
    def wall(q: np.ndarray, margin: float = 0.0) -> bool:
        return abs(q[0]) < 0.2 + margin and q[1] < 0.8 + margin  # open only at the top

    def valid(q: np.ndarray) -> bool:
        return not wall(q, margin=0.012)

    lower, upper = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    path, detail = plan_path(np.array([-0.6, 0.0]), np.array([0.6, 0.0]), lower, upper,
                             valid, 2.0, 0.002, seed=3)
    assert detail["planner"] == "ompl RRTConnect" and np.allclose(path[[0, -1]],
                                                                   [[-0.6, 0], [0.6, 0]])
    dense = np.concatenate([np.linspace(a, b, 200) for a, b in zip(path[:-1], path[1:],
                                                                  strict=True)])
    assert not any(wall(q) for q in dense) and dense[:, 1].max() >= 0.8
    with pytest.raises(NoPath, match="goal"):
        plan_path(np.array([-0.6, 0.0]), np.array([0.0, 0.0]), lower, upper, valid, 0.5,
                  0.002, seed=3)


def test_the_planning_scene_keeps_seen_obstacles_drops_strays_and_blocks_floor_under_them():
    rng = np.random.default_rng(0)
    top = np.column_stack([rng.uniform(-0.5, 0.5, 4000), rng.uniform(-0.3, 0.3, 4000),
                           np.full(4000, 0.5)])  # a low table top seen from above
    xs = np.arange(-2, 2, 0.01)
    floor = np.column_stack([np.repeat(xs, len(xs)), np.tile(xs, len(xs)),
                             np.zeros(len(xs) ** 2)])  # seen all around
    stray = np.array([[1.5, 1.5, 1.0]])
    conf = {**CONF, "continuation_m": 0.0}  # the points alone, no guess past them
    scene = PlanningScene.from_points(np.vstack([top, floor, stray]), conf, "test")
    centres = scene.centres()
    assert np.all(np.abs(centres[:, 2] - 0.5) < 0.03)  # the top; the floor and stray gone
    square = np.array([[0.2, 0.2], [-0.2, 0.2], [-0.2, -0.2], [0.2, -0.2]])
    assert not scene.base_cells_free(square, set())  # under the table: never seen
    assert scene.base_cells_free(square + [1.2, 0.0], set())
    assert not scene.base_cells_free(square + [0.6, 0.0], set())  # its edge under the top
    assert scene.base_cells_free(square, scene.cells_under(square, scene.inflation))  # stood
    # 2 cm off the top's edge: clear, but not by the inflation its odometry drift needs.
    assert not scene.base_cells_free(square + [0.73, 0.0], set())
    assert replace(scene, inflation=0.0).base_cells_free(square + [0.73, 0.0], set())
    high = PlanningScene.from_points(top + [0, 0, 0.5], conf, "a table top at 1 m")
    assert high.base_cells_free(square, set())  # the base fits under it
    assert not high.with_hits(np.array([[0.1, 0.1]])).base_cells_free(square, set())  # a leg


def _table_view(eye: np.ndarray, K: Intrinsics) -> DepthView:
    """The depth a camera at `eye` looking at the origin measures of a table top (z =
    0.5, |x| < 0.5, |y| < 0.3, 4 cm thick, no legs) over the floor."""
    T = look_at(eye, np.array([0.0, 0.0, 0.3]))
    v, u = np.mgrid[0:K.height, 0:K.width]
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, float)], -1)
    world = rays @ T[:3, :3].T  # per unit of camera depth
    hits = []
    for z in (0.5, 0.46, 0.0):  # the top, its underside, the floor
        with np.errstate(divide="ignore"):
            t = (z - eye[2]) / world[..., 2]
        x, y = eye[0] + t * world[..., 0], eye[1] + t * world[..., 1]
        on_table = (np.abs(x) < 0.5) & (np.abs(y) < 0.3)
        hits.append(np.where((t > 0) & (on_table if z > 0 else True), t, np.inf))
    depth = np.min(hits, axis=0)
    return DepthView(np.where(np.isfinite(depth), depth, 0.0), T, K)


def test_what_the_capture_left_unseen_is_solid_until_a_ray_crossed_it_or_the_robot_stood_there(
        tmp_path):
    cache = tmp_path / ".cache"
    K = Intrinsics.from_fov(160, 120, 60.0)
    above = _table_view(np.array([1.0, 0.0, 1.3]), K)
    low = _table_view(np.array([1.4, 0.0, 0.3]), K)  # sees under the top, from the side
    top = np.column_stack([np.random.default_rng(0).uniform(-0.5, 0.5, (3000, 2)) * [1, 0.6],
                           np.full(3000, 0.5)])
    conf = {**CONF, "ray_stride_px": 1, "occluded_depth_m": 0.5}

    def solid_at(scene: PlanningScene, point: list[float]) -> bool:
        return bool((scene.solid() == np.floor(np.array(point) / scene.size)).all(1).any())

    one = PlanningScene.from_points(top, conf, "test", [above])
    assert solid_at(one, [0.0, 0.0, 0.2]) and solid_at(one, [-0.3, 0.1, 0.2])  # under it
    assert not solid_at(one, [0.0, 0.0, 0.7]) and not solid_at(one, [0.8, 0.0, 0.3])
    assert not solid_at(one, [0.0, 0.0, 0.005])  # nothing hides in the floor
    seen_only = PlanningScene.from_points(top, {**conf, "occluded_depth_m": 0.0}, "", [above])
    assert not solid_at(seen_only, [0.0, 0.0, 0.2])
    both = PlanningScene.from_points(top, conf, "test", [above, low])
    assert not solid_at(both, [0.0, 0.0, 0.2])  # the low view saw through under the top
    # kept in a cache folder, read back by the next stage: the same scene, not a stale one
    for _ in range(2):
        kept = PlanningScene.from_points(top, conf, "test", [above, low], cache=cache)
        assert np.array_equal(kept.unseen, both.unseen) and kept.columns.top_k == both.columns.top_k
        assert np.array_equal(kept.columns.seen, both.columns.seen)
    assert np.array_equal(PlanningScene.from_points(top, conf, "test", [above], cache=cache)
                          .unseen, one.unseen)  # another input: computed, not the kept one
    assert solid_at(both, [0.0, 0.0, 0.48])  # the top's thickness: hidden from both
    # The top seen goes on sideways into what no view saw, not into what one saw free.
    narrow = _table_view(np.array([1.0, 0.0, 1.3]), Intrinsics.from_fov(160, 120, 20.0))
    part = PlanningScene.from_points(top[np.abs(top[:, 1]) < 0.05], conf, "", [narrow])
    assert solid_at(part, [0.0, 0.15, 0.5]) and not solid_at(part, [0.0, 0.35, 0.5])
    assert not solid_at(part, [0.0, 0.0, 0.6])
    # The lidar (at the origin) met something 20 cm up: how tall and how deep it is, no
    # camera saw; under the table top, a camera saw the top of it.
    scan = LidarScan(np.zeros(2), np.array([[1.5, 1.0], [0.4, 0.25]]))
    leg = PlanningScene.from_points(top, conf, "", [narrow], [scan])
    assert solid_at(leg, [1.5, 1.0, 0.2]) and solid_at(leg, [1.5, 1.0, 1.9])
    assert not solid_at(leg, [1.5, 1.0, 2.1]) and not solid_at(leg, [1.5, 1.0, 0.01])
    ray = np.array([1.5, 1.0]) / np.linalg.norm([1.5, 1.0])
    assert solid_at(leg, [*([1.5, 1.0] + 0.3 * ray), 1.0])  # behind what it met
    assert not solid_at(leg, [*([1.5, 1.0] + 0.7 * ray), 1.0])
    # Under the table top: a camera saw the top of what the lidar met there, and its
    # rays passed above it. Where no ray passed above the highest seen voxel (the view
    # ended below, as a shelf runs out of the frame), the column goes on up.
    capped = PlanningScene.from_points(top, conf, "", [above], [scan])
    assert solid_at(capped, [0.4, 0.25, 0.4]) and not solid_at(capped, [0.4, 0.25, 1.0])
    assert solid_at(leg, [0.4, 0.25, 0.3]) and solid_at(leg, [0.4, 0.25, 1.0])
    assert not leg.base_cells_free(np.array([[1.6, 1.1], [1.4, 1.1], [1.4, 0.9], [1.6, 0.9]]),
                                   set())
    # A scan while driving adds the columns on the cells it met first within 2 m, by the
    # same rule, after the scene's own, except where the robot's body is.
    later = LidarScan(np.array([0.0, 1.0]), np.array([[0.4, 1.6], [1.5, 1.0], [0.4, 4.0]]))
    driven = leg.with_scan(later, np.array([[0.4, 1.6, 1.0]]))
    assert (driven.unseen[:len(leg.unseen)] == leg.unseen).all()
    assert solid_at(driven, [0.4, 1.6, 0.5]) and solid_at(driven, [0.4, 1.6, 1.9])
    assert not solid_at(leg, [0.4, 1.6, 0.5])
    assert not solid_at(driven, [0.4, 1.6, 1.0])  # the robot's body is there
    assert len(driven.with_scan(later, np.zeros((1, 3))).unseen) == len(driven.unseen)
    again = LidarScan(scan.origin, scan.hits + [0.012, -0.008])  # the lidar's noise
    assert len(leg.with_scan(again, np.zeros((1, 3))).unseen) == len(leg.unseen)
    square = np.array([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]])
    assert not driven.base_cells_free(square + [0.4, 4.0], set())  # 3 m off: for the base
    assert not solid_at(driven, [0.4, 4.0, 0.5])  # ... but the arm is far from it
    # Beyond the region the cameras were modelled in, no camera saw a column's top.
    far = driven.with_scan(LidarScan(np.array([3.0, 3.5]), np.array([[4.0, 4.0]])),
                           np.zeros((1, 3)))
    assert solid_at(far, [4.0, 4.0, 1.9]) and not solid_at(far, [4.0, 4.0, 2.1])
    # Where the robot's body was, nothing was.
    cleared = one.clear_of(np.array([[0.0, 0.0, 0.2]]))
    assert not solid_at(cleared, [0.0, 0.0, 0.2]) and not solid_at(cleared, [0.03, 0, 0.2])
    assert solid_at(cleared, [-0.3, 0.1, 0.2])
    world = PlanningWorld()
    world.load(both)
    assert [len(o.bodies) for o in world.objects] == [1, 1]
    assert world.arm_only_bodies == world.objects[1].bodies  # the unseen: the arm's only
    added = world.add_unseen(both.with_scan(later, np.zeros((1, 3))))
    assert added and world.arm_only_bodies == world.objects[1].bodies + added
    world.close()


@pytest.fixture()
def teddy_arm(scenes):
    run = scenes["teddy_lab"]
    config = load_config()
    return run, config, sim_arm_start(load_artifact(run, CaptureArtifact), run)


def test_the_sim_arm_plans_in_its_knowledge_and_reports_its_belief(teddy_arm):
    run, config, start = teddy_arm
    capture = load_artifact(run, CaptureArtifact)
    target = np.array(capture.frames[0].T_world_cam)  # a view it took
    with open_robot("sim", config, start, run / "reconstruct/points.ply") as robot:
        assert robot.validate(target).ok
        trajectory = robot.plan(target, lambda T: True)
        assert trajectory.names[-1] == "panda_joint7" and trajectory.duration_s > 0.2
        assert np.allclose(trajectory.camera_poses[-1], target, atol=2e-3)
        robot.follow(trajectory)
        believed, really = robot.camera_pose(), robot.true_camera_pose()
        assert np.linalg.norm(believed[:3, 3] - target[:3, 3]) < 2e-3
        assert 3e-4 < np.linalg.norm(really[:3, 3] - believed[:3, 3]) < 0.02
        # Into the world model's points: refused by the planning scene.
        inside = look_at(np.array([0.0, 0.0, 0.85]), np.array([0.0, 0.0, 0.0]))
        assert not robot.validate(inside).ok


def test_the_sim_arm_takes_a_pose_as_the_solution_it_is_given(teddy_arm):
    run, config, start = teddy_arm
    target = np.array(load_artifact(run, CaptureArtifact).frames[0].T_world_cam)
    with open_robot("sim", config, start, run / "reconstruct/points.ply") as robot:
        mine = robot.validate(target).detail  # from where it stands
        # Another stage's arm took it from a base 4 cm aside (no base it would try itself).
        given = {**mine, "base": [mine["base"][0] + 0.04, *mine["base"][1:]]}
    with open_robot("sim", config, start, run / "reconstruct/points.ply") as robot:
        robot.seed_ik(target, given)
        taken = robot.validate(target)
    assert taken.ok and np.allclose(taken.detail["base"], given["base"], atol=1e-9)


def test_a_contact_in_the_true_world_stops_the_motion(teddy_arm):
    run, config, start = teddy_arm
    nothing = PlanningScene.from_points(np.array([[9.0, 9.0, 9.0]] * 3), CONF, "far away")
    T_flange_cam = handeye.transform_from_config(config["robot"]["camera_mount"])
    # The camera into the table's top, which the planning scene does not hold.
    into_table = look_at(np.array([0.5, 0.0, 0.68]), np.array([0.3, 0.0, 0.0]))
    with SimRobot(config, T_flange_cam, np.eye(4), start, nothing) as robot:
        assert robot.validate(into_table).ok
        with pytest.raises(Collided, match="touched the support"):
            robot.follow(robot.plan(into_table, lambda T: True))


def _drive_past_the_table(robot: SimRobot) -> np.ndarray:
    """A trajectory straight past teddy_lab's table corner, the arm as the capture left
    it (over the table)."""
    here = np.concatenate([robot.base(), robot.joints()])
    there = here.copy()
    there[:3] = [0.40, -0.74, here[2] + np.radians(30)]
    return time_parametrise(BASE_NAMES + JOINT_NAMES, np.stack([here, there]),
                            np.full(10, 0.25), np.full(10, 0.5), 0.01)


def test_the_base_lidar_stops_a_drive_toward_what_the_robot_did_not_know(teddy_arm):
    run, config, start = teddy_arm
    # A planning scene of nothing: not even the lidar's scans at the capture. Its columns
    # above what the lidar meets stay below the arm: here the base's map is on trial.
    low = {**CONF, "lidar_column_m": 0.3}
    nothing = PlanningScene.from_points(np.array([[9.0, 9.0, 9.0]] * 3), low, "far away")
    T_flange_cam = handeye.transform_from_config(config["robot"]["camera_mount"])
    with SimRobot(config, T_flange_cam, np.eye(4), start, nothing) as robot:
        with pytest.raises(PathBlocked, match="lidar saw the path blocked"):
            robot.follow(_drive_past_the_table(robot))  # into the leg no view saw
        assert robot._body.contact(robot.joints()) is None  # stopped clear


def test_what_the_lidar_meets_while_driving_is_solid_for_the_arm_above_it(teddy_arm):
    run, config, start = teddy_arm
    # Nothing known, and no camera saw how tall the table's legs are: above each, the
    # arm keeps out up to lidar_column_m, and the arm over the table passes there.
    nothing = PlanningScene.from_points(np.array([[9.0, 9.0, 9.0]] * 3), CONF, "far away")
    T_flange_cam = handeye.transform_from_config(config["robot"]["camera_mount"])
    with SimRobot(config, T_flange_cam, np.eye(4), start, nothing) as robot:
        bodies = len(robot.arm.world.arm_only_bodies)
        with pytest.raises(PathBlocked, match="under the arm's path"):
            robot.follow(_drive_past_the_table(robot))
        assert len(robot.arm.world.arm_only_bodies) > bodies  # the columns, for the arm
        assert robot._body.contact(robot.joints()) is None
        assert robot.arm.collision(robot.joints()) is None  # where it stands is clear


class _Recorder(SimRobot):
    """A sim arm whose first motion is stopped short by its lidar."""

    def follow(self, trajectory):
        self.followed = getattr(self, "followed", 0) + 1
        if self.followed == 1:
            raise PathBlocked("stopped short")


def test_a_motion_stopped_short_is_planned_again_from_where_it_stopped(teddy_arm):
    run, config, start = teddy_arm
    capture = load_artifact(run, CaptureArtifact)
    target = np.array(capture.frames[0].T_world_cam)
    limits = Limits.from_config(config["execute"]["safety"])
    points = read_points(run / "reconstruct/points.ply")
    scene = PlanningScene.from_points(points, CONF, "points.ply")
    T_flange_cam = handeye.transform_from_config(config["robot"]["camera_mount"])
    with _Recorder(config, T_flange_cam, np.eye(4), start, scene) as robot:
        clearance = SceneClearance(points, T_flange_cam, "points.ply")
        plans = []

        def replan():
            plans.append(check_motion(robot, target, limits, clearance))
            return plans[-1]

        made = execute(robot, replan(), replan)
        assert len(made) == 2 and robot.followed == 2 and len(plans) == 2
        robot.followed = 0
        with pytest.raises(PathBlocked):
            execute(robot, replan(), None)  # nothing to plan with: the stop is reported
