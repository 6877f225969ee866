"""reconstruct: build the 3DGS world model from the captured views.

RGB-D captures with poses (the simulated world, a RealSense on the arm) start from a
fused point cloud and are optimised against all views but one, which is held out to
report PSNR and SSIM. Writes gaussians.ply (INRIA layout), points.ply (the initial
cloud), heldout.png (the held-out view rendered beside the capture) and reconstruct.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.artifacts import CaptureArtifact, ReconstructArtifact
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics
from photoagent.rundir import StageInputs
from stages.registry import Stage, register

if TYPE_CHECKING:
    import torch

    from photoagent.world.gaussians import Gaussians
    from photoagent.world.init import RGBDView

FOLDER = "reconstruct"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> ReconstructArtifact:
    import time

    import torch

    from photoagent.images import read_depth, read_rgb
    from photoagent.progress import progress_bar
    from photoagent.world.gaussians import Gaussians, write_ply, write_points_ply
    from photoagent.world.init import (
        RGBDView,
        fused_points,
        nearest_neighbour_distance,
        resized,
        with_sky_shell,
    )
    from photoagent.world.train import (
        View,
        background_color,
        nearest_view,
        planned_iterations,
        train,
    )

    rc = conf["reconstruct"]
    t0 = time.perf_counter()
    capture = inputs.artifact(CaptureArtifact)
    path = inputs.run_dir / CaptureArtifact.FILE
    if len(capture.frames) < 3:
        raise InputError(f"{path}: {len(capture.frames)} views, need at least 3")
    cameras = [Intrinsics.from_json((f.intrinsics or capture.intrinsics).model_dump())
               for f in capture.frames]
    init_report: dict[str, Any] = {}
    frames = capture.frames
    poses = [None if f.T_world_cam is None else np.array(f.T_world_cam) for f in frames]
    estimated = any(T is None for T in poses)  # a photo set: SfM finds the poses
    if estimated:
        poses, cameras, init_report = _estimate_poses(capture, inputs, cameras)
    registered = [i for i, T in enumerate(poses) if T is not None]
    # Depth from a capture whose poses SfM estimated is in another scale: leave it out.
    with_depth = all(f.depth is not None for f in frames) and not init_report
    # Everything from here on (fusion, training, the held-out check) works at each view's
    # training camera; the world model renders at the reference view's.
    trained = {i: cameras[i].within(rc["max_side"]) for i in registered}
    reference = capture.reference_view or 0
    K = trained[reference if reference in trained else registered[0]]
    views = [resized(RGBDView(read_rgb(inputs.file(frames[i].rgb), cameras[i].size),
                              read_depth(inputs.file(frames[i].depth), cameras[i].size)
                              if with_depth else None,
                              poses[i]), trained[i]) for i in registered]
    wanted = heldout_index(len(frames), rc["heldout_view"], capture, path)
    heldout = registered.index(wanted) if wanted in registered else len(views) // 2
    K_heldout = trained[registered[heldout]]
    if rc["import_ply"]:
        return _import(Path(rc["import_ply"]), views, heldout, K_heldout, K, rc, inputs,
                       output_dir)
    training = [v for i, v in enumerate(views) if i != heldout]
    # Leave the rest of the budget to densification.
    start_budget = int(rc["init"]["budget_fraction"] * rc["max_gaussians"])
    if with_depth:
        init = "rgbd-fusion"
        fused = fused_points(training, K, start_budget, rc["init"])
        points, colors, scales = fused.points, fused.colors, fused.scales
        init_report = {"cell_pixels": round(fused.cell_pixels, 3)}
    else:
        if init_report:
            init = "sfm"
            points, colors = init_report.pop("points"), init_report.pop("colors")
        else:
            init = "triangulation"
            points, colors, init_report = _triangulate(
                inputs.run_dir / Path(frames[0].rgb).parent,
                [Path(frames[i].rgb).name for i in registered if i != registered[heldout]],
                training, cameras[registered[0]])
        if len(points) > start_budget:
            keep = np.sort(np.random.default_rng(rc["seed"]).choice(len(points), start_budget,
                                                                    replace=False))
            points, colors = points[keep], colors[keep]
        scales = nearest_neighbour_distance(points)
    write_points_ply(output_dir / "points.ply", points, colors)
    gaussians = Gaussians.from_points(points, colors, scales, rc["sh_degree"],
                                      rc["init"]["opacity"])
    init_count = len(gaussians)

    train_views = [View(torch.from_numpy(v.rgb).float() / 255,
                        None if v.depth is None else torch.from_numpy(v.depth), v.T_world_cam,
                        trained[i])
                   for j, (i, v) in enumerate(zip(registered, views, strict=True))
                   if j != heldout]
    background = background_color(rc["background"], training)
    sky: dict[str, Any] | None = None
    if rc["sky"]["enabled"] and not with_depth:  # depth says where everything seen lies
        gaussians, sky = with_sky_shell(gaussians, training, [v.K or K for v in train_views],
                                        points, rc["sky"])
    colour = _appearance_decision(rc["appearance"]["enabled"], estimated, training,
                                  [v.K or K for v in train_views])
    rc = {**rc, "appearance": {**rc["appearance"], "enabled": colour["enabled"]}}
    iterations = planned_iterations(rc, train_views)
    t_train = time.perf_counter()
    with progress_bar("train 3DGS", iterations) as advance:
        result = train(gaussians, train_views, K, rc, background,
                       progress=lambda loss: advance(),
                       anchor=nearest_view(training, views[heldout].T_world_cam))
    train_seconds = time.perf_counter() - t_train
    write_ply(output_dir / "gaussians.ply", result.gaussians)
    measured = _check_heldout(result.gaussians, views[heldout], K_heldout, background,
                              training, output_dir)
    return ReconstructArtifact(
        num_gaussians=len(result.gaussians),
        heldout={**measured, "views": [registered[heldout]]},
        init=init,
        **init_report,
        background=background.tolist(),
        init_points=init_count,
        # SfM poses are metric only when aligned to known camera positions.
        metric=(init_report["frame"] == "aligned" if "frame" in init_report
                else capture.metric),
        resolution=[K.width, K.height],
        train={"iterations": result.iterations, "planned_iterations": result.planned,
               "stopped_early": result.iterations < result.planned,
               "seconds": round(train_seconds, 2),
               "final_loss": result.losses[-1] if result.losses else None,
               "losses_every_10": result.losses, "densified": result.densified,
               "appearance": result.appearance, "appearance_decision": colour,
               # training view i's believed pose corrected (world/pose_refinement.py); the
               # world model keeps the anchor's frame, the one the robot plans in
               "pose_corrections": [
                   {"view": registered[j], **record} for j, record in zip(
                       [j for j in range(len(views)) if j != heldout], result.poses,
                       strict=False)]},  # none without refinement
        sky=sky,
        gaussians=f"{FOLDER}/gaussians.ply",
        points=f"{FOLDER}/points.ply",
        heldout_image=f"{FOLDER}/heldout.png",
        total_seconds=round(time.perf_counter() - t0, 2),
    )


def _check_heldout(gaussians: Gaussians, view: RGBDView, K: Intrinsics,
                   background: torch.Tensor, training: list[RGBDView], output_dir: Path
                   ) -> dict[str, float]:
    """The held-out figures (photoagent/world/heldout.py); writes heldout.png."""
    from photoagent.images import write_rgb
    from photoagent.world.heldout import check_heldout

    checked = check_heldout(gaussians, view, K, background, training)
    write_rgb(output_dir / "heldout.png", checked.side_by_side)
    return checked.metrics


def _import(ply: Path, views: list, heldout: int, K_heldout: Intrinsics, K: Intrinsics,
            rc: dict[str, Any], inputs: StageInputs, output_dir: Path) -> ReconstructArtifact:
    """Take a 3DGS PLY another tool made as the world model, checked against the capture
    at the held-out view's camera `K_heldout`; it renders at `K`."""
    from photoagent.world.gaussians import read_ply, write_ply
    from photoagent.world.train import background_color

    ply = ply.expanduser().resolve()
    if not ply.exists():
        raise InputError(f"{ply}: the PLY to import (reconstruct.import_ply) does not exist")
    inputs.file(str(ply))  # recorded: a changed PLY makes the world model stale
    gaussians, notes = read_ply(ply)
    write_ply(output_dir / "gaussians.ply", gaussians)
    training = [v for i, v in enumerate(views) if i != heldout]
    background = background_color(rc["background"], training)
    measured = _check_heldout(gaussians, views[heldout], K_heldout, background, training,
                              output_dir)
    return ReconstructArtifact(
        num_gaussians=len(gaussians),
        heldout={**measured, "views": [heldout]},
        init="import",
        imported=str(ply),
        conversions=notes,
        background=background.tolist(),
        resolution=[K.width, K.height],
        gaussians=f"{FOLDER}/gaussians.ply",
        heldout_image=f"{FOLDER}/heldout.png",
    )


