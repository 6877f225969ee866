"""The `photoagent` command line: one command per stage, `init`, `run` and `status`, and
the tools `render`, `eval` and `sim` (stages/tools.py).

Stage commands are made from the pipeline's stage names; what a stage reads, writes and
does lives in its own module (stages/<name>.py), found through the registry.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from photoagent.artifacts import PIPELINE_ARTIFACTS, ExecuteArtifact
from photoagent.config import load_config
from photoagent.errors import (
    CorruptOutput,
    InputError,
    NotImplementedStage,
    StaleArtifact,
)
from photoagent.rundir import (
    RUN_SPEC,
    STAGE_LOG,
    load_artifact,
    save_run_spec,
)
from photoagent.stagelog import warnings_logged
from stages.guard import (
    ConfigOpt,
    ForceOpt,
    InstructionOpt,
    OverrideOpt,
    RunArg,
    SceneOpt,
    SeedOpt,
    SourceOpt,
    console,
    err_console,
    guarded,
    options,
)
from stages.registry import (
    PIPELINE,
    effective_config,
    get_stage,
    is_implemented,
    run_stage,
    stage_code,
    stage_config,
)
from stages.run_spec import keep_earlier_spec, require_words, update_run_spec
from stages.tools import bench, evaluate, render_world, sim_app, view

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    help="PhotoAgent: tell a robot what photo you want; it plans, checks and takes it.",
)

@app.callback()
def _main(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
) -> None:
    options["debug"] = debug


@app.command()
def init(
    run: RunArg,
    scene: SceneOpt = None,
    source: SourceOpt = None,
    instruction: InstructionOpt = None,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
    override: OverrideOpt = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Change the scene, source, instruction or seed of an existing run; "
                        "the earlier run.yaml is kept as run.yaml.N.")] = False,
) -> None:
    """Create a run's run.yaml, or add -o overrides to it (stored for every stage). An
    existing run's scene, source, instruction or seed changes only with --force."""

    def body() -> None:
        if (run / RUN_SPEC).exists():
            keep_earlier_spec(run, dict(scene=scene, source=source, instruction=instruction,
                                         seed=seed), force)
        spec = update_run_spec(run, scene, source, instruction, seed, create_default=True)
        if override:
            keys = {text.partition("=")[0] for text in override}
            kept = [text for text in spec.overrides if text.partition("=")[0] not in keys]
            updated = spec.model_copy(update={"overrides": kept + list(override)})
            load_config(config, updated.overrides)  # refuse unknown keys before saving
            save_run_spec(run, updated)
        text = (run / RUN_SPEC).read_text().rstrip()
        console.print(f"{run / RUN_SPEC}:\n{text}", highlight=False)

    guarded(body)


def _run_one(name: str, run: Path, config_file: Path | None, overrides: list[str], force: bool,
             check_code: bool = True):
    stage = get_stage(name)
    config = stage_config(run, config_file, overrides)
    ran = run_stage(stage, run, config, force=force, on_rerun=_say_why_rerun,
                    check_code=check_code)
    artifact = load_artifact(run, stage.artifact)
    verb = "done" if ran else "up to date"
    figure = artifact.key_figure()
    log = run / Path(stage.artifact.FILE).parent / STAGE_LOG
    warned = warnings_logged(log) if ran else 0
    console.print(
        f"[green]{name}[/] {verb}: {run / stage.artifact.FILE}"
        + (f" ({figure})" if figure else "")
        + (f" [yellow]{warned} warning{'s' if warned > 1 else ''}[/]: {log}" if warned else ""),
        highlight=False,
    )


def _say_why_rerun(reason: str) -> None:
    err_console.print(f"[yellow]rerunning[/]: {reason}", highlight=False)


def _stage_command(name: str) -> Callable[..., None]:
    def command(
        ctx: typer.Context,
        run: RunArg,
        config: ConfigOpt = None,
        override: OverrideOpt = None,
        force: ForceOpt = False,
        scene: SceneOpt = None,
        source: SourceOpt = None,
        instruction: InstructionOpt = None,
        seed: SeedOpt = None,
    ) -> None:
        def body() -> None:
            nonlocal instruction
            if name == "capture" and "--more" in ctx.args:
                _capture_more(run, config, [*(override or []), *_flag_overrides(
                    name, [a for a in ctx.args if a != "--more"])])
                return
            overrides = [*(override or []), *_flag_overrides(name, ctx.args)]
            own_flags = dict(get_stage(name).flags) if is_implemented(name) else {}
            require_words(instruction)
            if instruction is not None and "--instruction" in own_flags:
                # This stage takes the instruction for itself, leaving run.yaml (and the
                # stages that read it) as they are.
                overrides.append(_flag_override(own_flags["--instruction"], instruction))
                instruction = None
            update_run_spec(run, scene, source, instruction, seed)
            _run_one(name, run, config, overrides, force)

        guarded(body)

    return command


