"""photoagent bench: the paper's evaluation (Sec. IV) on the simulated scenes, judged by
the ground truth.

- Tasks (Table I, spatial reasoning): each task's scene over many seeds; every method is
  judged by the checks of data/benchmarks/agent.yaml. Methods with the offline backend:
  `baseline` (the first captured view, no physical step), `solve` (the analytical pose
  alone) and `solve+reflect` (the pose executed by the arm, the photo taken): one
  physical step each (one executed pose and one new observation; reflection inside the
  world model is not a step).
- Scenarios (proxies for the aesthetic table): the eight scenes of tab:scenarios with
  their own instructions; ground-truth composition metrics of the subject (the scene's
  `subject`) in the baseline view and in the final photo.

Every (task or scenario, seed) is one run directory made by its own `photoagent run`
process, so `-j N` runs N at once and a rerun skips finished runs; `--shard K/M` takes
every M-th job, for spreading a sweep over machines, and `--collect` only gathers the
evaluations in `evals/` into the tables.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from photoagent.artifacts import PIPELINE_ARTIFACTS
from photoagent.errors import InputError

ROOT = Path(__file__).resolve().parents[1]  # the repository: the workers run from it
DEFINITIONS = ROOT / "data" / "benchmarks" / "agent.yaml"
METHODS = ("baseline", "solve", "solve+reflect")
DIRECT_METHODS = ("direct-6dof", "direct-6dof+reflection")  # with an LMM configured
STEPS = {"baseline": 0, "solve": 1, "solve+reflect": 1}  # physical steps a method takes


@dataclass(frozen=True)
class Job:
    kind: str  # "task" or "scenario"
    name: str  # easy, medium, hard, or a scenario's scene
    scene: str
    seed: int

    @property
    def key(self) -> str:
        return f"{self.name}-s{self.seed:02d}"


def load_definitions(path: Path = DEFINITIONS) -> dict[str, Any]:
    import yaml

    try:
        defs = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: benchmark definitions not found") from None
    for name, task in defs.get("tasks", {}).items():
        for field in ("scene", "checks"):
            if field not in task:
                raise InputError(f"{path}: tasks.{name}: missing field '{field}'")
    return defs


def plan_jobs(defs: dict[str, Any], tasks: list[str], seeds: int, scenarios: bool,
              shard: tuple[int, int] = (0, 1)) -> list[Job]:
    unknown = [t for t in tasks if t not in defs["tasks"]]
    if unknown:
        raise InputError(f"--tasks: unknown {', '.join(unknown)}; expected some of "
                         f"{', '.join(defs['tasks'])}")
    jobs = [Job("task", t, defs["tasks"][t]["scene"], s) for t in tasks for s in range(seeds)]
    if scenarios:
        jobs += [Job("scenario", s, s, int(defs.get("scenario_seed", 0)))
                 for s in defs["scenarios"]]
    k, m = shard
    return jobs[k::m]


# ------------------------------------------------------------------------ running


def run_jobs(jobs: list[Job], out: Path, parallel: int, overrides: list[str],
             progress=None) -> None:
    """Each job's run and evaluation, `parallel` processes at a time; finished ones
    (evaluated after a run that succeeded) are skipped, failed ones are tried again."""
    todo = [j for j in jobs if not _finished(out / "evals" / f"{j.key}.json")]
    threads = max(1, (os.cpu_count() or 1) // max(parallel, 1))
    with ThreadPoolExecutor(max(parallel, 1)) as pool:
        for _ in pool.map(lambda j: _run_job(j, out, overrides, threads), todo):
            if progress:
                progress()


def _finished(path: Path) -> bool:
    try:
        return json.loads(path.read_text())["exit_code"] == 0
    except (FileNotFoundError, KeyError, json.JSONDecodeError):
        return False


def _run_job(job: Job, out: Path, overrides: list[str], threads: int) -> None:
    from photoagent.rundir import atomic_write_text

    run = out / "runs" / job.key
    log = out / "logs" / f"{job.key}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    command = [sys.executable, "-m", "stages.cli", "run", str(run), "--scene", job.scene,
               "--seed", str(job.seed), *(a for o in overrides for a in ("-o", o))]
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    started = time.time()
    with open(log, "w") as f:
        process = subprocess.Popen(command, stdout=f, stderr=subprocess.STDOUT, env=env,
                                   cwd=ROOT)
        _, status, usage = os.wait4(process.pid, 0)
    code = os.waitstatus_to_exitcode(status)
    record: dict[str, Any] = {"job": job.__dict__, "exit_code": code,
                              # only a run this process made whole measured a run's peak
                              "peak_memory_mb": round(usage.ru_maxrss / 1024, 1)
                              if code == 0 and _made_since(run, started) else None,
                              "seconds": _stage_seconds(run)}
    if code == 0 and lmm_configured(overrides):
        def worker(*args: str) -> None:  # an LMM worker of this module, logged with the run
            with open(log, "a") as f:
                subprocess.run([sys.executable, "-m", "photoagent.bench", *args, *overrides],
                               stdout=f, stderr=subprocess.STDOUT, env=env, cwd=ROOT,
                               check=False)

        if job.kind == "scenario":
            worker("judge", str(run), str(out / "judged" / f"{job.key}.json"))
        for method in DIRECT_METHODS if job.kind == "task" else ():
            worker("direct", str(run), str(out / "direct" / f"{job.key}.{method}.json"),
                   *(["--reflection"] if method.endswith("reflection") else []))
    if code == 0:
        record.update(evaluate_run(run, job, load_definitions(), out / "direct"))
    else:
        record["error"] = log.read_text()[-2000:]
    atomic_write_text(out / "evals" / f"{job.key}.json", json.dumps(record, indent=1))


def _made_since(run: Path, t: float) -> bool:
    """Whether every stage of the run started at or after time `t` (none was skipped)."""
    from datetime import datetime

    try:
        return all(datetime.fromisoformat(json.loads((run / cls.FILE).read_text())["started"])
                   .timestamp() >= t - 1.0 for cls in PIPELINE_ARTIFACTS.values())
    except (FileNotFoundError, KeyError, ValueError):
        return False


def _stage_seconds(run: Path) -> dict[str, float]:
    seconds = {}
    for stage, cls in PIPELINE_ARTIFACTS.items():
        try:
            seconds[stage] = json.loads((run / cls.FILE).read_text())["seconds"]
        except (FileNotFoundError, KeyError, json.JSONDecodeError):
            continue
    return seconds


# --------------------------------------------------------------------- evaluation


def evaluate_run(run: Path, job: Job, defs: dict[str, Any], direct: Path | None = None
                 ) -> dict[str, Any]:
    """The ground truth of each method's pose: the task's checks or the scenario's
    composition metrics. The Direct-6-DoF results in `direct` are judged too."""
    from photoagent.artifacts import (
        CaptureArtifact,
        DetectionsArtifact,
        ExecuteArtifact,
        IntentArtifact,
        SolveArtifact,
    )
    from photoagent.rundir import load_artifact
    from photoagent.sim.evaluate import check, evaluate_pose, true_cameras
    from photoagent.sim.scene import load_scene

    capture = load_artifact(run, CaptureArtifact)
    cameras = true_cameras(run, json.loads((run / capture.truth).read_text()))
    K = cameras.lens
    reference = cameras.views[capture.reference_view or 0]
    scene = load_scene(capture.scene, capture.seed)
    intent = load_artifact(run, IntentArtifact)
    if load_artifact(run, ExecuteArtifact).T_reached is None or cameras.executed is None:
        raise InputError(f"{run}: execute made no photo to judge")
    # `solve` is the analytical pose as if executed perfectly; the others where the
    # camera really was.
    poses = {"baseline": cameras.views[0],
             "solve": load_artifact(run, SolveArtifact).T_star,
             "solve+reflect": cameras.executed}
    steps = dict(STEPS)
    for method in DIRECT_METHODS if direct is not None else ():
        path = direct / f"{job.key}.{method}.json"
        if path.exists():
            result = json.loads(path.read_text())
            poses[method], steps[method] = result["final_T_world_cam_true"], result["steps"]
    truth = {m: evaluate_pose(scene, np.array(T), K, reference)["objects"]
             for m, T in poses.items()}
    base = truth["baseline"]
    perception = _perception(load_artifact(run, DetectionsArtifact))
    if job.kind == "task":
        checks = defs["tasks"][job.name]["checks"]
        methods = {m: {"checks": {" ".join(c): check(c[0], objects[c[1]], base[c[1]], *c[2:])
                                  for c in checks},
                       "steps": steps[m]}
                   for m, objects in truth.items()}
        return {"perception": perception, "methods": methods}
    subject = scene.subject
    target = (intent.g.u, intent.g.v), intent.criteria.target_fill
    judged = direct.parent / "judged" / f"{job.key}.json" if direct is not None else None
    return {"perception": perception, "subject": subject, "instruction": intent.instruction,
            "baseline": composition(base, subject, *target),
            "final": composition(truth["solve+reflect"], subject, *target),
            "judged": json.loads(judged.read_text()) if judged and judged.exists() else None}


def _perception(detections: Any) -> str:
    """What the agent saw with: `oracle` (the simulator's labels, an ablation) or the
    name of the detector that worked from pixels."""
    return "oracle" if detections.oracle else detections.backend


def composition(objects: dict[str, Any], subject: str, target_uv: tuple[float, float],
                target_fill: float) -> dict[str, float]:
    """Ground-truth composition of the subject in one view: placement error (distance of
    its centre from the target, normalised), scale error (|ln(span / target fill)|),
    cropped (1 when its silhouette is cut by the frame), occluded share, and other
    objects cut by the frame edge."""
    o = objects[subject]
    uv = o["center_uv"]
    placement = math.hypot(uv[0] - target_uv[0], uv[1] - target_uv[1]) if uv else math.sqrt(2)
    return {
        "placement_error": round(placement, 4),
        "scale_error": round(abs(math.log(max(o["span"], 1e-3) / target_fill)), 4),
        "cropped": 0.0 if o["whole_in_frame"] else 1.0,
        "occluded": round(o["occluded_frac"], 4),
        "distractors_cut": float(sum(1 for k, v in objects.items() if k != subject
                                     and v["area_frac"] > 0 and not v["whole_in_frame"])),
    }


# ------------------------------------------------------------------------ results


def collect(out: Path, defs: dict[str, Any]) -> dict[str, Any]:
    """results.json's content from every evaluation in out/evals."""
    evals = [json.loads(p.read_text()) for p in sorted((out / "evals").glob("*.json"))]
    tasks: dict[str, Any] = {}
    for name in defs["tasks"]:
        runs = [e for e in evals if e["job"]["kind"] == "task" and e["job"]["name"] == name]
        if not runs:
            continue
        tasks[name] = {}
        done = [e for e in runs if e["exit_code"] == 0]
        for method in [m for m in (*METHODS, *DIRECT_METHODS)
                       if any(m in e["methods"] for e in done) or m in METHODS]:
            ok = [e["exit_code"] == 0 and method in e["methods"]
                  and all(e["methods"][method]["checks"].values()) for e in runs]
            steps = [e["methods"][method]["steps"] for e in done if method in e["methods"]]
            steps = steps or [STEPS.get(method, 0)]
            tasks[name][method] = {
                "n": len(runs), "successes": int(sum(ok)),
                "success_rate": round(sum(ok) / len(runs), 4),
                "steps_mean": float(np.mean(steps)), "steps_std": float(np.std(steps)),
                "failed_runs": [e["job"]["seed"] for e in runs if e["exit_code"] != 0],
                "failed_checks": _failed_checks(runs, method)}
    scenarios = {e["job"]["name"]: {k: e.get(k) for k in ("subject", "instruction",
                                                          "baseline", "final", "judged")}
                 for e in evals if e["job"]["kind"] == "scenario" and e["exit_code"] == 0}
    verdicts = [s["judged"]["final_wins"] for s in scenarios.values() if s["judged"]]
    seconds: dict[str, list[float]] = {}
    for e in evals:
        for stage, s in e.get("seconds", {}).items():
            seconds.setdefault(stage, []).append(s)
    memory = [e["peak_memory_mb"] for e in evals if e["peak_memory_mb"] is not None]
    return {
        # every detector the runs used; `oracle` means the simulator's truth labelled them
        "perception": sorted({e["perception"] for e in evals if "perception" in e}),
        "tasks": tasks, "scenarios": scenarios,
        "timings": {s: {"mean": round(float(np.mean(v)), 3), "std": round(float(np.std(v)), 3)}
                    for s, v in seconds.items()},
        "peak_memory_mb": ({"mean": round(float(np.mean(memory)), 1),
                            "max": round(float(np.max(memory)), 1)} if memory else None),
        "runs": len(evals), "failed": [e["job"] for e in evals if e["exit_code"] != 0],
        "adherence_win_rate": (round(float(np.mean(verdicts)), 4) if verdicts else
                               "not run: needs an LMM backend (config lmm) as the judge"),
        "lmm_baselines": ("run with the configured LMM" if any(
            m in e.get("methods", {}) for e in evals for m in DIRECT_METHODS)
            else "not run: Direct-6-DoF needs an LMM backend (config lmm)"),
    }


def _failed_checks(runs: list[dict[str, Any]], method: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    for e in runs:
        if e["exit_code"] != 0:
            continue
        for name, ok in e["methods"].get(method, {}).get("checks", {}).items():
            if not ok:
                counts[name] = counts.get(name, 0) + 1
    return counts


def write_results(out: Path, results: dict[str, Any]) -> list[Path]:
    """results.json, results.md and the plots; their paths."""
    from photoagent.images import write_rgb
    from photoagent.report import bar_chart
    from photoagent.rundir import atomic_write_text

    atomic_write_text(out / "results.json", json.dumps(results, indent=1))
    atomic_write_text(out / "results.md", markdown(results))
    paths = [out / "results.json", out / "results.md"]
    if results["tasks"]:
        groups = [(task, [(m, r[m]["success_rate"]) for m in r])
                  for task, r in results["tasks"].items()]
        write_rgb(out / "success.png", bar_chart("success rate by task", groups, 1.0))
        paths.append(out / "success.png")
    if results["scenarios"]:
        for metric in ("placement_error", "scale_error"):
            groups = [(name, [("baseline", s["baseline"][metric]), ("final", s["final"][metric])])
                      for name, s in results["scenarios"].items()]
            top = max(v for _, bars in groups for _, v in bars) or 1.0
            write_rgb(out / f"scenarios_{metric}.png",
                      bar_chart(f"{metric.replace('_', ' ')} (lower is better)", groups, top))
            paths.append(out / f"scenarios_{metric}.png")
    return paths


def markdown(results: dict[str, Any]) -> str:
    lines = ["# PhotoAgent benchmark", "",
             "## Table I: spatial reasoning (ground truth)", "",
             f"Perception: {', '.join(results['perception']) or 'unknown'} (`oracle`: the "
             "simulator's labels and masks, an ablation).", "",
             "| task | method | success | rate | physical steps |",
             "| --- | --- | --- | --- | --- |"]
    for task, methods in results["tasks"].items():
        for method, r in methods.items():
            lines.append(f"| {task} | {method} | {r['successes']}/{r['n']} | "
                         f"{100 * r['success_rate']:.0f}% | {r['steps_mean']:.2f} "
                         f"+- {r['steps_std']:.2f} |")
    lines += ["", f"Direct-6-DoF baselines: {results['lmm_baselines']}.", "",
              "## Scenarios: composition of the subject, baseline view -> final photo", "",
              "| scenario | subject | placement error | scale error | cropped | occluded | "
              "objects cut |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, s in results["scenarios"].items():
        b, f = s["baseline"], s["final"]
        cells = " | ".join(f"{b[k]:.2f} -> {f[k]:.2f}" for k in
                           ("placement_error", "scale_error", "cropped", "occluded",
                            "distractors_cut"))
        lines.append(f"| {name} | {s['subject']} | {cells} |")
    lines += ["", "Instruction-adherence win rate of the final photo over the baseline "
              f"(another backend as the judge): {results['adherence_win_rate']}.",
              "", "## Timings (s a run) and memory", "", "| stage | mean | std |",
              "| --- | --- | --- |"]
    lines += [f"| {s} | {t['mean']:.2f} | {t['std']:.2f} |"
              for s, t in results["timings"].items()]
    if results["peak_memory_mb"]:
        m = results["peak_memory_mb"]
        lines += ["", f"Peak memory a run: {m['mean']:.0f} MB mean, {m['max']:.0f} MB max."]
    if results["failed"]:
        lines += ["", "Runs that failed: " + ", ".join(f"{j['name']} seed {j['seed']}"
                                                      for j in results["failed"])]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------- Direct-6-DoF (LMM)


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


if __name__ == "__main__":  # the LMM workers: python -m photoagent.bench direct|judge ...
    import argparse

    parser = argparse.ArgumentParser(prog="python -m photoagent.bench")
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
