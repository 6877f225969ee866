"""The run-directory contract (DESIGN.md §2): schema-versioned JSON artifacts that record
the sha256 of every input and of every file the stage wrote, atomic writes, refusal of
missing / corrupt / foreign / stale inputs with a one-line message, per-stage locks and
stage folders replaced atomically.

A run directory holds `run.yaml` and one folder per stage; an artifact's `inputs` map
either a file path relative to the run directory, or `run.yaml#field` for one field of
run.yaml, to the sha256 it had when the artifact was made.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import platform
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, ClassVar, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from photoagent.config import read_yaml
from photoagent.errors import (
    CorruptOutput,
    InputError,
    PhotoAgentError,
    StageBusy,
    StaleArtifact,
    validation_message,
)

RUN_SPEC = "run.yaml"
CACHE = ".cache"  # what several stages compute alike, kept once (photoagent/memo.py)
_A = TypeVar("_A", bound="Artifact")


# ------------------------------------------------------------------ atomic writes


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write to a temporary file in the same folder, fsync, then rename over `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp's 0600 would hide artifacts from the rest of the lab
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


_DIGESTS: dict[tuple[str, int, int, int], str] = {}


def sha256_file(path: Path) -> str:
    """The file's sha256; remembered for the process while its inode, size and mtime stay,
    since one command checks the same inputs up the chain several times."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    if key not in _DIGESTS:
        digest = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
        _DIGESTS[key] = digest.hexdigest()
    return _DIGESTS[key]


STAGE_LOG = "log.txt"  # in a stage's folder: what it and its libraries logged (stagelog.py)


def output_digests(folder: Path, artifact_name: str, judge_only: tuple[str, ...] = ()
                   ) -> dict[str, str]:
    """sha256 of every file in a stage's output `folder` but its artifact, its log (no
    stage reads it, and its times differ every run) and the sub-folders `judge_only` (the
    simulator's truth, which no stage of the agent reads), keyed by the path it will have
    once the folder is the stage's (`<stage>/...`)."""
    stage = Path(artifact_name).parent
    kept = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if p.is_file() and rel not in (Path(Path(artifact_name).name), Path(STAGE_LOG)) \
                and rel.parts[0] not in judge_only:
            kept[str(stage / rel)] = sha256_file(p)
    return kept


# --------------------------------------------------------------------- run.yaml


class RunSpec(BaseModel):
    """run.yaml: what this run is about. Stages hash only the fields they read."""

    model_config = ConfigDict(extra="forbid")

    instruction: Annotated[str, Field(pattern=r"\S")] | None = None  # says something
    scene: str | None = None  # a scene name in data/scenes/ or a path to a scene YAML
    source: str | None = None  # capture source when not simulated: folder, realsense, opencv
    seed: int = 0
    overrides: list[str] = Field(default_factory=list)  # `section.key=value`, as with -o
    # A follow-up of an earlier run (`photoagent refine`): its words, read relative to that
    # run's photo (refine/previous.json), instead of planning `instruction` afresh.
    refine: Annotated[str, Field(pattern=r"\S")] | None = None


def load_run_spec(run_dir: Path) -> RunSpec:
    path = run_dir / RUN_SPEC
    if not path.exists():
        raise InputError(
            f"{path}: missing; create it with `photoagent init {run_dir} --scene NAME`"
        )
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping, got {type(data).__name__}")
    try:
        return RunSpec.model_validate(data)
    except ValidationError as e:
        raise InputError(f"{path}: {_first_error(e)}") from None


def save_run_spec(run_dir: Path, spec: RunSpec) -> None:
    text = yaml.safe_dump(spec.model_dump(exclude_defaults=True), sort_keys=False)
    atomic_write_text(run_dir / RUN_SPEC, text)


# ---------------------------------------------------------------------- artifacts


