"""Running a suite's jobs: each one `photoagent run` process, then its judge's process
(python -m photoagent.bench.judge), which writes OUT/evals/<key>.json.

Executors: `local` runs `-j N` jobs at once on this machine; `ray` sends each job to a
Ray cluster (`ray.init(address=...)`; no address starts one on this machine), whose
workers must see the same OUT folder and repository (a shared file system). Either way
a rerun skips the jobs an evaluation closes (`finished`) and tries the others again, so
an interrupted sweep loses only the jobs in flight.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from photoagent.artifacts import PIPELINE_ARTIFACTS
from photoagent.bench.plan import DIRECT_METHODS, ROOT, Job
from photoagent.code_digest import package_digest
from photoagent.errors import InputError

EXECUTORS = ("local", "ray")


def run_jobs(jobs: list[Job], out: Path, parallel: int, overrides: list[str],
             progress: Callable[[], None] | None = None, executor: str = "local",
             address: str | None = None) -> None:
    """Each unfinished job's run and evaluation, `parallel` at a time (local) or as the
    Ray cluster schedules them, each worker given the machine's cores / `parallel`."""
    todo = unfinished(jobs, out)
    threads = max(1, (os.cpu_count() or 1) // max(parallel, 1))
    done = progress or (lambda: None)
    if executor == "local":
        with ThreadPoolExecutor(max(parallel, 1)) as pool:
            for _ in pool.map(lambda j: run_job(j, out, overrides, threads), todo):
                done()
    elif executor == "ray":
        _run_on_ray(todo, out, overrides, threads, address, done)
    else:
        raise InputError(f"--executor {executor!r}: expected one of {', '.join(EXECUTORS)}")


def unfinished(jobs: list[Job], out: Path) -> list[Job]:
    """The jobs whose evaluation in `out` does not close them (`finished`): a rerun's."""
    return [j for j in jobs if not finished(out / "evals" / f"{j.key}.json")]


def _run_on_ray(jobs: list[Job], out: Path, overrides: list[str], threads: int,
                address: str | None, done: Callable[[], None]) -> None:
    try:
        import ray
    except ImportError:
        raise InputError("--executor ray: the ray package is not installed "
                         "(pip install ray)") from None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        # a job asks for the threads it runs with, never more than the cluster has
        cpus = min(threads, int(ray.cluster_resources().get("CPU", 1)))
        remote = ray.remote(num_cpus=cpus)(run_job)
        pending = [remote.remote(j, out, overrides, threads) for j in jobs]
        while pending:
            ready, pending = ray.wait(pending)
            ray.get(ready)  # a worker's exception ends the sweep here, with its traceback
            done()
    finally:
        if started_here:
            ray.shutdown()


# the run's part of an evaluation
_RUN_RECORD = ("job", "exit_code", "peak_memory_mb", "seconds", "error", "code")


def rejudge(jobs: list[Job], out: Path, parallel: int,
            progress: Callable[[], None] | None = None) -> None:
    """Judge the finished runs of `jobs` again with the judge as it is now (after a change
    to the judge, or where it failed): each evaluation's run record goes back to
    OUT/pending and its judge's process writes the evaluation anew. The runs themselves
    are not touched."""
    from photoagent.rundir import atomic_write_text

    done = progress or (lambda: None)

    def again(job: Job) -> None:
        record = json.loads((out / "evals" / f"{job.key}.json").read_text())
        pending = out / "pending" / f"{job.key}.json"
        pending.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(pending, json.dumps({k: record[k] for k in _RUN_RECORD
                                               if k in record}, indent=1))
        with open(out / "logs" / f"{job.key}.log", "a") as f:
            judged = subprocess.run([sys.executable, "-m", "photoagent.bench.judge", str(out),
                                     job.key], stdout=f, stderr=subprocess.STDOUT, cwd=ROOT,
                                    check=False)
        if judged.returncode != 0:
            raise InputError(f"{out / 'logs' / f'{job.key}.log'}: the judge failed on "
                             f"{job.key} (exit {judged.returncode})")
        pending.unlink(missing_ok=True)
        done()

    def judged_before(job: Job) -> bool:  # finished, or run and then the judge failed
        path = out / "evals" / f"{job.key}.json"
        return finished(path) or (path.exists() and "judge_error" in json.loads(path.read_text()))

    todo = [j for j in jobs if judged_before(j)]
    with ThreadPoolExecutor(max(parallel, 1)) as pool:
        list(pool.map(again, todo))


def finished(path: Path) -> bool:
    """Whether an evaluation closes its job: its run succeeded, or (a mission) the run
    stopped with an error of the pipeline's and what it made was judged; an agent that
    refuses a motion fails the mission, and running it again would only repeat that."""
    try:
        record = json.loads(path.read_text())
        if "judge_error" in record:
            return False
        return record["exit_code"] == 0 or (record["job"]["kind"] == "mission"
                                            and record["exit_code"] > 0 and "methods" in record)
    except (FileNotFoundError, KeyError, json.JSONDecodeError):
        return False


def run_job(job: Job, out: Path, overrides: list[str], threads: int) -> None:
    """One job: its run, the LMM workers where an LMM is configured, and its judge."""
    from photoagent.bench.lmm import lmm_configured
    from photoagent.rundir import atomic_write_text

    run = out / "runs" / job.key
    log = out / "logs" / f"{job.key}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    command = [sys.executable, "-m", "stages.cli", "run", str(run), "--scene", job.scene,
               "--seed", str(job.seed), *(a for o in overrides for a in ("-o", o))]
    if job.kind == "mission":
        mission = json.loads((out / "missions" / f"{job.name}.json").read_text())
        command += ["--instruction", mission["instruction"]]
    # OpenMP threads that sleep while they wait: a run shares the cores with the other
    # jobs and their judges, and a spinning thread descheduled beside them made training
    # several times slower (the user's own setting wins)
    env = {"OMP_WAIT_POLICY": "PASSIVE", **os.environ, "OMP_NUM_THREADS": str(threads)}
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
                              "seconds": _stage_seconds(run),
                              # the agent's code that ran it (tables refuse to mix codes)
                              "code": package_digest("stages")}
    if code == 0 and lmm_configured(overrides):
        def worker(*args: str) -> None:  # an LMM worker, logged with the run
            with open(log, "a") as f:
                subprocess.run([sys.executable, "-m", "photoagent.bench.lmm", *args,
                                *overrides], stdout=f, stderr=subprocess.STDOUT, env=env,
                               cwd=ROOT, check=False)

        if job.kind == "scenario":
            worker("judge", str(run), str(out / "judged" / f"{job.key}.json"))
        for method in DIRECT_METHODS if job.kind != "scenario" else ():
            worker("direct", str(run), str(out / "direct" / f"{job.key}.{method}.json"),
                   *(["--reflection"] if method.endswith("reflection") else []))
    if code != 0:
        record["error"] = log.read_text()[-2000:]
    pending = out / "pending" / f"{job.key}.json"  # the run's record, for the judge
    pending.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(pending, json.dumps(record, indent=1))
    with open(log, "a") as f:  # the judge in its own process: pybullet holds the GIL
        judged = subprocess.run([sys.executable, "-m", "photoagent.bench.judge", str(out),
                                 job.key], stdout=f, stderr=subprocess.STDOUT, env=env,
                                cwd=ROOT, check=False)
    if judged.returncode != 0:
        # the run's own exit code stays: --rejudge or a rerun judges it again
        record["judge_error"] = log.read_text()[-2000:]
        atomic_write_text(out / "evals" / f"{job.key}.json", json.dumps(record, indent=1))
    pending.unlink(missing_ok=True)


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
