"""solve: the closed-form pose of Sec. III-C. From intent.json's anchor point and
g = (u*, v*, s, theta, phi): rho = rho0 / s, the spherical position of DESIGN.md §3,
look-at, and the visual servo that places the anchor at (u*, v*); that is T0, the worded
view x*. With an arm (`solve.arm`: the simulated arm for sim captures, or a driver of
photoagent/robots), every pose is checked as execute will check it
(photoagent/robots/feasibility.py: the workspace box, the camera's clearance, IK, the
path). T* is x* when the robot can take it; else the best photo within reach: of the
alternatives (x*'s line of sight inside the workspace, single-axis departures, views
toward the capture views), the one reflect's critic scores best in the world model, with
`tradeoff` saying what it gives up. Coverage (`solve.coverage`,
photoagent/world/coverage.py) never moves x*: below `min_share` solve.json lists the
next-best views (`photoagent capture RUN --more`); where x* was refused for unseen space
or its path, `look_first` asks to take them first, which `photoagent run` does itself.
Writes solve.json, preview.png (the world model's render at T*), coverage.png (T*'s
coverage) and coverage_T0.png (T0's, when T* is not T0).
"""

from __future__ import annotations

import contextlib
import math
from collections import Counter
from collections.abc import Callable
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
    from photoagent.reasoning import critic
    from photoagent.reasoning.refine import view_bounds
    from photoagent.reasoning.solver import (
        choose_pose,
        inside_workspace,
        intent_frame,
        pose_at,
        reachable_alternatives,
        spherical_from_g,
    )
    from photoagent.robots import driver_name, open_robot
    from photoagent.robots.feasibility import Feasibility
    from photoagent.views import capture_views, sim_arm_start
    from photoagent.world.coverage import toward_captures
    from photoagent.world.gaussians import read_points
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
    safety = conf["execute"]["safety"]
    # The worded view first; when the robot cannot take it, views inside the workspace
    # on its line of sight, single-axis departures and views toward where the arm stood.
    captured = [views.poses[i] for i in views.registered]
    box = np.array(safety["workspace_min"], float), np.array(safety["workspace_max"], float)
    options = inside_workspace(
        [("as solved", x0),
         *reachable_alternatives(x0, sc["alternatives_rho_fraction"],
                                 sc["alternatives_phi_deg"], sc["alternatives_theta_deg"]),
         *toward_captures(x0, captured, frame.point, frame.psi,
                          sc["alternatives_toward_captures"])], frame, *box)
    # Only when none of those can be taken: the capture's own views, aimed as x* asks
    # (the arm has stood there). They render best, so they would outscore the nearer
    # views the critic sees less well; they do not compete with them.
    last_resort = [("as solved", x0), *inside_workspace(toward_captures(
        x0, captured, frame.point, frame.psi, sc["alternatives_toward_captures"],
        max_turn_deg=180.0, fractions=(1.0,)), frame, *box)]
    bounds = view_bounds(intent.view_bounds)
    if bounds is not None:  # a follow-up: no alternative undoes what it asked
        def within(family: list[tuple[str, Spherical]]) -> list[tuple[str, Spherical]]:
            return [(change, x) for change, x in family if x is x0 or not bounds.why_outside(
                x.rho, math.degrees(x.theta), math.degrees(x.phi))]

        options, last_resort = within(options), within(last_resort)

    def pose(x: Spherical):
        return servo if x is x0 else pose_at(frame, x, uv, K, sc["servo"])[1]

    K_render = K.scaled(*model.resolution)
    scene = critic.scene_of(detections, intent, K_render, model.gaussians, frame)

    def score(t: Any) -> None:  # the critic of reflect, on the world model's render
        view = model.render(t.result.T_world_cam, K_render)
        judged = critic.judge(critic.measure(scene, t.result.T_world_cam, view.depth,
                                             view.alpha))
        t.score, t.terms = judged.score, judged.terms

    points_file = inputs.file(world.points)
    with (open_robot(arm, conf, sim_start, points_file, inputs.cache)
          if arm is not None else contextlib.nullcontext()) as robot:
        feasibility = None if robot is None else Feasibility.from_config(
            robot, conf, read_points(points_file), str(points_file))
        chosen, tried = choose_pose(options, pose, feasibility, score)
        if chosen is None and feasibility is not None:
            chosen, more = choose_pose(last_resort, pose, feasibility, score)
            tried += more[1:]
        # Where the worded view was refused, the views to look with are toward it; each
        # one the robot can take.
        coverage = {} if chosen is None else trust.record(
            T0, chosen.result.T_world_cam, chosen.change, frame, output_dir,
            toward=T0 if chosen is not tried[0] else chosen.result.T_world_cam,
            allowed=None if feasibility is None else lambda T: feasibility.target(T).ok)
    if chosen is None:
        refused = Counter(t.verdict.check for t in tried if t.verdict)
        raise Unreachable(
            f"solve: nothing the {arm} arm can take shows the subject near x* = "
            f"{_describe(x0)}; tried {len(tried)} views, refused by "
            + ", ".join(f"{check} {n}" for check, n in refused.most_common()) + "; first: "
            + "; ".join(f"{t.change}: {t.verdict.reason}" for t in tried[:4] if t.verdict))
    reach: dict[str, Any] = {"checked": False, "arm": None,
                             "reason": "no arm configured (solve.arm)"}
    if arm is not None:
        reach = {"checked": True, "arm": arm, "reachable": True, "change": chosen.change,
                 "checks": "execute.safety: workspace box, clearance, IK, path",
                 "ik": chosen.verdict.solution(),
                 "cost": chosen.verdict.cost, "tried": [t.to_json() for t in tried]}
    x_star, result = chosen.x, chosen.result
    T_star = result.T_world_cam
    write_rgb(output_dir / "preview.png", model.render(T_star, K).rgb)
    return SolveArtifact(
        T0=T0.tolist(), T_star=T_star.tolist(), x_star=x_star.to_json(),
        servo={"iterations": result.iterations, "final_error_px": result.final_error_px},
        T_look_at=T_look.tolist(), x0=x0.to_json(), anchor_frame=frame.to_json(),
        target_uv=list(uv), reachability=reach, preview=f"{FOLDER}/preview.png",
        coverage=coverage, tradeoff=_tradeoff(tried[0], chosen, intent.instruction),
        look_first=_look_first(sc["look_first"], capture, tried[0], coverage),
    )