class Artifact(BaseModel):
    """Base of every stage's JSON artifact. Subclasses set STAGE, FILE and VERSION and
    declare the fields of DESIGN.md §2; the runner fills the common fields below."""

    model_config = ConfigDict(extra="allow", populate_by_name=True, allow_inf_nan=False)

    STAGE: ClassVar[str]  # the stage that makes this artifact
    FILE: ClassVar[str]  # its path relative to the run directory
    VERSION: ClassVar[int]
    _registry: ClassVar[dict[str, type[Artifact]]] = {}

    schema_id: str = Field("", alias="schema")
    inputs: dict[str, str] = Field(default_factory=dict)  # input -> sha256
    outputs: dict[str, str] = Field(default_factory=dict)  # file the stage wrote -> sha256
    config: dict[str, Any] = Field(default_factory=dict)  # the stage's effective config
    versions: dict[str, str] = Field(default_factory=dict)
    # sha256 of the code the stage ran (photoagent/code_digest.py); "" from before it was
    # recorded, which counts as other code
    code: str = ""
    started: str = ""  # ISO 8601, UTC
    seconds: float = 0.0

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "FILE" in cls.__dict__:
            Artifact._registry[cls.FILE] = cls

    @classmethod
    def schema_name(cls) -> str:
        return f"photoagent.{cls.STAGE}/{cls.VERSION}"

    @classmethod
    def for_file(cls, rel_path: str) -> type[Artifact] | None:
        """The artifact type stored at `rel_path`, if it is one."""
        return cls._registry.get(rel_path)

    def key_figure(self) -> str:
        """The one figure `photoagent status` shows for this artifact."""
        return ""

    def to_json(self) -> str:
        data = self.model_dump(mode="json", by_alias=True)
        data["schema"] = self.schema_name()
        return json.dumps(data, indent=2) + "\n"


def input_digest(run_dir: Path, key: str) -> str | None:
    """Current sha256 of an input key (a file, or `run.yaml#field`); None when it is gone."""
    file_part, _, field = key.partition("#")
    path = run_dir / file_part
    if not path.exists():
        return None
    if not field:
        return sha256_file(path)
    value = (read_yaml(path) or {}).get(field)
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()


def rerun_hint(stage: str, run_dir: Path) -> str:
    return f"made by stage '{stage}': run `photoagent {stage} {run_dir}`"


def load_artifact(run_dir: Path, cls: type[_A], check_inputs: bool = True) -> _A:
    """Read and validate one artifact, refusing it when it is missing, corrupt, of another
    schema version or (with `check_inputs`) stale: an input, or an input's input, changed
    since it was made."""
    path = run_dir / cls.FILE
    hint = rerun_hint(cls.STAGE, run_dir)
    if not path.exists():
        raise InputError(f"{path}: missing; {hint}")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: corrupt JSON ({e}); {hint}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object; {hint}")
    found = data.get("schema")
    if found != cls.schema_name():
        raise InputError(
            f"{path}: field 'schema' is {found!r}, expected '{cls.schema_name()}'; {hint}"
        )
    try:
        artifact = cls.model_validate(data)
    except ValidationError as e:
        raise InputError(f"{path}: {_first_error(e)}; {hint}") from None
    if not check_inputs:
        return artifact
    verify_outputs(run_dir, artifact)
    # Upstream first: a file edited behind the stage that wrote it is reported there.
    for key in artifact.inputs:
        upstream = Artifact.for_file(key)
        if upstream is not None:
            try:
                load_artifact(run_dir, upstream)
            except InputError as e:
                raise StaleArtifact(f"{path}: stale, upstream {e}") from None
    for key, recorded in artifact.inputs.items():
        current = input_digest(run_dir, key)
        if current != recorded:
            change = "is gone" if current is None else "changed"
            raise StaleArtifact(f"{path}: stale, its input {key} {change} since; {hint}")
    return artifact


def verify_outputs(run_dir: Path, artifact: Artifact) -> None:
    """CorruptOutput naming the first file the artifact's stage wrote that is gone or no
    longer has the sha256 recorded when it was written."""
    redo = f"redo it with `photoagent {artifact.STAGE} {run_dir} --force`"
    for rel_path, recorded in artifact.outputs.items():
        path = run_dir / rel_path
        if not path.is_file():
            raise CorruptOutput(f"{path}: missing, though {artifact.FILE} records it; {redo}")
        if sha256_file(path) != recorded:
            raise CorruptOutput(f"{path}: corrupt (its sha256 differs from the one "
                                f"{artifact.FILE} recorded when it was written); {redo}")


def _first_error(e: ValidationError) -> str:
    err = e.errors()[0]
    field = ".".join(str(p) for p in err["loc"]) or "(top level)"
    return validation_message(err, f"field '{field}'")


