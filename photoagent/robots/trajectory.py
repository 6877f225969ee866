"""Joint-space motion: a collision-free path from OMPL's RRT-Connect, shortened by its
simplifier, then timed within the velocity and acceleration limits.

A configuration is a vector of the robot's coordinates (for the sim arm: the base's x, y,
yaw, then the 7 joints). `plan_path` asks OMPL for a path through the configurations
`valid` accepts, checked at `resolution` (a share of the space's extent) along every
edge. `time_parametrise` gives each segment of the path a rest-to-rest profile that
accelerates for the first third of the segment's time, cruises, and brakes for the last
third, all coordinates in step; the segment's time is the least for which no coordinate
exceeds its limits, so the trajectory keeps to them everywhere and ends at rest on
every waypoint of the path (on the path, since it moves straight between them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.errors import PhotoAgentError

_SEEDED: list[int] = []


class NoPath(PhotoAgentError):
    """The planner found no collision-free path in its time."""

    exit_code = 7


@dataclass(frozen=True)
class Trajectory:
    names: tuple[str, ...]  # the coordinates, e.g. base_x, base_y, base_yaw, joint1 ...
    times: np.ndarray  # [T] s from the start, increasing
    positions: np.ndarray  # [T, D] at each time
    path: np.ndarray  # [K, D] the planned waypoints, first the start, last the goal
    path_samples: np.ndarray  # [K] int, the sample at each waypoint
    detail: dict[str, Any] = field(default_factory=dict)  # planner, times, lengths
    camera_poses: np.ndarray | None = None  # [T, 4, 4] T_world_cam at each time (the
    #                                        robot's forward kinematics), set by the driver

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])


def plan_path(start: np.ndarray, goal: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              valid: Callable[[np.ndarray], bool], timeout_s: float, resolution: float,
              seed: int) -> tuple[np.ndarray, dict[str, Any]]:
    """[K, D] a collision-free path from `start` [D] to `goal` [D] inside the box
    `lower`..`upper` [D]; NoPath when none is found in `timeout_s`. `seed` seeds OMPL's
    generator at the process's first plan (a run's stage plans from a fresh process)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    if not _SEEDED:  # OMPL's generator is one per process and takes its seed once
        ou.RNG.setSeed(seed)
        _SEEDED.append(seed)
    dims = len(start)
    for name, q in (("start", start), ("goal", goal)):
        if not valid(q):
            raise NoPath(f"the {name} configuration collides or breaks a limit: "
                         f"{np.round(q, 3).tolist()}")
    space = ob.RealVectorStateSpace(dims)
    bounds = ob.RealVectorBounds(dims)
    for i in range(dims):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: valid(np.array([s[i] for i in range(dims)])))
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(resolution)
    setup.setPlanner(og.RRTConnect(info))
    ends = []
    for q in (start, goal):
        state = space.allocState()
        for i in range(dims):
            state[i] = float(q[i])
        ends.append(state)
    setup.setStartAndGoalStates(ends[0], ends[1])
    t = time.perf_counter()
    solved = setup.solve(timeout_s)
    planning_s = time.perf_counter() - t
    if not setup.haveExactSolutionPath():
        raise NoPath(f"RRT-Connect found no collision-free path in {timeout_s:.1f} s "
                     f"({solved})")
    raw = setup.getSolutionPath().getStateCount()
    t = time.perf_counter()
    setup.simplifySolution(min(1.0, timeout_s))
    simplify_s = time.perf_counter() - t
    path = setup.getSolutionPath()
    states = np.array([[path.getState(k)[i] for i in range(dims)]
                       for k in range(path.getStateCount())])
    states[0], states[-1] = start, goal
    return states, {"planner": "ompl RRTConnect", "planning_s": round(planning_s, 4),
                    "simplify_s": round(simplify_s, 4), "raw_states": raw,
                    "states": len(states), "resolution": resolution}


def time_parametrise(names: tuple[str, ...], path: np.ndarray, max_velocity: np.ndarray,
                     max_acceleration: np.ndarray, dt: float,
                     detail: dict[str, Any] | None = None) -> Trajectory:
    """The path [K, D] timed within `max_velocity` [D] and `max_acceleration` [D],
    sampled every `dt` seconds (and at every waypoint)."""
    times, positions, at_waypoints = [0.0], [path[0]], [0]
    t0 = 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        delta = np.abs(b - a)
        # Peak speed 1.5 / T and acceleration 4.5 / T^2 of the unit profile (see above).
        duration = float(max(np.max(1.5 * delta / max_velocity),
                             np.max(np.sqrt(4.5 * delta / max_acceleration)), 1e-9))
        steps = max(1, math.ceil(duration / dt))
        for k in range(1, steps + 1):
            tau = k / steps
            times.append(t0 + tau * duration)
            positions.append(a + _unit_profile(tau) * (b - a))
        t0 += duration
        at_waypoints.append(len(times) - 1)
    return Trajectory(names, np.array(times), np.array(positions), np.asarray(path),
                      np.array(at_waypoints), dict(detail or {}))


def _unit_profile(tau: float) -> float:
    """The share of a segment covered at time share `tau`: constant acceleration 4.5 over
    [0, 1/3], speed 1.5 over [1/3, 2/3], constant braking over [2/3, 1]."""
    if tau < 1 / 3:
        return 2.25 * tau**2
    if tau < 2 / 3:
        return 0.25 + 1.5 * (tau - 1 / 3)
    return 1.0 - 2.25 * (1.0 - tau) ** 2
