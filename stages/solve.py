"""solve: the closed-form pose of Sec. III-C. From intent.json's anchor point and
g = (u*, v*, s, theta, phi): rho = rho0 / s, the spherical position of DESIGN.md §3,
look-at, and the visual servo that places the anchor at (u*, v*); that is T0. T* is the
first of x* and its alternatives (along rho, then phi, then theta) that the arm can take
(`solve.arm`: the simulated arm for sim captures, or a driver of photoagent/robots:
reachability, joint limits, collisions) and whose coverage, the share of its frame at
least two capture views saw (`solve.coverage`, photoagent/world/coverage.py), reaches
`min_share`, then of views part of the way to the nearest capture views (covered space,
the least departure from x* first); when none does, the first the arm can take, and
solve.json says the instruction cannot be met inside covered space and lists the
next-best views to capture
(`photoagent capture RUN --more`). Writes solve.json, preview.png (the world model's
render at T*), coverage.png (T*'s coverage) and coverage_T0.png (T0's, when T* is not T0).
"""

from __future__ import annotations

import contextlib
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
from photoagent.images import write_rgb
from photoagent.rundir import StageInputs
from stages.registry import Stage, register

FOLDER = "solve"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> SolveArtifact:
    from photoagent.reasoning.refine import view_bounds
    from photoagent.reasoning.solver import (
        choose_pose,
        intent_frame,
        pose_at,
        reachable_alternatives,
        spherical_from_g,
    )
    from photoagent.robots import driver_name, open_robot
    from photoagent.views import capture_views, sim_arm_start
    from photoagent.world.model import WorldModel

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
    model = WorldModel.load(inputs, world)
    trust = _Trust(model, capture, world, views, inputs, sc["coverage"], K)

    sim_start = sim_arm_start(capture, inputs.run_dir)
    arm = driver_name(sc["arm"], sim_start is not None, "solve.arm")
    options = [("as solved", x0), *reachable_alternatives(
        x0, sc["alternatives_rho_fraction"], sc["alternatives_phi_deg"],
        sc["alternatives_theta_deg"])]
    if trust.enabled:  # then, nearer where the capture looked: covered space
        from photoagent.world.coverage import toward_captures

        options += toward_captures(x0, [views.poses[i] for i in views.registered],
                                   frame.point, frame.psi, sc["coverage"]["toward_captures"])

    bounds = view_bounds(intent.view_bounds)
    if bounds is not None:  # a follow-up: no alternative undoes what it asked
        options = [(change, x) for change, x in options if x is x0 or not bounds.why_outside(
            x.rho, math.degrees(x.theta), math.degrees(x.phi))]

    def pose(x: Spherical):
        return servo if x is x0 else pose_at(frame, x, uv, K, sc["servo"])[1]

    with (open_robot(arm, conf, sim_start, inputs.file(world.points), inputs.cache)
          if arm is not None else contextlib.nullcontext()) as robot:
        chosen, tried = choose_pose(options, pose, None if robot is None else robot.validate,
                                    trust.share if trust.enabled else None,
                                    trust.min_share)
    if chosen is None:
        raise Unreachable(
            f"solve: no reachable, collision-free pose near x* = {_describe(x0)} for the "
            f"{arm} arm; tried {len(tried)}: "
            + "; ".join(f"{t.change}: {t.reason}" for t in tried[:4]))
    reach: dict[str, Any] = {"checked": False, "arm": None,
                             "reason": "no arm configured (solve.arm)"}
    if arm is not None:
        reach = {"checked": True, "arm": arm, "reachable": True, "change": chosen.change,
                 "ik": chosen.detail, "tried": [t.to_json() for t in tried]}
    x_star, result = chosen.x, chosen.result
    T_star = result.T_world_cam
    write_rgb(output_dir / "preview.png", model.render(T_star, K).rgb)
    return SolveArtifact(
        T0=T0.tolist(), T_star=T_star.tolist(), x_star=x_star.to_json(),
        servo={"iterations": result.iterations, "final_error_px": result.final_error_px},
        T_look_at=T_look.tolist(), x0=x0.to_json(), anchor_frame=frame.to_json(),
        target_uv=list(uv), reachability=reach, preview=f"{FOLDER}/preview.png",
        coverage=trust.record(T0, chosen, tried, frame, output_dir),
    )


