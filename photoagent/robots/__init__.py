"""Arm drivers behind one interface (base.Robot), registered by name: `sim` (the
simulated mobile Panda), `ur` (ur_rtde), `xarm` (xarm-python-sdk), `rosbridge`
(roslibpy). `open_robot` builds the one a config names; safety.py moves it."""

from __future__ import annotations

from typing import Any

import numpy as np

from photoagent.artifacts import CaptureArtifact
from photoagent.errors import InputError
from photoagent.robots.base import Robot
from photoagent.robots.handeye import transform_from_config

DRIVERS: dict[str, type[Robot]] = {}


def register(cls: type[Robot]) -> type[Robot]:
    DRIVERS[cls.name] = cls
    return cls


def driver_name(choice: str, capture: CaptureArtifact, key: str) -> str | None:
    """The driver config `key` names for this capture: `auto` is sim for sim captures
    and none otherwise; `none` is None."""
    if choice == "auto":
        return "sim" if capture.source == "sim" else None
    if choice == "none":
        return None
    if choice not in DRIVERS:
        raise InputError(f"config {key}: expected auto, none or one of "
                         f"{', '.join(DRIVERS)}, got {choice!r}")
    if choice == "sim" and capture.source != "sim":
        raise InputError(f"config {key} is 'sim' but the capture is not simulated")
    return choice


def open_robot(name: str, config: dict[str, Any], capture: CaptureArtifact) -> Robot:
    """The driver `name`, configured (not yet connected). Hand-eye: `robot.camera_mount`;
    the arm's base in the world: `arm.base_in_world`; the driver's own section:
    `arm.<name>` (the sim arm reads `robot`, `camera` and the capture)."""
    T_flange_cam = transform_from_config(config["robot"]["camera_mount"])
    if name == "sim":
        from photoagent.robots.sim import SimRobot

        return SimRobot(config, T_flange_cam, np.eye(4), capture)
    T_world_base = transform_from_config(config["arm"]["base_in_world"])
    return DRIVERS[name](config["arm"][name], T_flange_cam, T_world_base)


from photoagent.robots import rosbridge, sim, ur, xarm  # noqa: E402,F401  (registration)