class StageInputs:
    """What a stage reads, recorded with its sha256 so the artifact can tell when it is stale."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = run_dir
        self.digests: dict[str, str] = {}
        self._loaded: dict[str, Artifact] = {}

    def artifact(self, cls: type[_A]) -> _A:
        """A validated, fresh input artifact (read and checked once per stage run)."""
        if cls.FILE not in self._loaded:
            self._loaded[cls.FILE] = load_artifact(self.run_dir, cls)
            self.digests[cls.FILE] = sha256_file(self.run_dir / cls.FILE)
        return self._loaded[cls.FILE]  # type: ignore[return-value]

    def file(self, rel_path: str) -> Path:
        """A non-JSON input (an image, a PLY) made by an earlier stage."""
        path = self.run_dir / rel_path
        if not path.exists():
            maker = rel_path.split("/", 1)[0]
            raise InputError(f"{path}: missing; {rerun_hint(maker, self.run_dir)}")
        self.digests[rel_path] = sha256_file(path)
        return path

    @property
    def cache(self) -> Path:
        """The run's cache folder (photoagent/memo.py): not an input, never hashed."""
        return self.run_dir / CACHE

    def run_field(self, name: str) -> Any:
        """One field of run.yaml."""
        value = getattr(load_run_spec(self.run_dir), name)
        digest = input_digest(self.run_dir, f"{RUN_SPEC}#{name}")
        assert digest is not None  # load_run_spec has just read the file
        self.digests[f"{RUN_SPEC}#{name}"] = digest
        return value


def software_versions() -> dict[str, str]:
    """Versions of Python and of the heavy packages this process has imported."""
    from photoagent import __version__

    versions = {"photoagent": __version__, "python": platform.python_version()}
    for name in ("numpy", "torch", "cv2", "pycolmap", "open3d", "pybullet", "openai"):
        module = sys.modules.get(name)
        if module is not None:
            versions[name] = str(getattr(module, "__version__", "unknown"))
    rasterizer = sys.modules.get("photoagent.world.rasterize")
    if rasterizer is not None:  # which build of the CPU kernel rendered
        versions["raster_kernel"] = rasterizer.kernel_variant()
    return versions


# ------------------------------------------------------------ locks and stage folders


@contextlib.contextmanager
def stage_lock(run_dir: Path, stage: str) -> Iterator[None]:
    """Hold an exclusive lock on one stage of one run directory, or refuse at once."""
    run_dir.mkdir(parents=True, exist_ok=True)
    lock_path = run_dir / f".{stage}.lock"
    with open(lock_path, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise StageBusy(
                f"{lock_path}: stage '{stage}' of {run_dir} is running in pid {holder}"
            ) from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@contextlib.contextmanager
def staged_folder(run_dir: Path, stage: str) -> Iterator[Path]:
    """Yield an empty folder for a stage's outputs; on success it replaces the stage's
    folder. On any error (or Ctrl-C) the previous folder stays as it was and the attempt's
    files (LMM records, say) are kept in `.<stage>.failed`, where an error's message that
    named them now points; on a full disk they are removed instead (the error's note says
    so). Call inside `stage_lock`."""
    final = run_dir / stage
    partial = run_dir / f".{stage}.partial"
    previous = run_dir / f".{stage}.previous"
    failed = run_dir / f".{stage}.failed"
    if previous.exists() and not final.exists():  # a swap was cut between its two renames
        previous.rename(final)
    shutil.rmtree(partial, ignore_errors=True)
    shutil.rmtree(previous, ignore_errors=True)
    partial.mkdir(parents=True)
    try:
        yield partial
    except BaseException as e:
        shutil.rmtree(failed, ignore_errors=True)
        if isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT):
            # Kept, the attempt's files would hold the space the next attempt needs.
            shutil.rmtree(partial, ignore_errors=True)
            e.add_note(f"the attempt's files were removed to free the space, not kept in "
                       f"{failed}")
            raise
        partial.rename(failed)
        if isinstance(e, PhotoAgentError) and e.args:
            e.args = (str(e.args[0]).replace(str(partial), str(failed)), *e.args[1:])
        raise
    if final.exists():
        final.rename(previous)
    partial.rename(final)
    shutil.rmtree(previous, ignore_errors=True)
