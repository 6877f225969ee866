"""The benchmark's judge: every method's pose of a finished run, measured on the ground
truth (photoagent/sim/evaluate.py) and held to the job's checks.

It imports nothing of the agent (photoagent/reasoning, photoagent/perception; a test
enforces this): it reads what the run wrote and the simulator's truth. Methods:

- `baseline`: the first captured view, no physical step;
- `solve`: the analytical pose alone, judged as if the arm reached it exactly (1 step);
- `solve+reflect`: where the camera really was for the photo; its steps are the motions
  execute.json counts (`moves`: the first, replans, corrections, and the views
  capture --more took); `solve` counts those views too (capture.json `more`: to search
  for a named thing, to look first);
- `direct-6dof`, `direct-6dof+reflection`: the LMM loops' final poses, where they ran;
- `oracle-reach`, `oracle-free` (missions only): dense searches over poses judged by
  truth (oracle.py), the upper bounds of this robot (the poses execute would take in the
  true world, photoagent/bench/reach.py) and of a flying camera; each moves once.

Run as `python -m photoagent.bench.judge OUT KEY`: the job's run record
(OUT/pending/KEY.json) completed with the judgement goes to OUT/evals/KEY.json.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.bench.plan import DIRECT_METHODS, METHODS, ROOT, Job, load_definitions
from photoagent.errors import InputError

# The oracles' results, shared by every results folder of this checkout (upper_bounds).
ORACLE_CACHE = ROOT / "runs" / ".oracles"


def judge_job(out: Path, key: str) -> None:
    from photoagent.rundir import atomic_write_text

    record = json.loads((out / "pending" / f"{key}.json").read_text())
    job = Job(**record["job"])
    run = out / "runs" / key
    started = time.perf_counter()
    if job.kind == "mission" and record["exit_code"] != 0:
        # a run that stopped is still judged on the poses it made (a refused motion
        # leaves solve's); the methods it did not reach fail with the run's error
        record["reason"] = f"the run failed: {_last_error(record.get('error', ''))}"
        if (run / "capture" / "capture.json").exists():
            record.update(evaluate_run(run, job, out))
            for result in record["methods"].values():
                if result.get("no_pose"):
                    result["reason"] = record["reason"]
    elif record["exit_code"] == 0:
        record.update(evaluate_run(run, job, out))
    from photoagent.sim.evaluate import JUDGE

    record["judge"], record["judge_seconds"] = JUDGE, round(time.perf_counter() - started, 2)
    atomic_write_text(out / "evals" / f"{key}.json", json.dumps(record, indent=1))


def evaluate_run(run: Path, job: Job, out: Path) -> dict[str, Any]:
    """The ground truth of each method's pose: the task's or mission's checks, or the
    scenario's composition metrics."""
    from photoagent.artifacts import (
        CaptureArtifact,
        DetectionsArtifact,
        ExecuteArtifact,
        IntentArtifact,
        SolveArtifact,
    )
    from photoagent.rundir import load_artifact
    from photoagent.sim.evaluate import evaluate_pose, judge_checks, true_cameras
    from photoagent.sim.scene import load_scene

    capture = load_artifact(run, CaptureArtifact)
    cameras = true_cameras(run, json.loads((run / capture.truth).read_text()))
    K = cameras.lens
    reference = cameras.views[capture.reference_view or 0]
    scene = load_scene(capture.scene, capture.seed)
    poses = {"baseline": cameras.views[0]}
    steps = {"baseline": 0}
    # The views the robot took to search and to look before solving are steps too.
    looked = sum(len(m["taken"]) for m in capture.model_extra.get("more") or [])
    solved, executed = _current(run, SolveArtifact), _current(run, ExecuteArtifact)
    if solved is not None:
        poses["solve"] = np.array(solved.T_star)
        steps["solve"] = 1 + looked
    if executed is not None:
        if executed.T_reached is None or cameras.executed is None:
            raise InputError(f"{run}: execute made no photo to judge")
        poses["solve+reflect"] = cameras.executed
        steps["solve+reflect"] = executed.moves  # the looking views included
    elif job.kind != "mission":
        raise InputError(f"{run}: execute made no photo to judge")
    for method in DIRECT_METHODS:
        path = out / "direct" / f"{job.key}.{method}.json"
        if path.exists():
            result = json.loads(path.read_text())
            poses[method] = np.array(result["final_T_world_cam_true"])
            steps[method] = result["steps"]
    truth = {m: evaluate_pose(scene, T, K, reference)["objects"] for m, T in poses.items()}
    base = truth["baseline"]
    perception = None
    if (run / DetectionsArtifact.FILE).exists():
        detections = load_artifact(run, DetectionsArtifact)
        perception = "oracle" if detections.oracle else detections.backend
    if job.kind == "scenario":
        intent = load_artifact(run, IntentArtifact)
        subject = scene.subject
        target = (intent.g.u, intent.g.v), intent.criteria.target_fill
        judged = out / "judged" / f"{job.key}.json"
        return {"perception": perception, "subject": subject,
                "instruction": intent.instruction,
                "baseline": composition(base, subject, *target),
                "final": composition(truth["solve+reflect"], subject, *target),
                "judged": json.loads(judged.read_text()) if judged.exists() else None}
    if job.kind == "task":
        checks = load_definitions()["tasks"][job.name]["checks"]
    else:
        checks = json.loads((out / "missions" / f"{job.key}.json").read_text())["checks"]
    methods = {m: {"checks": judge_checks(checks, objects), "steps": steps[m]}
               for m, objects in truth.items()}
    if job.kind == "task":
        return {"perception": perception, "methods": methods}
    found, kept = upper_bounds(run, capture, scene, checks, K, reference)
    for method, search in found.items():
        methods[method] = {"checks": search["checks"], "steps": 1,
                           **{k: search[k] for k in ("rendered", "candidates", "refused",
                                                     "T_world_cam", "from") if k in search}}
    for result in methods.values():
        result["reason"] = failure_reason(result["checks"])
    for method in METHODS:
        if method not in methods:  # the run stopped before this method's pose
            methods[method] = {"checks": {}, "steps": 0, "frame": None, "no_pose": True,
                               "reason": "no pose: the run stopped before it"}
    subject = checks[0][1]  # the instruction's first named object, A
    for m, objects in truth.items():
        o = objects[subject]
        methods[m]["frame"] = {"placement_error": _placement(checks, objects),
                               "occluded": round(o["occluded_frac"], 4),
                               "cropped": 0.0 if o["whole_in_frame"] else 1.0}
    return {"perception": perception, "methods": methods,
            "oracles": "kept" if kept else "searched"}


