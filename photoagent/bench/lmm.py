"""The LMM's parts of the benchmark, run as workers of a job (python -m
photoagent.bench.lmm direct|judge RUN OUT_FILE [overrides]) where an LMM is configured:
the Direct-6-DoF loops from a finished sim run, and the pairwise instruction-adherence
judge of the scenarios.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict


def lmm_configured(overrides: list[str]) -> bool:
    """An LMM server is named (lmm.base_url, $OPENAI_BASE_URL) or its key is set."""
    from photoagent.config import load_config

    conf = load_config(cli_overrides=overrides)["lmm"]
    return bool(conf["base_url"] or os.environ.get("OPENAI_BASE_URL")
                or os.environ.get(conf["api_key_env"] or ""))


def run_direct(run: Path, out_file: Path, reflection: bool, overrides: list[str]) -> None:
    """The Direct-6-DoF loop on a finished sim run: the sim arm from where the capture
    left it, the last captured photo as the first observation; the moves and the final
    pose to out_file."""
    from photoagent.artifacts import CaptureArtifact, DetectionsArtifact
    from photoagent.config import load_config
    from photoagent.images import read_rgb
    from photoagent.reasoning.direct_pose import direct_6dof
    from photoagent.reasoning.lmm import LMM
    from photoagent.robots import open_robot
    from photoagent.robots.safety import Limits, SceneClearance, check_motion, execute
    from photoagent.rundir import atomic_write_text, load_artifact, load_run_spec
    from photoagent.views import sim_arm_start
    from photoagent.world.gaussians import read_points

    spec = load_run_spec(run)
    config = load_config(None, spec.overrides, overrides)
    capture = load_artifact(run, CaptureArtifact)
    objects = [{"id": o.id, "label": o.label, "center_world": o.center_world,
                "size": o.extent} for o in load_artifact(run, DetectionsArtifact).objects]
    points = read_points(run / "reconstruct/points.ply")
    robot = open_robot("sim", config, sim_arm_start(capture, run), run / "reconstruct/points.ply")
    limits = Limits.from_config(config["execute"]["safety"])
    lmm = LMM(config["lmm"], out_file.with_suffix("").with_name(out_file.stem + "-lmm"))
    with robot:
        clearance = SceneClearance(points, robot.T_flange_cam, str(run / "reconstruct/points.ply"))
        moves = direct_6dof(
            lmm, spec.instruction or "", objects, robot,
            lambda T: execute(robot, check_motion(robot, T, limits, clearance)),
            read_rgb(run / capture.frames[-1].rgb), reflection)
        final, really = robot.camera_pose(), robot.true_camera_pose()
    atomic_write_text(out_file, json.dumps({
        "reflection": reflection, "steps": sum(m.executed for m in moves),
        "final_T_world_cam": final.tolist(), "final_T_world_cam_true": really.tolist(),
        "moves": [{"T_world_cam": m.T_world_cam.tolist(), "executed": m.executed,
                   "note": m.note} for m in moves]}, indent=1))


class Verdict(BaseModel):
    model_config = ConfigDict(extra="forbid")

    better: Literal["A", "B", "tie"]
    explanation: str


def judge_pair(run: Path, out_file: Path, overrides: list[str]) -> None:
    """Instruction adherence, baseline view vs final photo, judged by the configured LMM
    (photos shown in an order set by the run's name, against position bias)."""
    import hashlib

    from photoagent.artifacts import CaptureArtifact, ExecuteArtifact
    from photoagent.config import load_config
    from photoagent.reasoning.lmm import LMM
    from photoagent.reasoning.lmm_planner import load_prompt
    from photoagent.rundir import atomic_write_text, load_artifact, load_run_spec

    spec = load_run_spec(run)
    config = load_config(None, spec.overrides, overrides)
    baseline = (run / load_artifact(run, CaptureArtifact).frames[0].rgb).read_bytes()
    final = (run / load_artifact(run, ExecuteArtifact).photo).read_bytes()
    final_first = hashlib.sha256(run.name.encode()).digest()[0] % 2 == 1
    system, user, _ = load_prompt("compare.v1")
    lmm = LMM(config["lmm"], out_file.with_name(out_file.stem + "-lmm"))
    answer, _ = lmm.ask("compare", system, user.format(instruction=spec.instruction or ""),
                        [final, baseline] if final_first else [baseline, final], Verdict)
    wins = {"tie": 0.5, "A": 1.0 if final_first else 0.0, "B": 0.0 if final_first else 1.0}
    atomic_write_text(out_file, json.dumps({
        "final_is": "A" if final_first else "B", "better": answer.better,
        "final_wins": wins[answer.better], "explanation": answer.explanation}, indent=1))


if __name__ == "__main__":  # python -m photoagent.bench.lmm direct|judge RUN OUT_FILE ...
    import argparse

    parser = argparse.ArgumentParser(prog="python -m photoagent.bench.lmm")
    parser.add_argument("command", choices=["direct", "judge"])
    parser.add_argument("run", type=Path)
    parser.add_argument("out_file", type=Path)
    parser.add_argument("--reflection", action="store_true")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    if args.command == "direct":
        run_direct(args.run, args.out_file, args.reflection, args.overrides)
    else:
        judge_pair(args.run, args.out_file, args.overrides)