def _look_again(stage: str, run: Path, config_file: Path | None, overrides: list[str],
                looked: bool) -> bool:
    """After detect, when detections.json asks to search for a named thing it did not
    find (`search`, config detect.search); after solve, when solve.json asks to look
    first (solve.look_first) and has not looked yet in this run (`looked`): the arm that
    takes the photo takes the proposed views (capture --more). Returns whether views were
    added. A handheld capture's person is asked instead: the artifact and the report name
    the views."""
    from photoagent.artifacts import CaptureArtifact, DetectionsArtifact, SolveArtifact
    from photoagent.robots import HANDHELD, driver_name
    from photoagent.views import sim_arm_start

    if stage == "detect":
        look = load_artifact(run, DetectionsArtifact).model_extra.get("search") or {}
        needed, why, file = bool(look.get("next_best_views")), "search", DetectionsArtifact.FILE
    elif stage == "solve" and not looked:
        look = load_artifact(run, SolveArtifact).model_extra.get("look_first") or {}
        needed, why, file = bool(look.get("needed")), "look first", SolveArtifact.FILE
    else:
        return False
    if not (needed and look.get("needed")):
        return False
    config = stage_config(run, config_file, overrides)
    simulated = sim_arm_start(load_artifact(run, CaptureArtifact), run) is not None
    if driver_name(config["execute"]["driver"], simulated, "execute.driver",
                   handheld=True) in (None, HANDHELD):
        console.print(f"[yellow]{why}[/]: {look['statement']}; photograph the views "
                      f"{run / file} lists (next_best_views) and add them to the source",
                      highlight=False)
        return False
    console.print(f"[yellow]{why}[/]: {look['statement']}", highlight=False)
    try:
        _capture_more(run, config_file, overrides)
    except InputError as e:  # e.g. the arm could take none of them: go on as it is
        err_console.print(f"[yellow]{why}[/]: no view taken: {e}", highlight=False)
        return False
    return True


def _capture_more(run: Path, config_file: Path | None, overrides: list[str]) -> None:
    """`photoagent capture RUN --more`: the next-best views solve proposed, taken and
    added to the capture (stages/capture.py capture_more); the stages after it rerun."""
    from stages.capture import capture_more

    artifact = capture_more(run, stage_config(run, config_file, overrides))
    added = artifact.model_extra["more"][-1]
    console.print(f"[green]capture[/] --more: {len(added['taken'])} of {added['proposed']} "
                  f"next-best views added ({artifact.key_figure()}); rerun the stages after "
                  f"it: `photoagent run {run}`", highlight=False)
    for skipped in added["skipped"]:
        err_console.print(f"[yellow]skipped[/] view {skipped['view']}: {skipped['reason']}",
                          highlight=False)


def _flag_overrides(name: str, args: list[str]) -> list[str]:
    """A stage's own flags (Stage.flags as `--flag VALUE`, Stage.switches as `--flag`),
    as config overrides."""
    if not args:
        return []
    stage = get_stage(name)
    flags, switches = dict(stage.flags), dict(stage.switches)
    overrides, rest = [], list(args)
    while rest:
        flag = rest.pop(0)
        if flag in switches:
            overrides.append(f"{switches[flag]}=true")
        elif flag in flags:
            if not rest:
                raise InputError(f"{name}: option {flag!r} needs a value")
            overrides.append(_flag_override(flags[flag], rest.pop(0)))
        else:
            known = ", ".join([*flags, *switches]) or "none"
            raise InputError(f"{name}: unknown option {flag!r} (its own flags: {known})")
    return overrides


def _flag_override(key: str, value: str) -> str:
    """A flag's value is text (a path, a sentence): quoted, so YAML reads it as written."""
    return f"{key}={json.dumps(value, ensure_ascii=False)}"


def _stage_help(name: str) -> str:
    try:
        stage = get_stage(name)
    except NotImplementedStage:
        return f"Make {PIPELINE_ARTIFACTS[name].FILE} (not implemented yet)."
    flags = "".join(f" {flag} X sets {key}." for flag, key in stage.flags)
    switches = "".join(f" {flag} sets {key} to true." for flag, key in stage.switches)
    return stage.summary + flags + switches


_EXTRA_ARGS = {"allow_extra_args": True, "ignore_unknown_options": True}
for _name in PIPELINE:
    app.command(name=_name, help=_stage_help(_name), context_settings=_EXTRA_ARGS)(
        _stage_command(_name))