def upper_bounds(run: Path, capture: Any, scene: Any, checks: list[list[str]], K: Any,
                 reference: np.ndarray, cache: Path | None = ORACLE_CACHE
                 ) -> tuple[dict[str, dict[str, Any]], bool]:
    """The oracle searches of one mission: `oracle-reach` (from where the run's robot
    stood after its capture, with the run's robot and safety config) and `oracle-free`.
    A pose oracle-reach found is one a flying camera can take too, so the free search
    only runs where oracle-reach found none, or found one outside the free one's room;
    where the free search then finds none, oracle-reach's pose bounds it. Also returns
    whether they were read from the cache.

    They depend on the mission and the robot, not on what the agent planned, so they are
    kept in `cache`, named by the sha256 of all they read (the scene, the checks, the
    lens, the reference view, the robot's start and configuration, the judge and the
    source of the code that searches and checks reach): another agent's sweep of the
    same missions reuses them, and a change to any of these searches again."""
    from photoagent import memo
    from photoagent.bench.oracle import in_free_space, oracle_search
    from photoagent.bench.reach import RobotStart, TrueReach
    from photoagent.rundir import atomic_write_text
    from photoagent.sim.evaluate import JUDGE

    config, start = _robot_config(run), RobotStart.of_run(run, capture)
    key = memo.digest(JUDGE, scene.model_dump(mode="json"), checks, repr(K), reference,
                      start.base, start.joints,
                      {k: config[k] for k in ("robot", "execute")}, _oracle_source())
    kept = None if cache is None else cache / f"{key[:32]}.json"
    if kept is not None and kept.exists():
        try:
            return json.loads(kept.read_text()), True
        except json.JSONDecodeError:
            pass  # cut short: search again
    with TrueReach(scene, config, start) as reach:
        reached = oracle_search(scene, checks, K, reference, reach)
    reused = {**reached, "from": "oracle-reach"}
    if reached["found"] and in_free_space(scene, np.array(reached["T_world_cam"])):
        found = {"oracle-reach": reached, "oracle-free": reused}
    else:
        free = oracle_search(scene, checks, K, reference)
        found = {"oracle-reach": reached,
                 "oracle-free": free if free["found"] or not reached["found"] else reused}
    if kept is not None:
        kept.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(kept, json.dumps(found))
    return found, False


