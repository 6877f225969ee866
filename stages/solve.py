"""solve: the closed-form pose of Sec. III-C. From intent.json's anchor point and
g = (u*, v*, s, theta, phi): rho = rho0 / s, the spherical position of DESIGN.md §3,
look-at, and the visual servo that places the anchor at (u*, v*); that is T0. When the arm
is known (`solve.arm`: the simulated arm for sim captures, or a driver of
photoagent/robots), T0 is validated by it (reachability, joint limits, collisions); out of
reach, the nearest reachable alternative along rho, then phi, then theta is T* (and
reported). Writes solve.json and preview.png (the world model's render at T*)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import (
    CaptureArtifact,
    DetectionsArtifact,
    IntentArtifact,
    ReconstructArtifact,
    SolveArtifact,
)
from photoagent.errors import Unreachable
from photoagent.geometry import Intrinsics, Spherical
from photoagent.rundir import StageInputs
from stages.registry import Stage, register

FOLDER = "solve"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> SolveArtifact:
    from photoagent.reasoning.solver import (
        intent_frame,
        pose_at,
        reachable_alternatives,
        spherical_from_g,
    )
    from photoagent.robots import driver_name, open_robot
    from photoagent.views import capture_views, sim_arm_start

    sc = conf["solve"]
    capture = inputs.artifact(CaptureArtifact)
    world = inputs.artifact(ReconstructArtifact)
    detections = inputs.artifact(DetectionsArtifact)
    intent = inputs.artifact(IntentArtifact)
    views = capture_views(capture, world)
    K = views.intrinsics
    frame = intent_frame(intent, detections, views.poses[detections.view],
                         inputs.run_dir / IntentArtifact.FILE)
    g = intent.g
    uv = (g.u, g.v)
    x0 = spherical_from_g(frame, g.s, g.theta_deg, g.phi_deg)
    T_look, servo = pose_at(frame, x0, uv, K, sc["servo"])
    T0 = servo.T_world_cam

    sim_start = sim_arm_start(capture, inputs.run_dir)
    arm = driver_name(sc["arm"], sim_start is not None, "solve.arm")
    x_star, result, reach = x0, servo, {"checked": False, "arm": None,
                                        "reason": "no arm configured (solve.arm)"}
    if arm is not None:
        with open_robot(arm, conf, sim_start, inputs.file(world.points)) as robot:
            tried = []
            for change, x in [("as solved", x0), *reachable_alternatives(
                    x0, sc["alternatives_rho_fraction"], sc["alternatives_phi_deg"],
                    sc["alternatives_theta_deg"])]:
                candidate = servo if x is x0 else pose_at(frame, x, uv, K, sc["servo"])[1]
                check = robot.validate(candidate.T_world_cam)
                tried.append({"change": change, "x": x.to_json(), "reachable": check.ok,
                              "reason": check.reason})
                if check.ok:
                    x_star, result = x, candidate
                    reach = {"checked": True, "arm": arm, "reachable": True,
                             "change": change, "ik": check.detail, "tried": tried}
                    break
            else:
                raise Unreachable(
                    f"solve: no reachable, collision-free pose near x* = "
                    f"{_describe(x0)} for the {arm} arm; tried {len(tried)}: "
                    + "; ".join(f"{t['change']}: {t['reason']}" for t in tried[:4]))
    T_star = result.T_world_cam
    _write_preview(output_dir / "preview.png", inputs, world, T_star, K)
    return SolveArtifact(
        T0=T0.tolist(), T_star=T_star.tolist(), x_star=x_star.to_json(),
        servo={"iterations": result.iterations, "final_error_px": result.final_error_px},
        T_look_at=T_look.tolist(), x0=x0.to_json(), anchor_frame=frame.to_json(),
        target_uv=list(uv), reachability=reach, preview=f"{FOLDER}/preview.png",
    )


def _describe(x: Spherical) -> str:
    return (f"(rho {x.rho:.3f} m, theta {math.degrees(x.theta):.1f} deg, "
            f"phi {math.degrees(x.phi):.1f} deg)")


def _write_preview(path: Path, inputs: StageInputs, world: ReconstructArtifact,
                   T: np.ndarray, K: Intrinsics) -> None:
    from photoagent.images import write_rgb
    from photoagent.world.model import WorldModel

    write_rgb(path, WorldModel.load(inputs, world).render(T, K).rgb)


STAGE = register(Stage(
    name="solve",
    summary="g to a camera pose: look-at, visual servo, reachability: solve.json.",
    artifact=SolveArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact, DetectionsArtifact, IntentArtifact),
    main=main,
    config_sections=("robot", "camera", "arm"),
))