def _tradeoff(asked: Any, chosen: Any, instruction: str) -> dict[str, Any]:
    """What the photo gives up of the worded view, in words and figures: nothing when
    the robot takes x* itself; else why x* was refused, what was chosen and how its
    render differs from x*'s on the critic's terms (the photo is still taken, flagged as
    not meeting the worded view)."""
    from photoagent.reasoning.critic import describe_change

    if chosen is asked:
        return {"worded_view_met": True, "statement": "the worded view, as solved"}
    verdict = asked.verdict
    lost = describe_change(asked.terms or {}, chosen.terms or {})
    statement = (f"asked: {instruction!r} at x* = {_describe(asked.x)}; the robot cannot "
                 f"take it ({verdict.check}: {verdict.reason}); chosen: {chosen.change}, "
                 f"{_describe(chosen.x)}, scored {chosen.score:.1f} of 5 in the world model "
                 f"(x* there: {asked.score:.1f})"
                 + (f"; it gives up: {', '.join(lost)}" if lost else
                    "; the critic finds nothing lost"))
    return {"worded_view_met": False, "refused": verdict.to_json(),
            "asked": {"x": asked.x.to_json(), "score": asked.score, "terms": asked.terms},
            "chosen": {"change": chosen.change, "x": chosen.x.to_json(),
                       "score": chosen.score, "terms": chosen.terms},
            "gives_up": lost, "statement": statement}


# The planning scene names the bodies of space no capture view saw "unseen voxels".
_UNSEEN = "unseen voxels"


