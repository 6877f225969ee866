"""Stages register themselves here; the runner applies the run-directory contract to them.

A stage module `stages/<name>.py` (dashes become underscores) calls `register(Stage(...))`
at import time with its artifact type, the artifacts it reads, the run.yaml fields it
reads, the config sections it uses and its `main(conf, inputs, output_dir)` function
(the hloc shape). The runner takes the stage's lock, skips it when its artifact is up to
date (its inputs, config and code unchanged: the code is the stage module and every
module of ours it imports, photoagent/code_digest.py), otherwise runs `main` into a fresh
folder that replaces the stage folder only when the artifact has been written. Stage
modules import heavy packages (torch, pybullet, open3d) inside `main`, so `photoagent
--help` stays instant.
"""

from __future__ import annotations

import importlib
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from photoagent.artifacts import PIPELINE_ARTIFACTS
from photoagent.code_digest import code_digest
from photoagent.config import load_config
from photoagent.errors import CorruptOutput, InputError, NotImplementedStage
from photoagent.rundir import (
    STAGE_LOG,
    Artifact,
    StageInputs,
    atomic_write_text,
    load_artifact,
    load_run_spec,
    output_digests,
    software_versions,
    stage_lock,
    staged_folder,
)
from photoagent.stagelog import stage_log

PIPELINE: tuple[str, ...] = tuple(PIPELINE_ARTIFACTS)

StageMain = Callable[[dict[str, Any], StageInputs, Path], Artifact]


@dataclass(frozen=True)
class Stage:
    name: str
    summary: str  # one line, shown by --help
    artifact: type[Artifact]
    inputs: tuple[type[Artifact], ...]  # artifacts it reads; the Makefile mirrors these
    main: StageMain  # main(conf, inputs, output_dir) -> artifact without the common fields
    run_fields: tuple[str, ...] = ()  # run.yaml fields it reads
    config_sections: tuple[str, ...] = ()  # config sections besides its own
    # Stage-specific command-line flags, each a shorthand for one config key:
    # {"--import": "reconstruct.import_ply"} makes `--import X` mean `-o reconstruct.import_ply=X`.
    flags: tuple[tuple[str, str], ...] = ()
    # Flags without a value: {"--yes": "execute.confirmed"} makes `--yes` mean
    # `-o execute.confirmed=true`.
    switches: tuple[tuple[str, str], ...] = ()
    # Sub-folders written for the judge (capture's truth/ of a sim run): not part of the
    # agent's record, so not hashed; only detect's `sim` oracle reads them.
    judge_only: tuple[str, ...] = ()


_REGISTRY: dict[str, Stage] = {}


def register(stage: Stage) -> Stage:
    if stage.name not in PIPELINE:
        raise ValueError(f"unknown stage {stage.name!r}; the pipeline is {PIPELINE}")
    if stage.artifact is not PIPELINE_ARTIFACTS[stage.name]:
        raise ValueError(f"stage {stage.name!r} must write {PIPELINE_ARTIFACTS[stage.name]}")
    _REGISTRY[stage.name] = stage
    return stage


def get_stage(name: str) -> Stage:
    """The registered stage, importing its module; NotImplementedStage when it is not built."""
    if name not in _REGISTRY:
        module = f"stages.{name.replace('-', '_')}"
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
        if name not in _REGISTRY:
            raise NotImplementedStage(f"stage '{name}' is not implemented yet")
    return _REGISTRY[name]


def is_implemented(name: str) -> bool:
    try:
        get_stage(name)
    except NotImplementedStage:
        return False
    return True


def effective_config(stage: Stage, config: dict[str, Any]) -> dict[str, Any]:
    """The part of the configuration a stage uses; recorded in its artifact."""
    sections = (stage.name, *stage.config_sections)
    return {section: config.get(section, {}) for section in sections}


def stage_config(
    run_dir: Path, config_file: Path | None, cli_overrides: list[str]
) -> dict[str, Any]:
    """The effective configuration for a run: defaults, --config, run.yaml, then -o."""
    return load_config(config_file, load_run_spec(run_dir).overrides, cli_overrides)


def stage_code(stage: Stage) -> str:
    """The digest of the code the stage runs: its module and all of ours it imports."""
    return code_digest(stage.main.__module__)


class CodeChanged(InputError):
    """The artifact was made by other code than the stage's now."""


def out_of_date(stage: Stage, run_dir: Path, config: dict[str, Any],
                check_code: bool = True) -> InputError | None:
    """Why the stage must run: its artifact is missing, invalid, stale, one of its files is
    corrupt (CorruptOutput), it was made with another config, or (with `check_code`) by
    other code (CodeChanged); None when up to date."""
    try:
        artifact = load_artifact(run_dir, stage.artifact)
    except InputError as e:
        return e
    if artifact.config != effective_config(stage, config):
        return InputError(f"{run_dir / stage.artifact.FILE}: made with another config")
    if check_code and artifact.code != stage_code(stage):
        return CodeChanged(f"{run_dir / stage.artifact.FILE}: made by other code (stages/"
                           f"{stage.main.__module__.rpartition('.')[2]}.py or a module it "
                           "imports changed since)")
    return None


def run_stage(stage: Stage, run_dir: Path, config: dict[str, Any], force: bool = False,
              on_rerun: Callable[[str], None] | None = None, check_code: bool = True) -> bool:
    """Run one stage under the contract; returns False when it was up to date and skipped.
    `on_rerun` hears which file of the previous run is corrupt or was made by other code,
    before it is remade. A run
    directory that cannot be written still answers when the stage is up to date. Without
    `check_code`, an artifact made by other code counts as up to date."""
    if not force and not _writable(run_dir):
        reason = out_of_date(stage, run_dir, config, check_code)
        if reason is None:
            return False
        raise InputError(f"{run_dir}: cannot be written, and stage '{stage.name}' must run "
                         f"({reason})")
    with stage_lock(run_dir, stage.name):
        artifact_path = run_dir / stage.artifact.FILE
        reason = None if force else out_of_date(stage, run_dir, config, check_code)
        if not force and reason is None:
            artifact_path.touch()  # so Make sees the target as newer than its inputs
            return False
        if isinstance(reason, CorruptOutput | CodeChanged) and on_rerun is not None:
            on_rerun(str(reason))
        inputs = StageInputs(run_dir)
        for upstream in stage.inputs:
            inputs.artifact(upstream)
        for field in stage.run_fields:
            inputs.run_field(field)
        conf = effective_config(stage, config)
        started = datetime.now(UTC)
        t0 = time.perf_counter()
        with staged_folder(run_dir, stage.name) as output_dir:
            with stage_log(output_dir / STAGE_LOG):
                artifact = stage.main(conf, inputs, output_dir)
            artifact = artifact.model_copy(
                update={
                    "inputs": dict(sorted(inputs.digests.items())),
                    "outputs": output_digests(output_dir, stage.artifact.FILE,
                                              stage.judge_only),
                    "config": conf,
                    "versions": software_versions(),
                    "code": stage_code(stage),
                    "started": started.isoformat(timespec="seconds"),
                    "seconds": round(time.perf_counter() - t0, 3),
                }
            )
            atomic_write_text(output_dir / Path(stage.artifact.FILE).name, artifact.to_json())
        return True


def _writable(run_dir: Path) -> bool:
    """Whether this process can create files in the run directory (a new one counts);
    tried, since the mode bits tell neither of a read-only mount nor of root."""
    if not run_dir.exists():
        return True
    try:
        with tempfile.TemporaryFile(dir=run_dir):
            return True
    except OSError:
        return False
