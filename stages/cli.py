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

from photoagent.artifacts import PIPELINE_ARTIFACTS
from photoagent.config import as_overrides, load_config
from photoagent.errors import (
    CorruptOutput,
    InputError,
    NotImplementedStage,
    StaleArtifact,
)
from photoagent.rundir import (
    RUN_SPEC,
    STAGE_LOG,
    RunSpec,
    load_artifact,
    load_run_spec,
    save_run_spec,
)
from photoagent.stagelog import warnings_logged
from stages.guard import console, err_console, guarded, options
from stages.registry import (
    PIPELINE,
    effective_config,
    get_stage,
    is_implemented,
    run_stage,
    stage_code,
    stage_config,
)
from stages.tools import evaluate, render_world, sim_app

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    help="PhotoAgent: tell a robot what photo you want; it plans, checks and takes it.",
)

RunArg = Annotated[Path, typer.Argument(help="The run directory, e.g. runs/run01.")]
ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="A YAML config overlay.", exists=True)
]
OverrideOpt = Annotated[
    list[str] | None,
    typer.Option("--override", "-o", help="Set a config key: -o section.key=value (repeatable)."),
]
ForceOpt = Annotated[bool, typer.Option("--force", help="Rerun even when up to date.")]
SceneOpt = Annotated[str | None, typer.Option(help="Simulated scene name or YAML path.")]
SourceOpt = Annotated[
    str | None, typer.Option(help="Capture source: sim, folder:DIR, realsense, opencv:N.")
]
InstructionOpt = Annotated[str | None, typer.Option(help="What photo you want, in words.")]
SeedOpt = Annotated[int | None, typer.Option(help="Scene variant seed.")]


@app.callback()
def _main(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
) -> None:
    options["debug"] = debug


