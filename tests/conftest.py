"""Shared fixtures: every sim scene captured, reconstructed (a tiny world model) and
detected once per test session, twice over:

- `sensed_scenes`, what users run: the default sensor model and pose errors, the
  learned (truth-free) detector. The end-to-end tests of solve, reflect and execute
  start here.
- `scenes`, the stages in isolation: ideal sensing and true poses, the simulator's
  labels (`detect.backend=sim`, recorded as an oracle). A test that takes it says why:
  it tests one stage's own guarantees apart from what perception and the sensor get
  wrong (tests/test_sensor.py, test_motion.py and test_learned_perception.py test
  those)."""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    # Two workers on two cores: one thread each, and threads that sleep rather than spin
    # while they wait (a spinning OpenMP thread on a shared core made training 7x slower).
    # Set before anything loads torch or the kernel's OpenMP runtime, which read them once.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import multiprocessing  # noqa: E402
import shutil  # noqa: E402
from collections.abc import Callable  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import pytest  # noqa: E402
from filelock import FileLock  # noqa: E402

from photoagent.artifacts import DetectionsArtifact  # noqa: E402
from photoagent.config import load_config  # noqa: E402
from photoagent.rundir import RunSpec, load_artifact, save_run_spec  # noqa: E402
from photoagent.sim.scene import scene_names  # noqa: E402
from stages.registry import get_stage, run_stage  # noqa: E402

TINY_WORLD = ["reconstruct.max_side=80", "reconstruct.iterations=2",
              "reconstruct.densify.from=100"]
# Exact sensing: the shared runs test each stage apart from what the sensor and the
# robot's pose belief get wrong (tests/test_sensor.py and test_motion.py test those, and
# `photoagent bench` measures the whole pipeline with them on).
EXACT = ["capture.sensor=ideal", "robot.pose_errors.enabled=false"]
# The simulator's labels, named explicitly (detections record oracle: true): the tests of
# the stages after detect start from known objects, apart from what perception gets wrong.
ORACLE = ["detect.backend=sim"]


def detected_run(run: Path, spec: RunSpec, overrides: list[str] = (), exact: bool = True,
                 oracle: bool = True) -> DetectionsArtifact:
    """capture, reconstruct (a tiny world model) and detect. `exact`: ideal sensing and
    true poses, else the default config's; `oracle`: a sim scene is detected by the
    simulator's labels, else by the default (learned) detector."""
    save_run_spec(run, spec)
    labels = ORACLE if oracle and spec.scene is not None else []
    sensing = EXACT if exact else []
    config = load_config(cli_overrides=TINY_WORLD + sensing + labels + list(overrides))
    for stage in ("capture", "reconstruct", "detect"):
        run_stage(get_stage(stage), run, config)
    return load_artifact(run, DetectionsArtifact)


def worker_pool() -> ProcessPoolExecutor:
    """Two workers (the machine's two cores), each a fresh interpreter: a forked child of
    a process that has run torch's OpenMP threads can deadlock in them."""
    return ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"))


def shared_runs(tmp_path_factory, name: str, make: Callable[[Path, RunSpec], Any]
                ) -> dict[str, Path]:
    """Every sim scene's run made by `make` once per session, in a folder `name`. Under
    pytest-xdist (`make test` runs two workers) the first worker to ask makes them and
    the other waits for them and reads the same folder, rather than making them again."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    shared = tmp_path_factory.getbasetemp().parent if worker else tmp_path_factory.getbasetemp()
    root = shared / name
    runs = {scene: root / scene for scene in scene_names()}
    with FileLock(str(root) + ".lock"):
        if not (root / "done").exists():
            shutil.rmtree(root, ignore_errors=True)  # a worker stopped while making them
            root.mkdir(parents=True)
            with worker_pool() as pool:
                list(pool.map(make, runs.values(), [RunSpec(scene=s) for s in runs]))
            (root / "done").touch()
    return runs


@pytest.fixture(scope="session")
def scenes(tmp_path_factory) -> dict[str, Path]:
    return shared_runs(tmp_path_factory, "scenes", detected_run)


def sensed_run(run: Path, spec: RunSpec) -> DetectionsArtifact:
    """detected_run as a user's run does it: the default sensor model, pose errors and
    learned perception."""
    return detected_run(run, spec, exact=False, oracle=False)


@pytest.fixture(scope="session")
def sensed_scenes(tmp_path_factory) -> dict[str, Path]:
    return shared_runs(tmp_path_factory, "sensed", sensed_run)