def _triangulate(image_dir: Path, names: list[str], views: list, K: Intrinsics):
    import tempfile

    from photoagent.world.sfm import triangulate_known_poses

    with tempfile.TemporaryDirectory() as work:
        tri = triangulate_known_poses(image_dir, names, [v.T_world_cam for v in views], K,
                                      Path(work))
    report = {"registered_views": tri.registered, "views": len(views),
              "reprojection_error_px": tri.reprojection_error_px}
    return tri.points, tri.colors, report


def _estimate_poses(capture: CaptureArtifact, inputs: StageInputs, cameras: list[Intrinsics]
                    ) -> tuple[list, list[Intrinsics], dict[str, Any]]:
    """Poses of views that have none, by incremental SfM over all views (the held-out
    one included: it needs a pose to be evaluated; it is still not trained on), with
    frame i seen by `cameras[i]`; frames of one physical camera (`frames[].camera`)
    share its calibration. Returns the poses, the cameras as SfM refined them and the
    report."""
    import tempfile

    from photoagent.progress import progress_bar
    from photoagent.world.sfm import structure_from_motion

    names = [Path(f.rgb).name for f in capture.frames]
    groups = [str(getattr(f, "camera", None) or "shared") for f in capture.frames]
    image_dir = inputs.run_dir / Path(capture.frames[0].rgb).parent
    locations = {name: np.array(f.position_world) for name, f in zip(names, capture.frames,
                                                                       strict=True)
                 if getattr(f, "position_world", None) is not None}
    with tempfile.TemporaryDirectory() as work, \
            progress_bar("SfM: register views", len(names)) as advance:
        sfm = structure_from_motion(
            image_dir, names, cameras, groups, Path(work),
            min_registered=max(3, len(names) // 2), refine_intrinsics=not capture.calibrated,
            locations=locations, progress=advance)
    poses = [sfm.poses.get(name) for name in names]
    fitted = [sfm.cameras.get(name, K) for name, K in zip(names, cameras, strict=True)]
    scale = (f"metric: SfM aligned by Sim(3) to {len(locations)} given camera locations "
             f"(RMS {sfm.alignment_rms_m:.3f} m)" if sfm.frame == "aligned" else
             "normalised by SfM: z along the cameras' mean up, origin at the points' median, "
             "median camera distance 1 (no metric scale)")
    reference = capture.reference_view or 0
    report = {
        "points": sfm.points, "colors": sfm.colors,
        "registered_views": sfm.registered, "views": len(names),
        "cameras": len(set(groups)),
        "reprojection_error_px": sfm.reprojection_error_px,
        "scale": scale,
        "frame": sfm.frame,
        "alignment_rms_m": sfm.alignment_rms_m,
        "estimated_poses": {str(i): T.tolist() for i, T in enumerate(poses) if T is not None},
        "estimated_intrinsics": fitted[reference].to_json(),
        "estimated_cameras": {str(i): K.to_json() for i, (K, T) in
                              enumerate(zip(fitted, poses, strict=True)) if T is not None},
    }
    return poses, fitted, report


def heldout_index(count: int, choice: int | str, capture: CaptureArtifact, path: Path) -> int:
    """`reference`: the capture's reference view (in the middle of the sim arc, so its
    neighbours surround it and PSNR measures interpolation), or the middle frame of a
    capture that names none; else an index."""
    if choice == "reference":
        reference = capture.reference_view
        return reference if reference is not None else count // 2
    if not isinstance(choice, int) or not -count <= choice < count:
        raise InputError(f"config reconstruct.heldout_view: expected 'reference' or a view "
                         f"index below {count} for {path}, got {choice!r}")
    return choice % count


STAGE = register(Stage(
    name="reconstruct",
    summary="Build the 3DGS world model from the captured views: reconstruct.json.",
    artifact=ReconstructArtifact,
    inputs=(CaptureArtifact,),
    main=main,
    flags=(("--import", "reconstruct.import_ply"),),
))


# The colour gain between two views of one surface past which each view learns its own
# transform: 2% (0.02 in log), about 2.5 grey levels at mid-grey, just over the colour
# noise of a camera's pixel, under which a transform has nothing but noise to learn.
APPEARANCE_GAIN = 0.02


def _appearance_decision(enabled: bool | str, estimated: bool, training: list[Any],
                         cameras: list[Intrinsics]) -> dict[str, Any]:
    """Whether the views learn colour transforms (config reconstruct.appearance.enabled),
    and why. `auto`: a photo set (several cameras, other times of day) does; posed RGB-D
    views do when two of them see one surface with colours apart by more than
    APPEARANCE_GAIN (appearance.relative_gains: auto-exposure, white balance); posed
    views without depth, which cannot be compared so, keep one look (the fox: 28.8 dB held
    out with transforms against 30.9 dB without)."""
    from photoagent.world.appearance import relative_gains

    if enabled != "auto":
        return {"enabled": bool(enabled), "why": "reconstruct.appearance.enabled"}
    if estimated:
        return {"enabled": True, "why": "auto: a photo set, its poses estimated"}
    if any(v.depth is None for v in training):
        return {"enabled": False, "why": "auto: posed views without depth keep one look"}
    gains = relative_gains(training, cameras)
    largest = float(np.abs(np.array(gains)).max()) if gains else 0.0
    return {"enabled": largest > APPEARANCE_GAIN, "largest_gain": round(largest, 4),
            "why": f"auto: two views' colours of one surface differ by a log gain of up to "
                   f"{largest:.3f}, {'over' if largest > APPEARANCE_GAIN else 'within'} "
                   f"{APPEARANCE_GAIN}" + ("" if gains else " (no two views overlap)")}