def _look_first(enabled: bool, capture: CaptureArtifact, asked: Any,
                coverage: dict[str, Any]) -> dict[str, Any]:
    """Whether the robot should look before it trades the worded view (config
    `solve.look_first`): when it was refused for touching space no capture view saw, or
    for its path (which may cross such space), and the capture has not looked yet. Low
    coverage of T* alone lists next-best views (coverage.statement) but does not look:
    on PhotoBench's smoke missions, looking for coverage alone cost a second world model
    and, detected again on more views, lost the named object in 2 of 12. The views are
    coverage.next_best_views, at most `solve.coverage.next_best_views` (`photoagent
    capture RUN --more` takes them; `photoagent run` does so itself, and the handheld
    driver's guidance asks the person for them)."""
    looked = sum(len(m["taken"]) for m in capture.model_extra.get("more") or [])
    why = []
    refused = asked.verdict is not None and not asked.verdict.ok
    if refused and _UNSEEN in asked.verdict.reason:
        why.append("the worded view's arm pose touches space the capture did not see")
    elif refused and asked.verdict.check == "path":
        why.append("no path to the worded view was found, and it may cross space the "
                   "capture did not see")
    views = len(coverage.get("next_best_views") or [])
    needed = bool(enabled and why and views and not looked)
    if needed:
        statement = ("look first: " + "; ".join(why) + f"; take the {views} next-best views "
                     "(`photoagent capture RUN --more`), then solve again")
    elif not why:
        statement = "nothing to look at first"
    elif looked:
        statement = f"looked already ({looked} views); solved on what they showed"
    else:
        statement = "not looking: " + ("solve.look_first is false" if not enabled
                                       else "no next-best view was found")
    return {"enabled": enabled, "needed": needed, "why": why, "views": views if needed else 0,
            "looked": looked, "statement": statement}


class _Trust:
    """The coverage of solve's options (config `solve.coverage`), each pose scored once,
    and its record in solve.json."""

    def __init__(self, model: Any, capture: CaptureArtifact, world: ReconstructArtifact,
                 views: Any, inputs: StageInputs, cc: dict[str, Any], K: Intrinsics) -> None:
        from photoagent.views import coverage_map

        self.conf, self.K = cc, K
        self.enabled, self.min_share = cc["enabled"], cc["min_share"]
        self.scored: dict[bytes, Any] = {}  # by the pose's bytes
        if self.enabled:
            self.map, self.depth_source = coverage_map(model, capture, world, views, inputs,
                                                       cc)

    def coverage(self, T: np.ndarray) -> Any:
        """The Coverage of the view T_world_cam [4, 4] with the reference camera."""
        key = np.asarray(T, dtype=float).tobytes()
        if key not in self.scored:
            self.scored[key] = self.map.score(T, self.K)
        return self.scored[key]

    def record(self, T0: np.ndarray, T_star: np.ndarray, change: str, frame: Any,
               output_dir: Path, toward: np.ndarray,
               allowed: Callable[[np.ndarray], bool] | None) -> dict[str, Any]:
        """solve.json's `coverage`: T0's and T*'s, whether T* lies inside covered space
        and, where not, the next-best views toward what the view `toward` (T*, or the
        worded view T0 where the robot could not take it) did not see, each one
        `allowed` (None: any) accepts; coverage.png
        (T*'s figure) and, when T0 is not T*, coverage_T0.png. Coverage never moves the
        worded view: it says where to look (solve.look_first)."""
        from photoagent.world.coverage import coverage_figure, next_best_views

        if not self.enabled:
            return {"enabled": False}
        at_star = self.coverage(T_star)
        at_T0 = self.coverage(T0)
        met = at_star.share >= self.min_share
        record: dict[str, Any] = {
            "enabled": True, "min_share": self.min_share, "min_views": self.map.min_views,
            "depth": self.depth_source, "views": len(self.map.views),
            "T0": at_T0.to_json(self.min_share), "T_star": at_star.to_json(self.min_share),
            "change": change, "met_inside_covered_space": met,
            "figure": f"{FOLDER}/coverage.png",
        }
        write_rgb(output_dir / "coverage.png", coverage_figure(at_star))
        if at_T0 is not at_star:
            write_rgb(output_dir / "coverage_T0.png", coverage_figure(at_T0))
            record["figure_T0"] = f"{FOLDER}/coverage_T0.png"
        record["statement"] = (
            f"met inside covered space: {at_star.share:.0%} of T*'s frame was seen by at "
            f"least {self.map.min_views} capture views ({change})" if met else
            f"T* ({change}) has {at_star.share:.0%} of its frame seen by at least "
            f"{self.map.min_views} capture views, below {self.min_share:.0%}: the world "
            "model's render there is partly a guess. Capture the next-best views "
            "(`photoagent capture RUN --more`) and solve again.")
        looking = self.coverage(toward)
        record["next_best_views"] = [] if looking.share >= self.min_share else [
            v.to_json() for v in next_best_views(self.map, looking, frame.point, frame.psi,
                                                 self.min_share, self.conf["next_best_views"],
                                                 allowed)]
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
    config_sections=("robot", "camera", "arm", "execute"),
))
