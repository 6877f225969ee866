"""Tools beside the pipeline: `photoagent bench` (the paper's evaluation and
PhotoBench-Sim), `photoagent view` (a run in the browser), `photoagent render` (the world
model at any pose), and for simulated runs `photoagent sim render`, `photoagent sim
sheet` and `photoagent eval`, which read the capture's truth/ folder; of the stages only
detect's `sim` backend, an oracle it records as one, does."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from photoagent.artifacts import (
    CaptureArtifact,
    ExecuteArtifact,
    IntentArtifact,
    Pose,
    ReconstructArtifact,
)
from photoagent.config import as_overrides, load_config
from photoagent.errors import InputError, validation_message
from photoagent.geometry import Intrinsics
from photoagent.rundir import load_artifact
from stages.guard import ConfigOpt, OverrideOpt, RunArg, console, err_console, guarded

sim_app = typer.Typer(no_args_is_help=True, help="The simulated world's truth tools.")


def read_pose_file(path: Path) -> np.ndarray:
    """T_world_cam from any JSON with a `T_world_cam`, `T_star` or `T_reached` field."""
    from pydantic import TypeAdapter, ValidationError

    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: pose file not found") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: corrupt JSON ({e})") from None
    field = next((f for f in ("T_world_cam", "T_star", "T_reached") if f in data), None)
    if field is None:
        raise InputError(f"{path}: expected a field 'T_world_cam' or 'T_star' with a 4x4 pose")
    try:
        return np.array(TypeAdapter(Pose).validate_python(data[field]), dtype=float)
    except ValidationError as e:
        raise InputError(f"{path}: " + validation_message(e.errors()[0], f"field '{field}'")
                         ) from None


def sim_truth(run: Path) -> tuple[CaptureArtifact, dict[str, Any]]:
    capture = load_artifact(run, CaptureArtifact)
    truth_file = capture.truth
    if not truth_file:
        raise InputError(f"{run / CaptureArtifact.FILE}: not a simulated capture (no 'truth')")
    return capture, json.loads((run / truth_file).read_text())


def true_scene(truth: dict[str, Any]):
    from photoagent.sim.scene import load_scene

    return load_scene(truth["scene"], truth["seed"])


@sim_app.command("render")
def render(
    run: Annotated[Path, typer.Argument(help="A simulated run directory.")],
    pose: Annotated[Path, typer.Option(help="JSON with T_world_cam or T_star.")],
    out: Annotated[Path, typer.Option(help="PNG to write.")],
) -> None:
    """Render the true scene at any camera pose, through the camera's true lens."""

    def body() -> None:
        from photoagent.images import write_rgb
        from photoagent.sim.world import SimWorld

        _, truth = sim_truth(run)
        T = read_pose_file(pose)
        with SimWorld(true_scene(truth)) as world:
            image = world.render(T, Intrinsics.from_json(truth["intrinsics"]))
        out.parent.mkdir(parents=True, exist_ok=True)
        write_rgb(out, image.rgb)
        typer.echo(str(out))

    guarded(body)


@sim_app.command("sheet")
def sheet(
    out: Annotated[Path, typer.Argument(help="PNG to write.")],
    seed: Annotated[int, typer.Option(help="Scene variant seed.")] = 0,
) -> None:
    """A contact sheet of every scene's first captured view (the reference view)."""

    def body() -> None:
        from photoagent.config import load_config
        from photoagent.images import write_rgb
        from photoagent.progress import progress_bar
        from photoagent.report import contact_sheet
        from photoagent.sim.capture import capture_sim
        from photoagent.sim.scene import load_scene, scene_names

        config = load_config()
        names = scene_names()
        tiles = []
        with progress_bar("scenes", len(names)) as advance:
            for name in names:
                capture = capture_sim(load_scene(name, seed), config)
                tiles.append((name, capture.frames[0].render.rgb))
                advance()
        write_rgb(out, contact_sheet(tiles, columns=4, tile_width=320))
        typer.echo(str(out))

    guarded(body)