class _Trust:
    """The coverage of solve's options (config `solve.coverage`), each pose scored once,
    and its record in solve.json."""

    def __init__(self, model: Any, capture: CaptureArtifact, world: ReconstructArtifact,
                 views: Any, inputs: StageInputs, cc: dict[str, Any], K: Intrinsics) -> None:
        from photoagent.views import coverage_map

        self.conf, self.K = cc, K
        self.enabled, self.min_share = cc["enabled"], cc["min_share"]
        self.scored: dict[bytes, Any] = {}
        if self.enabled:
            self.map, self.depth_source = coverage_map(model, capture, world, views, inputs,
                                                       cc)

    def coverage(self, T: np.ndarray) -> Any:
        """The Coverage of the view T_world_cam [4, 4] with the reference camera."""
        key = np.asarray(T, dtype=float).tobytes()
        if key not in self.scored:
            self.scored[key] = self.map.score(T, self.K)
        return self.scored[key]

    def share(self, T: np.ndarray) -> float:
        return self.coverage(T).share

    def record(self, T0: np.ndarray, chosen: Any, tried: list[Any], frame: Any,
               output_dir: Path) -> dict[str, Any]:
        """solve.json's `coverage`: T0's and T*'s, every option tried, whether the
        instruction was met inside covered space and, where not, the next-best views;
        coverage.png (T*'s figure) and, when T0 is not T*, coverage_T0.png."""
        from photoagent.world.coverage import coverage_figure, next_best_views

        if not self.enabled:
            return {"enabled": False}
        at_star = self.coverage(chosen.result.T_world_cam)
        at_T0 = self.coverage(T0)
        met = at_star.share >= self.min_share
        record: dict[str, Any] = {
            "enabled": True, "min_share": self.min_share, "min_views": self.map.min_views,
            "depth": self.depth_source, "views": len(self.map.views),
            "T0": at_T0.to_json(self.min_share), "T_star": at_star.to_json(self.min_share),
            "change": chosen.change, "met_inside_covered_space": met,
            "tried": [t.to_json() for t in tried],
            "figure": f"{FOLDER}/coverage.png",
        }
        write_rgb(output_dir / "coverage.png", coverage_figure(at_star))
        if at_T0 is not at_star:
            write_rgb(output_dir / "coverage_T0.png", coverage_figure(at_T0))
            record["figure_T0"] = f"{FOLDER}/coverage_T0.png"
        if met:
            record["statement"] = (
                f"met inside covered space: {at_star.share:.0%} of T*'s frame was seen by "
                f"at least {self.map.min_views} capture views ({chosen.change})")
            record["next_best_views"] = []
            return record
        best = max((t for t in tried if t.coverage is not None), key=lambda t: t.coverage)
        record["statement"] = (
            f"the instruction cannot be met inside covered space: T* ({chosen.change}) has "
            f"{at_star.share:.0%} of its frame seen by at least {self.map.min_views} capture "
            f"views, below {self.min_share:.0%}; no option tried reaches it (best: "
            f"{best.coverage:.0%}, {best.change}). Capture the next-best views "
            "(`photoagent capture RUN --more`) and rerun.")
        record["next_best_views"] = [v.to_json() for v in next_best_views(
            self.map, at_star, frame.point, frame.psi, self.min_share,
            self.conf["next_best_views"])]
        return record


def _describe(x: Spherical) -> str:
    return (f"(rho {x.rho:.3f} m, theta {math.degrees(x.theta):.1f} deg, "
            f"phi {math.degrees(x.phi):.1f} deg)")


STAGE = register(Stage(
    name="solve",
    summary="g to a camera pose: look-at, visual servo, reachability: solve.json.",
    artifact=SolveArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact, DetectionsArtifact, IntentArtifact),
    main=main,
    config_sections=("robot", "camera", "arm"),
))
