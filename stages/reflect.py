"""reflect: Algorithm 1 (Sec. III-D) in the world model. From solve's T*, each iteration
renders the seven single-axis perturbations of x* (each re-servoed to (u*, v*)), and views
around the occluder where x*'s render shows the subject more than a quarter hidden, skips
those the arm cannot take (solve.arm), scores the rest with the critic (`reflect.critic`:
`offline`, the composition critic of photoagent/reasoning/critic.py; `lmm`, the model of
config `lmm` with the critic prompt; `replay`, its records), moves to the best,
and stops when the gain is below epsilon or after K iterations. The best candidate is
T* only when it scores `reflect.margin` above solve's T*, stays in covered space and keeps
each requirement solve's view meets (the subject whole, where asked, the required objects
in frame); else solve's T* stands (reflect.json `gate`: each candidate's decision and why).
Each candidate's coverage (`solve.coverage`, photoagent/world/coverage.py) is recorded; one
less covered than both `min_share` and solve's T* is chosen only when no covered candidate
was scored. The arm's checks are execute's (photoagent/robots/feasibility.py): the target
for every candidate, and the path for the chosen one (the next when it has none). Writes
reflect.json, candidates/*.png, sheet.png and coverage.png (T*'s coverage)."""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import (
    CaptureArtifact,
    DetectionsArtifact,
    IntentArtifact,
    ReconstructArtifact,
    ReflectArtifact,
    SolveArtifact,
)
from photoagent.errors import Unreachable
from photoagent.rundir import StageInputs
from stages.registry import Stage, register

FOLDER = "reflect"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> ReflectArtifact:
    from photoagent.geometry import pose_to_spherical
    from photoagent.images import write_rgb
    from photoagent.reasoning import critic
    from photoagent.reasoning.refine import view_bounds
    from photoagent.reasoning.reflect import (
        GATE_CHECKS,
        Scored,
        Skipped,
        WorldModelEvaluation,
        choose,
        reflect,
        view_key,
    )
    from photoagent.reasoning.solver import intent_frame
    from photoagent.robots import driver_name, open_robot
    from photoagent.robots.feasibility import Feasibility
    from photoagent.views import capture_views, sim_arm_start
    from photoagent.world.gaussians import read_points
    from photoagent.world.model import WorldModel

    rc = conf["reflect"]
    capture = inputs.artifact(CaptureArtifact)
    world = inputs.artifact(ReconstructArtifact)
    detections = inputs.artifact(DetectionsArtifact)
    intent = inputs.artifact(IntentArtifact)
    solved = inputs.artifact(SolveArtifact)
    views = capture_views(capture, world)
    frame = intent_frame(intent, detections, views.poses[detections.view],
                         inputs.run_dir / IntentArtifact.FILE)
    model = WorldModel.load(inputs, world)
    K = views.intrinsics.scaled(*model.resolution)
    scene = critic.scene_of(detections, intent, K, model.gaussians, frame)
    lmm_critic = None
    if rc["critic"] != "offline":
        from photoagent.reasoning.lmm import LMM
        from photoagent.reasoning.lmm_critic import LMMCritic

        replay = (Path(rc["replay_from"] or inputs.run_dir / FOLDER / "lmm")
                  if rc["critic"] == "replay" else None)
        lmm_critic = LMMCritic(LMM(conf["lmm"], output_dir / "lmm", replay), rc["prompt"],
                               intent.instruction, intent.anchor,
                               intent.criteria.model_dump())
    candidates = output_dir / "candidates"
    candidates.mkdir()

    def save_candidate(rgb: np.ndarray) -> str:
        name = f"{len(list(candidates.iterdir())):02d}.png"
        write_rgb(candidates / name, rgb)
        return f"{FOLDER}/candidates/{name}"

    t0 = time.perf_counter()
    cc = conf["solve"]["coverage"]
    cmap = None
    if cc["enabled"]:
        from photoagent.views import coverage_map

        cmap = coverage_map(model, capture, world, views, inputs, cc)[0]
    sim_start = sim_arm_start(capture, inputs.run_dir)
    arm = driver_name(conf["solve"]["arm"], sim_start is not None, "solve.arm")
    points_file = inputs.file(world.points)
    with (open_robot(arm, conf, sim_start, points_file, inputs.cache)
          if arm is not None else contextlib.nullcontext()) as robot:
        feasibility = None
        if robot is not None:
            feasibility = Feasibility.from_config(robot, conf, read_points(points_file),
                                                  str(points_file))
            solution = (solved.model_extra.get("reachability") or {}).get("ik")
            if solution:  # solve's IK and path for its T*, checked again first (cheap: the
                # path is known), so no failed plan nearby keeps reflect from solve's view
                robot.seed_ik(np.array(solved.T_star), solution)
                feasibility.motion(np.array(solved.T_star))
        # Reflection keeps to space as covered as solve's T* (or min_share): it does not
        # wander into what the capture saw less, nor give up the worded view for coverage.
        min_coverage = cc["min_share"]
        if cmap is not None:
            min_coverage = min(min_coverage, cmap.score(np.array(solved.T_star),
                                                        views.intrinsics).share - 0.01)
        evaluate = WorldModelEvaluation(
            frame=frame, placement=(intent.g.u, intent.g.v), intrinsics=views.intrinsics,
            servo=conf["solve"]["servo"], model=model, render_intrinsics=K, scene=scene,
            save_image=save_candidate, feasibility=feasibility, lmm_critic=lmm_critic,
            coverage=None if cmap is None else (
                lambda T: cmap.score(T, views.intrinsics).share),
            min_coverage=min_coverage, bounds=view_bounds(intent.view_bounds))
        x0 = pose_to_spherical(np.array(solved.T_star), frame.point, frame.psi)
        evaluate.posed[view_key(x0)] = np.array(solved.T_star)
        result = reflect(x0, evaluate, rc["K"], rc["epsilon"], rc["delta_rho_fraction"],
                         math.radians(rc["delta_theta_deg"]), math.radians(rc["delta_phi_deg"]))
        first = result.iterations[0].candidates[0]  # solve's T*, scored (or Skipped)
        best, decisions = choose(result, first, rc["margin"],
                                 None if feasibility is None else feasibility.motion)
        validation = None if feasibility is None or best is None else (
            feasibility.motion(best.extra["T"]).solution())
    refused = [d for d in decisions if d.outcome == "refused" and d.check not in GATE_CHECKS]
    if best is None:
        why = (refused or decisions)[0].reason  # the arm's reason, not the gate's
        raise Unreachable(f"reflect: the {arm} arm has no path to any of the "
                          f"{len(decisions)} candidates scored; the first: {why}")
    seconds = time.perf_counter() - t0
    _write_sheet(output_dir / "sheet.png", result)
    iterations = []
    for it in result.iterations:
        scored = [c for c in it.candidates if isinstance(c, Scored)]
        iterations.append({
            "candidates": [{"x": c.x.to_json(), "score": c.score, "explanation": c.explanation,
                            "image": c.extra["image"], "change": change,
                            "T_world_cam": c.extra["T"].tolist(),
                            "terms": c.extra["terms"], "coverage": _share(c),
                            "covered": c.covered}
                           for c, change in zip(it.candidates, it.changes, strict=True)
                           if isinstance(c, Scored)],
            "best": next((j for j, c in enumerate(scored) if c is it.candidates[it.best]), -1)
            if it.best >= 0 else -1,
            "skipped": [{"x": c.x.to_json(), "change": change, "reason": c.reason}
                        for c, change in zip(it.candidates, it.changes, strict=True)
                        if isinstance(c, Skipped)],
        })
    change_of = {id(c): change for it in result.iterations
                 for c, change in zip(it.candidates, it.changes, strict=True)}
    coverage: dict[str, Any] = {"enabled": False}
    if cmap is not None:
        from photoagent.world.coverage import coverage_figure

        at_star = cmap.score(best.extra["T"], views.intrinsics)
        write_rgb(output_dir / "coverage.png", coverage_figure(at_star))
        every = [c for it in result.iterations for c in it.candidates if isinstance(c, Scored)]
        coverage = {"enabled": True, "T_star": at_star.to_json(cc["min_share"]),
                    "covered_from": round(min_coverage, 4),
                    "figure": f"{FOLDER}/coverage.png",
                    "uncovered_candidates": sum(not c.covered for c in every),
                    "met_inside_covered_space": best.covered}
    return ReflectArtifact(
        iterations=iterations, x_star=best.x.to_json(), T_star=best.extra["T"].tolist(),
        chosen={"image": best.extra["image"], "score": best.score,
                "explanation": best.explanation},
        validation=validation,
        refused=[{"change": change_of[id(d.candidate)], "x": d.candidate.x.to_json(),
                  "score": d.candidate.score, "check": d.check, "reason": d.reason}
                 for d in refused],
        gate={"margin": rc["margin"],
              "solve_score": first.score if isinstance(first, Scored) else None,
              "kept_solve": best is first,
              "decisions": [{"change": change_of[id(d.candidate)],
                             "image": d.candidate.extra["image"],
                             "score": d.candidate.score, "outcome": d.outcome,
                             "check": d.check, "reason": d.reason} for d in decisions]},
        initial_score=first.score if isinstance(first, Scored) else None,
        critic_measures=critic.measured_by(scene),
        stopped=result.stopped, critic=rc["critic"], sheet=f"{FOLDER}/sheet.png",
        reflect_seconds=round(seconds, 3), render_seconds=round(evaluate.render_seconds, 3),
        render_share=round(evaluate.render_seconds / max(seconds, 1e-9), 3),
        coverage=coverage,
    )