@app.command()
def run(
    run: RunArg,
    config: ConfigOpt = None,
    override: OverrideOpt = None,
    force: ForceOpt = False,
    scene: SceneOpt = None,
    source: SourceOpt = None,
    instruction: InstructionOpt = None,
    seed: SeedOpt = None,
    until: Annotated[
        str | None, typer.Option(help="Stop after this stage.", show_default=False)
    ] = None,
    yes: Annotated[bool, typer.Option("--yes", help="Let a real arm move (execute).")] = False,
    keep_code_stale: Annotated[bool, typer.Option(
        "--keep-code-stale", help="Keep artifacts made by other code (a stage's module or "
                                  "what it imports changed) instead of rerunning them.")
                               ] = False,
) -> None:
    """Run the pipeline in order, skipping stages that are up to date (the same inputs,
    config and code); then write report.html."""

    def body() -> None:
        if until is not None and until not in PIPELINE:
            raise InputError(f"--until {until!r}: expected one of {', '.join(PIPELINE)}")
        update_run_spec(run, scene, source, instruction, seed)
        stages = PIPELINE[: PIPELINE.index(until) + 1] if until else PIPELINE
        missing = [name for name in stages if not is_implemented(name)]
        overrides = [*(override or []), *(["execute.confirmed=true"] if yes else [])]
        for name in stages:
            if name in missing:
                raise NotImplementedStage(
                    f"stage '{name}' is not implemented yet; stopped there "
                    f"(not available: {', '.join(missing)})"
                )
            _run_one(name, run, config, overrides, force, not keep_code_stale)
            looked = False
            while _look_again(name, run, config, overrides, looked):
                # The capture changed: the stages after it rerun, up to this one.
                looked = True
                for again in stages[1:stages.index(name) + 1]:
                    _run_one(again, run, config, overrides, False, not keep_code_stale)
        _print_results(run)

    guarded(body)


@app.command()
def refine(
    run: RunArg,
    words: Annotated[str, typer.Argument(help="The change, e.g. 'a bit closer', 'more from "
                                              "the left', 'lower', 'include the mug'.")],
    out: Annotated[Path, typer.Option("--out", help="The new run directory (must not "
                                                    "exist).")],
) -> None:
    """A follow-up of RUN's photo: a new run from RUN's world model, detections and intent
    with WORDS applied relative to where RUN's photo was taken; `photoagent run OUT` then
    solves, reflects and executes it."""

    def body() -> None:
        from stages.parse_intent import make_refined_run

        made = make_refined_run(run, words, out)
        console.print(f"[green]refine[/]: {made} from {run}: {words!r}; next: "
                      f"photoagent run {made}", highlight=False)

    guarded(body)


@app.command()
def report(run: RunArg) -> None:
    """Write RUN/report.html from the stages the run has finished (self-contained)."""
    guarded(lambda: _print_results(run))


def _print_results(run: Path) -> None:
    """Write the report; an InputError after it when the photo execute took is gone."""
    from photoagent.report import write_report

    photo = run / "execute/photo.png"
    if photo.exists():
        console.print(f"[green]photo[/]: {photo}", highlight=False)
    console.print(f"[green]report[/]: {write_report(run)}", highlight=False)
    executed = run / ExecuteArtifact.FILE
    recorded = json.loads(executed.read_text()).get("photo") if executed.exists() else None
    if recorded and not (run / recorded).exists():
        raise InputError(f"{run / recorded}: missing, though {executed} records it; rerun "
                         f"`photoagent execute {run} --force`")


@app.command()
def status(run: RunArg, config: ConfigOpt = None, override: OverrideOpt = None) -> None:
    """Show each stage of a run: done, stale (an input, the config or the code changed,
    or a stage it reads is stale: upstream) or missing, its duration and key figure."""

    def body() -> None:
        table = Table(title=str(run))
        for column in ("stage", "state", "seconds", "key figure"):
            table.add_column(column)
        config_now = stage_config(run, config, override or [])
        stale: set[str] = set()  # the stages not done: what reads them is stale too
        for name in PIPELINE:
            state, note, seconds, figure = _stage_state(name, run, config_now)
            reads = {c.STAGE for c in get_stage(name).inputs} if is_implemented(name) else set()
            if state == "done" and reads & stale:
                state, note = "stale", " (upstream)"
            if state != "done":
                stale.add(name)
            table.add_row(name, f"[{_STATE_STYLE[state]}]{state}[/]{note}", seconds, figure)
        console.print(table)

    guarded(body)


_STATE_STYLE = {"done": "green", "stale": "yellow", "missing": "red", "invalid": "red",
                "corrupt": "red"}


def _stage_state(name: str, run: Path, config: dict[str, Any]) -> tuple[str, str, str, str]:
    """A stage's state (a key of _STATE_STYLE), a note on it, its seconds and key figure."""
    cls = PIPELINE_ARTIFACTS[name]
    note = "" if is_implemented(name) else " (not implemented yet)"
    if not (run / cls.FILE).exists():
        return "missing", note, "", ""
    try:
        artifact = load_artifact(run, cls)
        state = "done"
        if not note and artifact.config != effective_config(get_stage(name), config):
            state, note = "stale", " (config changed)"
        elif not note and artifact.code != stage_code(get_stage(name)):
            state, note = "stale", " (code)"
    except StaleArtifact:
        artifact = load_artifact(run, cls, check_inputs=False)
        state = "stale"
    except CorruptOutput as e:
        return "corrupt", "", "", str(e)
    except InputError as e:
        return "invalid", note, "", str(e).split(": ", 1)[-1]
    return state, note, f"{artifact.seconds:.1f}", artifact.key_figure()


app.add_typer(sim_app, name="sim")
app.command("eval")(evaluate)
app.command("bench")(bench)
app.command("view")(view)
app.command("render")(render_world)


def main() -> None:
    app(prog_name="photoagent")


if __name__ == "__main__":
    sys.exit(main())
