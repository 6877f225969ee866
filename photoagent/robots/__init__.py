"""Arm drivers behind one interface (base.Robot), registered by name: `sim` (the
simulated mobile Panda), `ur` (ur_rtde), `xarm` (xarm-python-sdk), `rosbridge`
(roslibpy). `open_robot` builds the one a config names; safety.py moves it. execute's
`handheld` (handheld.py: where a person should stand) moves nothing, so it is no Robot
and not in DRIVERS: solve and reflect, which check T* against an arm, never get it."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.errors import InputError
from photoagent.handeye import transform_from_config
from photoagent.robots.base import Robot

if TYPE_CHECKING:
    from photoagent.robots.sim import SimStart

DRIVERS: dict[str, type[Robot]] = {}


def register(cls: type[Robot]) -> type[Robot]:
    DRIVERS[cls.name] = cls
    return cls


HANDHELD = "handheld"  # a person with a camera (robots/handheld.py): not a Robot, no arm


def driver_name(choice: str, simulated: bool, key: str, handheld: bool = False) -> str | None:
    """The driver config `key` names for a capture (`simulated`: made in the simulated
    world): `auto` is sim for sim captures and none otherwise; `none` is None. Where a
    person may take the photo (`handheld`: execute), `handheld` is accepted and `auto`
    means it for a capture that is not simulated; a real arm must be named."""
    if choice == "auto":
        return "sim" if simulated else HANDHELD if handheld else None
    if choice == "none":
        return None
    if handheld and choice == HANDHELD:
        return choice
    if choice not in DRIVERS:
        names = ", ".join([*DRIVERS, *([HANDHELD] if handheld else [])])
        raise InputError(f"config {key}: expected auto, none or one of {names}, "
                         f"got {choice!r}")
    if choice == "sim" and not simulated:
        raise InputError(f"config {key} is 'sim' but the capture is not simulated")
    return choice


def open_robot(name: str, config: dict[str, Any], sim_start: SimStart | None,
               points_file: Path | None = None, cache: Path | None = None) -> Robot:
    """The driver `name`, configured (not yet connected). Hand-eye: `robot.camera_mount`;
    the arm's base in the world: `arm.base_in_world`; the driver's own section:
    `arm.<name>`. The sim arm reads `robot`, `camera` and `capture`, starts at
    `sim_start` (a sim capture's, photoagent/views.py) and plans around the world
    model's points in `points_file` (its planning scene, whose costly part is kept in the
    folder `cache`: photoagent/memo.py); the other drivers ignore these."""
    T_flange_cam = transform_from_config(config["robot"]["camera_mount"])
    if name == "sim":
        from photoagent.robots.planning_scene import PlanningScene
        from photoagent.robots.sim import SimRobot
        from photoagent.world.gaussians import read_points

        if sim_start is None:
            raise InputError("the sim driver needs a simulated capture to start from")
        if points_file is None:
            raise InputError("the sim driver needs the world model's points "
                             "(reconstruct/points.ply) for its planning scene")
        scene = PlanningScene.from_points(read_points(points_file),
                                          config["robot"]["planning_scene"], str(points_file),
                                          sim_start.views, sim_start.scans, cache=cache)
        return SimRobot(config, T_flange_cam, np.eye(4), sim_start, scene)
    T_world_base = transform_from_config(config["arm"]["base_in_world"])
    return DRIVERS[name](config["arm"][name], T_flange_cam, T_world_base)


from photoagent.robots import rosbridge, sim, ur, xarm  # noqa: E402,F401  (registration)