def require_words(instruction: str | None) -> None:
    """An instruction given on the command line must say something."""
    if instruction is not None and not instruction.strip():
        raise InputError("--instruction: empty; say what photo you want, e.g. "
                         "--instruction 'Give the teddy bear a close-up shot.'")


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
            _keep_earlier_spec(run, dict(scene=scene, source=source, instruction=instruction,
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


def _keep_earlier_spec(run: Path, given: dict[str, Any], force: bool) -> None:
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
def bench(
    out: Annotated[Path, typer.Argument(help="The results folder (runs/, evals/, tables).")],
    suite: Annotated[str, typer.Option(help="table1 (Table I tasks and the scenarios) or "
                                            "photobench (PhotoBench-Sim's missions).")] = (
        "table1"),
    tasks: Annotated[str, typer.Option(help="table1: comma-separated: easy, medium, hard.")
                     ] = "easy,medium,hard",
    seeds: Annotated[int | None, typer.Option(help="table1: scene seeds a task (default: "
                                                   "the definitions', 20).")] = None,
    scenarios: Annotated[bool, typer.Option(help="table1: also the eight aesthetic "
                                                 "scenarios.")] = True,
    missions: Annotated[int | None, typer.Option(help="photobench: the first N missions "
                                                      "(default: all defined).")] = None,
    smoke: Annotated[bool, typer.Option(help="photobench: only the smoke subset CI runs.")
                     ] = False,
    seed: Annotated[int | None, typer.Option(help="photobench: the seed the missions are "
                                                  "drawn from (default: the definitions', "
                                                  "0, the development split; 1 is the test "
                                                  "split: run it only to report).")] = None,
    jobs: Annotated[int, typer.Option("-j", "--jobs", help="Runs at once.")] = 1,
    executor: Annotated[str, typer.Option(help="local (-j processes here) or ray.")] = "local",
    address: Annotated[str | None, typer.Option(help="ray: the cluster's address (default: "
                                                     "start one here).")] = None,
    shard: Annotated[str, typer.Option(help="K/M: only every M-th job from the K-th "
                                            "(spread a sweep over machines).")] = "0/1",
    collect: Annotated[bool, typer.Option(help="Only gather out/evals into the tables.")
                       ] = False,
    rejudge: Annotated[bool, typer.Option(help="Judge the finished runs again with the "
                                               "judge as it is now, then the tables.")
                       ] = False,
    config: ConfigOpt = None,
    override: OverrideOpt = None,
) -> None:
    """The paper's evaluation on the sim scenes, judged by the ground truth: results.json,
    results.md and plots in OUT; reruns skip finished runs. Each run takes the shipped
    configuration, changed by --config (e.g. configs/quick.yaml, a cheaper world model
    for quick looks) and then -o."""

    def body() -> None:
        from photoagent.bench import plan, runner, tables
        from photoagent.bench.missions import load_suite
        from photoagent.progress import progress_bar

        if suite not in plan.SUITES:
            raise InputError(f"--suite {suite!r}: expected one of {', '.join(plan.SUITES)}")
        try:
            k, m = (int(v) for v in shard.split("/"))
            assert 0 <= k < m
        except (ValueError, AssertionError):
            raise InputError(f"--shard {shard!r}: expected K/M with 0 <= K < M") from None
        overrides = [*(as_overrides(config) if config else []), *(override or [])]
        load_config(cli_overrides=overrides)  # unknown keys fail here, not in a run
        if seed is not None and suite != "photobench":
            raise InputError("--seed draws PhotoBench-Sim's missions; table1 takes --seeds "
                             "(how many scene seeds a task)")
        if suite == "table1":
            defs = plan.load_definitions()
            planned = plan.plan_jobs(defs, [t for t in tasks.split(",") if t],
                                     seeds if seeds is not None else int(defs["seeds"]),
                                     scenarios, (k, m))
        else:
            suite_defs = load_suite()
            if seed is not None:
                suite_defs["seed"] = seed
            planned = plan.plan_missions(out, suite_defs, suite_defs["smoke"] if smoke
                                         else missions, (k, m))
        if rejudge:
            with progress_bar(f"bench: judging {len(planned)} runs again",
                              len(planned)) as advance:
                runner.rejudge(planned, out, jobs, advance)
        elif not collect:
            todo = runner.unfinished(planned, out)
            with progress_bar(f"bench: {len(todo)} of {len(planned)} runs to go",
                              len(todo)) as advance:
                runner.run_jobs(todo, out, jobs, overrides, advance, executor, address)
        results = (tables.collect_table1(out, defs) if suite == "table1" else
                   {"suite": "photobench", "suites": {"photobench": tables.collect_photobench(
                       out, int(suite_defs["missions"]), int(suite_defs["seed"]))}})
        for path in tables.write_results(out, results):
            console.print(f"[green]wrote[/] {path}", highlight=False)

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
    from photoagent.report import write_report

    photo = run / "execute/photo.png"
    if photo.exists():
        console.print(f"[green]photo[/]: {photo}", highlight=False)
    console.print(f"[green]report[/]: {write_report(run)}", highlight=False)


@app.command()
def view(
    run: RunArg,
    port: Annotated[int, typer.Option(help="Port to serve on (the next free one if taken).")
                    ] = 8080,
    host: Annotated[str, typer.Option(help="Address to listen on; 0.0.0.0 lets other "
                                           "machines connect.")] = "127.0.0.1",
) -> None:
    """Show the run in a browser (viser): the world model's Gaussians, the capture
    cameras, T0, T* and the reflect candidates, as far as the run has got. Ctrl-C stops."""

    def body() -> None:
        import time

        from photoagent.viewer import load_run_scene, show

        scene = load_run_scene(run)
        for note in scene.notes:
            err_console.print(f"[yellow]shown as it is:[/] {note}", highlight=False)
        server = show(scene, host, port)
        try:
            left_out = f"; left out: {', '.join(scene.left_out)}" if scene.left_out else ""
            console.print(f"[green]shown[/]: {', '.join(scene.shown)}{left_out}",
                          highlight=False)
            browse = "localhost" if host in ("0.0.0.0", "::") else host
            console.print(f"[green]view[/]: http://{browse}:{server.get_port()} "
                          "(Ctrl-C stops)", highlight=False)
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            console.print("viewer stopped")
        finally:
            server.stop()

    guarded(body)


@app.command()
def status(run: RunArg, config: ConfigOpt = None, override: OverrideOpt = None) -> None:
    """Show each stage of a run: done, stale (an input, the config or the code changed,
    or a stage it reads is stale: upstream) or missing, its duration and key figure."""

    def body() -> None:
        table = Table(title=str(run))
        for column in ("stage", "state", "seconds", "key figure"):
            table.add_column(column)
        config_now = stage_config(run, config, override or [])
        stale: set[str] = set()
        for name in PIPELINE:
            state, seconds, figure = _stage_state(name, run, config_now)
            reads = {cls.STAGE for cls in get_stage(name).inputs} if is_implemented(name) else set()
            if state.startswith("[green]done") and reads & stale:
                state = "[yellow]stale[/] (upstream)"
            if not state.startswith("[green]done"):
                stale.add(name)
            table.add_row(name, state, seconds, figure)
        console.print(table)

    guarded(body)


_STATE_STYLE = {"done": "green", "stale": "yellow", "missing": "red", "invalid": "red",
                "corrupt": "red"}


def _stage_state(name: str, run: Path, config: dict[str, Any]) -> tuple[str, str, str]:
    cls = PIPELINE_ARTIFACTS[name]
    note = "" if is_implemented(name) else " (not implemented yet)"
    if not (run / cls.FILE).exists():
        return f"[red]missing[/]{note}", "", ""
    try:
        artifact = load_artifact(run, cls)
        state = "done"
        if not note and artifact.config != effective_config(get_stage(name), config):
            state = "stale"
            note = " (config changed)"
        elif not note and artifact.code != stage_code(get_stage(name)):
            state = "stale"
            note = " (code)"
    except StaleArtifact:
        artifact = load_artifact(run, cls, check_inputs=False)
        state = "stale"
    except CorruptOutput as e:
        return "[red]corrupt[/]", "", str(e)
    except InputError as e:
        return f"[red]invalid[/]{note}", "", str(e).split(": ", 1)[-1]
    style = _STATE_STYLE[state]
    return f"[{style}]{state}[/]{note}", f"{artifact.seconds:.1f}", artifact.key_figure()


app.add_typer(sim_app, name="sim")
app.command("eval")(evaluate)
app.command("render")(render_world)


def main() -> None:
    app(prog_name="photoagent")


if __name__ == "__main__":
    sys.exit(main())