def _oracle_source() -> str:
    """sha256 of the code an oracle's result follows from: the searches, the robot they
    reach with (its kinematics, planner and safety checks) and the simulator."""
    from photoagent import memo

    package = Path(__file__).resolve().parents[1]
    files = [package / "bench" / "oracle.py", package / "bench" / "reach.py",
             *sorted((package / "sim").glob("*.py")), *sorted((package / "robots").glob("*.py"))]
    return memo.digest(*[f.read_bytes().hex() for f in files])


def _robot_config(run: Path) -> dict[str, Any]:
    """The `robot` and `execute` sections execute ran with (its artifact records them);
    before execute ran, the run's own configuration (defaults and run.yaml)."""
    from photoagent.artifacts import ExecuteArtifact
    from photoagent.config import load_config
    from photoagent.rundir import load_run_spec

    try:
        recorded = json.loads((run / ExecuteArtifact.FILE).read_text())["config"]
        return {"robot": recorded["robot"], "execute": recorded["execute"]}
    except (FileNotFoundError, KeyError, json.JSONDecodeError):
        return load_config(run_overrides=load_run_spec(run).overrides)


def failure_reason(checks: dict[str, bool]) -> str | None:
    """The checks that failed, in words; None when all passed."""
    failed = [name for name, ok in checks.items() if not ok]
    if not checks:
        return "not judged"
    return None if not failed else "failed: " + ", ".join(failed)


def _placement(checks: list[list[str]], objects: dict[str, Any]) -> float | None:
    """How far (normalised) the first placed object's centre is from where its check
    wants it: 0 inside its region, else the distance to it; None with no placement. (A
    figure's whole visible box, as `center` measures it outside close-ups.)"""
    from photoagent.sim.evaluate import REGIONS

    for kind, label, *rest in checks:
        if kind in ("center", "region"):
            u0, v0, u1, v1 = REGIONS["center" if kind == "center" else rest[0]]
            uv = objects[label]["center_uv"]
            if uv is None:
                return math.sqrt(2)
            du = max(u0 - uv[0], 0.0, uv[0] - u1)
            dv = max(v0 - uv[1], 0.0, uv[1] - v1)
            return round(math.hypot(du, dv), 4)
    return None


def _current(run: Path, cls: type) -> Any:
    """The run's artifact of `cls`, or None when it is missing or stale: made before the
    capture changed (a run that looked first and then stopped) it is not the run's answer."""
    from photoagent.errors import StaleArtifact
    from photoagent.rundir import load_artifact

    if not (run / cls.FILE).exists():
        return None
    try:
        return load_artifact(run, cls)
    except StaleArtifact:
        return None


def _last_error(log: str) -> str:
    lines = [line.strip() for line in log.splitlines() if line.strip()]
    errors = [line for line in lines if "error" in line.lower()]
    return (errors or lines or ["no log"])[-1][:200]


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


if __name__ == "__main__":  # python -m photoagent.bench.judge OUT KEY
    judge_job(Path(sys.argv[1]), sys.argv[2])
