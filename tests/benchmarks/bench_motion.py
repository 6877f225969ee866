"""Motion benchmark: random camera targets around the 11 scenes, each planned by the sim
arm in its own knowledge and followed in the true world.

Per scene: the default sim capture (sensor and pose errors on); the robot's planning
scene is its capture's depth (through capture's edge filter) lifted with the poses it
believes (what reconstruct's points.ply starts from), and what that depth and the base's
lidar leave unseen (photoagent/robots/occlusion.py). Targets are camera poses looking at
the capture focus from random distances (0.2-2.5 m), azimuths and elevations (-20 to 85
deg), so some are out of reach, some inside objects and some need the base to move.
Each goes through the safety module (photoagent/robots/safety.py) as execute's does,
from where the capture left the arm (as a run's execute starts: the odometry drift is the
capture's and this motion's); a target is `reached`, `refused` (nothing moved) or a
`collision` (a contact in the true world stopped the arm: the failure this benchmark
exists to count).

    python tests/benchmarks/bench_motion.py --targets 1000

prints one JSON line: targets, reached, replanned (motions the base lidar stopped short
and a new plan finished), refused (before any motion), stopped (moved, stopped clear by
the lidar, and no new plan got through or one was refused), collisions, seconds_median (one target's
validation, planning and motion) and `why`: the refusals by kind, each collision's
message.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from photoagent import handeye
from photoagent.config import load_config
from photoagent.depth_filter import drop_mixed_pixels
from photoagent.geometry import Spherical, spherical_to_look_at
from photoagent.progress import progress_bar
from photoagent.robots.base import PathBlocked, RobotError
from photoagent.robots.occlusion import DepthView, LidarScan
from photoagent.robots.planning_scene import PlanningScene
from photoagent.robots.safety import Limits, Refused, SceneClearance, check_motion, execute
from photoagent.robots.sim import Collided, SimRobot, SimStart
from photoagent.sim.capture import capture_sim
from photoagent.sim.scene import load_scene, scene_names
from photoagent.world.registration import lifted_depth


def random_target(focus: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    x = Spherical(rng.uniform(0.2, 2.5), rng.uniform(-math.pi, math.pi),
                  math.radians(rng.uniform(-20, 85)))
    return spherical_to_look_at(focus, x, 0.0)


def run_scene(name: str, count: int, seed: int) -> tuple[Counter, Counter, list[float]]:
    """Capture one scene and try `count` random targets around it, in order."""
    config = load_config()
    limits = Limits.from_config(config["execute"]["safety"])
    T_flange_cam = handeye.transform_from_config(config["robot"]["camera_mount"])
    rng = np.random.default_rng([seed, scene_names().index(name)])
    outcome: Counter[str] = Counter()
    reasons: Counter[str] = Counter()
    seconds: list[float] = []
    scene = load_scene(name, seed)
    capture = capture_sim(scene, config)
    K = capture.intrinsics
    views = [DepthView(drop_mixed_pixels(f.sensed.depth, K.fx,
                                         config["capture"]["depth_filter"]), f.T_world_cam, K)
             for f in capture.frames]
    points = lifted_depth([(v.depth, v.T_world_cam) for v in views], K, stride=4)
    reports = [f.report for f in capture.frames]
    bases = [np.array([v["base"][0], v["base"][1], math.radians(v["base"][2])])
             for v in reports]
    scans = [LidarScan(base[:2], np.array(v["base_scan"]).reshape(-1, 2))
             for base, v in zip(bases, reports, strict=True)]
    planning = PlanningScene.from_points(points, config["robot"]["planning_scene"],
                                         f"{name} capture", views, scans)
    clearance = SceneClearance(points, T_flange_cam, f"{name} capture")
    start = SimStart(name, seed, bases, [np.array(v["joints"]) for v in reports], scans,
                     views)
    for _ in range(count):
        T = random_target(np.array(scene.capture.focus), rng)
        t = time.perf_counter()
        with SimRobot(config, T_flange_cam, np.eye(4), start, planning) as robot:
            try:
                def motion(T=T):
                    return check_motion(robot, T, limits, clearance)

                made = execute(robot, motion(), motion)
                outcome["reached"] += 1
                outcome["replanned"] += len(made) - 1
            except Collided as e:
                outcome["collisions"] += 1
                reasons[f"collision in {name} after {robot.driven_m:.2f} m driven: {e}"] += 1
            except (PathBlocked, Refused, RobotError) as e:
                # After a lidar stop, a refused replan is a stop too: the arm had moved.
                moved = not (np.allclose(robot.base(), bases[-1])
                             and np.allclose(robot.joints(), reports[-1]["joints"]))
                outcome["stopped" if moved else "refused"] += 1
                reasons[f"{_kind(str(e))}{' (after a stop)' if moved else ''}"] += 1
        seconds.append(time.perf_counter() - t)
    return outcome, reasons, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--targets", type=int, default=110)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2, help="scenes run side by side")
    args = parser.parse_args()
    names = scene_names()
    per_scene = [args.targets // len(names) + (i < args.targets % len(names))
                 for i in range(len(names))]
    outcome: Counter[str] = Counter()
    reasons: Counter[str] = Counter()
    seconds: list[float] = []
    context = multiprocessing.get_context("spawn")  # fresh interpreters: pybullet, OMPL
    # one scene a process: pybullet keeps some memory of every client it closed
    with (ProcessPoolExecutor(args.jobs, mp_context=context, max_tasks_per_child=1) as pool,
          progress_bar("scenes", len(names)) as advance):
        for done, why, took in pool.map(run_scene, names, per_scene,
                                        [args.seed] * len(names)):
            outcome.update(done)
            reasons.update(why)
            seconds += took
            advance()
    print(json.dumps({"targets": args.targets, "reached": outcome["reached"],
                      "replanned": outcome["replanned"],
                      "refused": outcome["refused"], "stopped": outcome["stopped"],
                      "collisions": outcome["collisions"],
                      "seconds_median": round(float(np.median(seconds)), 3),
                      "why": dict(reasons.most_common())}))


def _kind(reason: str) -> str:
    for key in ("workspace", "scene's points", "no joint-space path", "unreachable",
                "collision", "lidar", "cannot take"):
        if key in reason:
            return key
    return reason[:60]


if __name__ == "__main__":
    main()