def _share(c: Any) -> float | None:
    share = c.extra["coverage"]
    return None if share is None else round(share, 4)


def _write_sheet(path: Path, result) -> None:
    """One row per iteration: its candidates with their scores, the best outlined."""
    import cv2

    from photoagent.images import write_rgb
    from photoagent.reasoning.reflect import Scored
    from photoagent.report import contact_sheet

    tiles = []
    blank = np.full_like(result.best.extra["rgb"], 235)
    # Views around an occluder make an iteration longer than seven.
    columns = max(len(it.candidates) for it in result.iterations)
    for it in result.iterations:
        for i, (c, change) in enumerate(zip(it.candidates, it.changes, strict=True)):
            if isinstance(c, Scored):
                rgb = c.extra["rgb"].copy()
                if i == it.best:
                    cv2.rectangle(rgb, (0, 0), (rgb.shape[1] - 1, rgb.shape[0] - 1),
                                  (255, 40, 40), max(3, rgb.shape[1] // 60))
                tiles.append((f"{change}  {c.score:.2f}"
                              + ("" if c.covered else "  uncovered"), rgb))
            else:
                tiles.append(("skipped: unreachable", blank))
        tiles += [("", blank)] * (columns - len(it.candidates))  # each iteration a row
    write_rgb(path, contact_sheet(tiles, columns=columns, tile_width=200))


STAGE = register(Stage(
    name="reflect",
    summary="Algorithm 1: render, critique and refine the pose in the world model.",
    artifact=ReflectArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact, DetectionsArtifact, IntentArtifact,
            SolveArtifact),
    main=main,
    config_sections=("solve", "robot", "camera", "arm", "lmm", "execute"),
))
