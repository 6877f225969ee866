"""A run's run.yaml from the command line: made by a command that says what the run is
about, changed only where the command says so, and never silently rewritten by `init`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.rundir import RUN_SPEC, RunSpec, load_run_spec, save_run_spec
from stages.guard import err_console


def require_words(instruction: str | None) -> None:
    """An instruction given on the command line must hold a word (parse-intent holds one
    from any source to the same rule)."""
    if instruction is not None and not any(ch.isalnum() for ch in instruction):
        raise InputError("--instruction: empty, or no word in it; say what photo you want, "
                         "e.g. --instruction 'Give the teddy bear a close-up shot.'")


def update_run_spec(
    run_dir: Path,
    scene: str | None = None,
    source: str | None = None,
    instruction: str | None = None,
    seed: int | None = None,
    create_default: bool = False,
) -> RunSpec:
    """Create run.yaml or update the given fields; it is rewritten only when it changes, so
    Make does not see it as newer for nothing. A new run is made only when the command says
    what it is about (a scene, a source or an instruction) or, with `create_default`
    (`photoagent init`), as the embedded default (config `run:`); a new sim run without an
    instruction gets its scene's. An empty instruction is an error."""
    require_words(instruction)
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"{run_dir}: is a file, expected a run directory")
    if scene is not None:
        from photoagent.sim.scene import scene_path

        scene_path(scene)  # a scene that does not exist is refused now, not at capture
    if source is not None:
        from photoagent.sources import check_source

        check_source(source)
    given = {
        k: v
        for k, v in dict(scene=scene, source=source, instruction=instruction, seed=seed).items()
        if v is not None
    }
    if (run_dir / RUN_SPEC).exists():
        spec = load_run_spec(run_dir)
        updated = spec.model_copy(update=given)
    else:
        if not (create_default or scene or source or instruction):
            raise InputError(
                f"{run_dir}: no such run ({run_dir / RUN_SPEC} does not exist); create it with "
                f"`photoagent init {run_dir}` (the embedded default) or give --scene, "
                "--source or --instruction")
        spec = None
        base: dict[str, Any] = {}
        if scene is None and source is None:
            base = dict(load_config()["run"])
        elif scene is not None and instruction is None:
            from photoagent.sim.scene import load_scene

            base = {"instruction": load_scene(scene).instruction}  # the scene's own
        updated = RunSpec.model_validate({**base, **given})
    if updated != spec:
        run_dir.mkdir(parents=True, exist_ok=True)
        save_run_spec(run_dir, updated)
    return updated


def keep_earlier_spec(run: Path, given: dict[str, Any], force: bool) -> None:
    """Before `init` changes an existing run's fields: refuse without `force` (every
    stage would go stale, the earlier instruction lost), else copy run.yaml to the first
    free run.yaml.N."""
    import shutil

    spec = load_run_spec(run)
    changed = [k for k, v in given.items() if v is not None and getattr(spec, k) != v]
    if not changed:
        return
    if not force:
        raise InputError(f"{run / RUN_SPEC}: the run exists; init would change its "
                         f"{', '.join(changed)} and make its stages stale: give --force "
                         "(the earlier run.yaml is kept as run.yaml.N) or a new run directory")
    n = 1
    while (run / f"{RUN_SPEC}.{n}").exists():
        n += 1
    shutil.copy2(run / RUN_SPEC, run / f"{RUN_SPEC}.{n}")
    err_console.print(f"[yellow]kept[/]: the earlier {RUN_SPEC} as {run / f'{RUN_SPEC}.{n}'}",
                      highlight=False)