def evaluate(
    run: Annotated[Path, typer.Argument(help="A simulated run directory.")],
    pose: Annotated[
        Path | None, typer.Option(help="JSON with T_world_cam or T_star (default: executed).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Evaluate a camera pose against the simulated scene's ground truth."""

    def body() -> None:
        from photoagent.sim.evaluate import evaluate_pose, true_cameras

        capture, truth = sim_truth(run)
        cameras = true_cameras(run, truth)
        if pose is None:
            load_artifact(run, ExecuteArtifact)
            if cameras.executed is None:
                raise InputError(f"{run / ExecuteArtifact.FILE}: a dry run has no reached pose")
            T = cameras.executed  # where the camera really was
        else:
            T = read_pose_file(pose)  # as if the arm took it exactly
        reference = cameras.views[capture.reference_view or 0]
        result = evaluate_pose(true_scene(truth), T, cameras.lens, reference,
                               _anchor_label(run))
        if as_json:
            typer.echo(json.dumps(result, indent=2))
            return
        _print_table(result)

    def _print_table(result: dict[str, Any]) -> None:
        from rich.table import Table

        table = Table(title=f"{run} (anchor: {result['anchor']})")
        for column in ("object", "center uv", "area", "whole in frame", "occluded", "azimuth",
                       "elevation", "distance"):
            table.add_column(column)
        for label, o in result["objects"].items():
            uv = "-" if o["center_uv"] is None else "{:.2f}, {:.2f}".format(*o["center_uv"])
            table.add_row(label, uv, f"{100 * o['area_frac']:.1f}%",
                          "yes" if o["whole_in_frame"] else "no",
                          f"{100 * o['occluded_frac']:.0f}%",
                          f"{o['azimuth_deg']:.1f}", f"{o['elevation_deg']:.1f}",
                          f"{o['distance_m']:.2f} m")
        console.print(table)

    guarded(body)


def _anchor_label(run: Path) -> str | None:
    """The anchor's label, once parse-intent has chosen one."""
    if not (run / IntentArtifact.FILE).exists():
        return None
    from photoagent.artifacts import DetectionsArtifact

    intent = load_artifact(run, IntentArtifact)
    detections = load_artifact(run, DetectionsArtifact)
    return next((o.label for o in detections.objects if o.id == intent.anchor), None)


def render_world(
    run: Annotated[Path, typer.Argument(help="A run directory with a world model.")],
    out: Annotated[Path, typer.Option(help="PNG to write.")],
    pose: Annotated[Path | None, typer.Option(help="JSON with T_world_cam or T_star.")] = None,
    spherical: Annotated[str | None, typer.Option(
        help="RHO,THETA_DEG,PHI_DEG around the capture focus; theta 0 is the reference "
             "view's side.")] = None,
    depth: Annotated[Path | None, typer.Option(help="Also write depth (uint16 mm PNG).")] = None,
) -> None:
    """Render the 3DGS world model at a pose, at the capture's resolution."""

    def body() -> None:
        from photoagent.images import write_depth, write_rgb
        from photoagent.rundir import StageInputs
        from photoagent.world.model import WorldModel

        if (pose is None) == (spherical is None):
            raise InputError("give exactly one of --pose FILE or --spherical RHO,THETA,PHI")
        capture = load_artifact(run, CaptureArtifact)
        world = load_artifact(run, ReconstructArtifact)
        K = Intrinsics.from_json(capture.intrinsics.model_dump())
        T = (read_pose_file(pose) if pose is not None
             else _spherical_pose(capture, world, spherical))
        image = WorldModel.load(StageInputs(run), world).render(T, K)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_rgb(out, image.rgb)
        if depth is not None:
            write_depth(depth, np.where(image.alpha > 0.5, image.depth, 0))
        typer.echo(str(out))

    guarded(body)


def _spherical_pose(capture: CaptureArtifact, world: ReconstructArtifact, text: str
                    ) -> np.ndarray:
    """A pose around the capture focus (of the poses the world model was built with);
    azimuth 0 is the reference view's side."""
    import math

    from photoagent.geometry import Spherical, spherical_to_look_at
    from photoagent.views import capture_views

    try:
        rho, theta, phi = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--spherical {text!r}: expected RHO,THETA_DEG,PHI_DEG") from None
    if not (math.isfinite(theta) and 0 < rho < math.inf and -90 <= phi <= 90):
        raise InputError(f"--spherical {text!r}: expected a distance RHO > 0 (m), a finite "
                         "azimuth THETA_DEG and an elevation PHI_DEG in [-90, 90]")
    views = capture_views(capture, world)
    focus = views.focus()
    reference = views.poses[views.reference][:3, 3] - focus
    psi = math.atan2(reference[1], reference[0])
    return spherical_to_look_at(focus, Spherical(rho, math.radians(theta), math.radians(phi)), psi)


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
    mix_code: Annotated[bool, typer.Option(help="Collect evaluations made by different "
                                                "code (results.json lists the digests).")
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
        results = (tables.collect_table1(out, defs, mix_code) if suite == "table1" else
                   {"suite": "photobench", "suites": {"photobench": tables.collect_photobench(
                       out, int(suite_defs["missions"]), int(suite_defs["seed"]), mix_code)}})
        for path in tables.write_results(out, results):
            console.print(f"[green]wrote[/] {path}", highlight=False)

    guarded(body)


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
