"""IK on the simulated Panda: success rate and error over random reachable camera poses.

Targets come from random collision-free joint configurations (so each is reachable),
solved from the home configuration with the base held still. The baseline is pybullet's
null-space IK alone, run in the same process on the same targets.
Goal: < 1 mm and < 0.5 deg.
"""

from __future__ import annotations

import math
import time

import numpy as np

from photoagent.config import load_config
from photoagent.geometry import matrix_to_quat_wxyz, quat_wxyz_to_xyzw
from photoagent.sim.robot import HAND_LINK, MobilePanda, pose_error
from photoagent.sim.scene import load_scene
from photoagent.sim.world import SimWorld


def random_targets(robot: MobilePanda, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    targets = []
    while len(targets) < n:
        q = rng.uniform(robot.lower, robot.upper)
        if robot.collision(q) is None:
            targets.append(robot.camera_pose(q))
    return targets


def pybullet_only(robot: MobilePanda, T: np.ndarray) -> tuple[float, float]:
    robot.set_configuration(robot.base, robot.home)
    T_flange = T @ np.linalg.inv(robot.T_flange_cam)
    q = robot.pb.calculateInverseKinematics(
        robot.arm, HAND_LINK, T_flange[:3, 3].tolist(),
        quat_wxyz_to_xyzw(matrix_to_quat_wxyz(T_flange[:3, :3])).tolist(),
        lowerLimits=robot.lower.tolist(), upperLimits=robot.upper.tolist(),
        jointRanges=(robot.upper - robot.lower).tolist(), restPoses=robot.home.tolist(),
        maxNumIterations=100, residualThreshold=1e-5, physicsClientId=robot.c)
    error = pose_error(robot.camera_pose(np.array(q[:7])), T)
    return float(np.linalg.norm(error[:3])), math.degrees(float(np.linalg.norm(error[3:])))


def summary(name: str, errors: list[tuple[float, float]], seconds: float) -> float:
    pos = np.array([e[0] for e in errors]) * 1000
    rot = np.array([e[1] for e in errors])
    ok = float(np.mean((pos < 1.0) & (rot < 0.5)))
    print(f"  {name:<22} success {100 * ok:5.1f}%  position median {np.median(pos):.3f} mm, "
          f"p95 {np.percentile(pos, 95):.3f} mm; rotation median {np.median(rot):.4f} deg, "
          f"p95 {np.percentile(rot, 95):.4f} deg; {1000 * seconds / len(errors):.1f} ms a solve")
    return ok


OVERRIDES: list[str] = []


def main(n: int = 150) -> None:
    config = load_config(cli_overrides=["robot.allow_base_motion=false", *OVERRIDES])
    scene = load_scene("teddy_lab")
    with SimWorld(scene) as world:
        x, y, yaw = scene.robot.base
        robot = MobilePanda(world, np.array([x, y, math.radians(yaw)]), config["robot"])
        targets = random_targets(robot, n, np.random.default_rng(0))
        t0 = time.perf_counter()
        ours = []
        for T in targets:
            robot.set_configuration(robot.base, robot.home)
            robot.joints = robot.home.copy()
            r = robot.solve(T)
            ours.append((r.pos_err_m, r.rot_err_deg))
        t_ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        base = [pybullet_only(robot, T) for T in targets]
        t_base = time.perf_counter() - t0
    print(f"IK over {n} random reachable camera poses (Panda, base fixed, from home)")
    ok = summary("DLS + restarts (ours)", ours, t_ours)
    ok_base = summary("pybullet IK alone", base, t_base)
    print(f"  success ratio ours / pybullet: {ok / max(ok_base, 1e-9):.2f}x")


if __name__ == "__main__":
    main()
