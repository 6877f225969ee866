"""The captured views as later stages see them: each view's pose (from the capture, or as
reconstruct estimated it), the reference view, where the capture was aimed, and where
the last view left the simulated arm."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.artifacts import CaptureArtifact, ReconstructArtifact
from photoagent.geometry import Intrinsics, camera_center, optical_axes_convergence
from photoagent.rundir import StageInputs

if TYPE_CHECKING:
    from photoagent.robots.sim import SimStart
    from photoagent.world.coverage import CoverageMap, DepthView
    from photoagent.world.model import WorldModel


@dataclass(frozen=True)
class CaptureViews:
    intrinsics: Intrinsics  # the reference view's camera (refined by SfM when it was a guess)
    poses: list[np.ndarray | None]  # T_world_cam [4, 4] per frame; None: not registered
    reference: int  # the reference view (the baseline photo, azimuth origin)
    cameras: list[Intrinsics]  # each frame's camera (a photo set may mix cameras)

    @property
    def registered(self) -> list[int]:
        return [i for i, T in enumerate(self.poses) if T is not None]

    def focus(self) -> np.ndarray:
        """[3] world: where the registered views' optical axes converge."""
        return optical_axes_convergence([self.poses[i] for i in self.registered])

    def distance_to(self, point: np.ndarray) -> float:
        """Median camera distance to `point` [3]."""
        return float(np.median([np.linalg.norm(camera_center(self.poses[i]) - point)
                                for i in self.registered]))


def capture_views(capture: CaptureArtifact, world: ReconstructArtifact | None) -> CaptureViews:
    """The views with the poses and cameras the world model was built with."""
    frames = capture.frames
    cameras = [Intrinsics.from_json((f.intrinsics or capture.intrinsics).model_dump())
               for f in frames]
    poses = [None if f.T_world_cam is None else np.array(f.T_world_cam) for f in frames]
    estimated = world.estimated_poses if world is not None else None
    if estimated:
        poses = [np.array(estimated[str(i)]) if str(i) in estimated else None
                 for i in range(len(frames))]
        refined = world.estimated_cameras or {}
        cameras = [Intrinsics.from_json(refined[str(i)].model_dump()) if str(i) in refined
                   else K for i, K in enumerate(cameras)]
        if world.estimated_intrinsics is not None and not refined:
            cameras = [Intrinsics.from_json(world.estimated_intrinsics.model_dump())] * len(frames)
    reference = capture.reference_view or 0
    if poses[reference] is None:
        reference = next(i for i, T in enumerate(poses) if T is not None)
    return CaptureViews(cameras[reference], poses, reference, cameras)


def load_depth_views(capture: CaptureArtifact, world: ReconstructArtifact, cv: CaptureViews,
                     inputs: StageInputs) -> tuple[dict[int, Any], Intrinsics, str]:
    """The registered views with depth, and the reference view's camera: the capture's
    depth, or the world model's rendered depth when the capture has none, each view at
    the world model's resolution (its longer side; a view of another camera has its own
    `View.K`)."""
    from photoagent.images import read_depth, read_rgb
    from photoagent.perception.detect import View

    frames = capture.frames
    if all(f.depth is not None for f in frames) and not world.estimated_poses:
        size = capture.intrinsics.size
        views = {i: View(read_rgb(inputs.file(frames[i].rgb), size),
                         read_depth(inputs.file(frames[i].depth), size), cv.poses[i])
                 for i in cv.registered}
        return views, cv.intrinsics, "capture"
    import cv2

    from photoagent.world.model import WorldModel

    model = WorldModel.load(inputs, world)
    K = cv.intrinsics.scaled(*model.resolution)
    views = {}
    for i in cv.registered:
        own = cv.cameras[i].within(max(model.resolution))
        out = model.render(cv.poses[i], own)
        depth = np.where(out.alpha > 0.7, out.depth, 0.0).astype(np.float32)
        rgb = cv2.resize(read_rgb(inputs.file(frames[i].rgb), cv.cameras[i].size), own.size,
                         interpolation=cv2.INTER_AREA)
        views[i] = View(rgb, depth, cv.poses[i], None if own == K else own)
    return views, K, "world model"


def coverage_depth_views(model: WorldModel, capture: CaptureArtifact,
                         world: ReconstructArtifact, cv: CaptureViews, inputs: StageInputs,
                         width: int, min_alpha: float) -> tuple[list[DepthView], str]:
    """The registered capture views with the depth coverage checks against, at `width`
    pixels across, each with its own camera (`cv.cameras`), and where that depth came
    from. The capture's own depth when every view has it and its poses are the capture's
    (SfM's poses have their own scale), its holes (dark, shiny, too near) filled by the
    world model's render at the view; otherwise the world model's render at each view
    (alpha >= `min_alpha`)."""
    import cv2

    from photoagent.images import read_depth
    from photoagent.world.coverage import DepthView, small_camera

    frames = capture.frames
    measured = (all(frames[i].depth is not None for i in cv.registered)
                and not world.estimated_poses)
    views = []
    for i in cv.registered:
        small = small_camera(cv.cameras[i], width)
        rendered = model.render(cv.poses[i], small)
        depth = np.where(rendered.alpha >= min_alpha, rendered.depth, 0.0).astype(np.float32)
        if measured:
            sensed = read_depth(inputs.file(frames[i].depth), cv.cameras[i].size)
            sensed = cv2.resize(sensed, small.size, interpolation=cv2.INTER_NEAREST)
            depth = np.where(sensed > 0, sensed, depth)
        views.append(DepthView(cv.poses[i], small, depth))
    return views, "capture depth (holes: world model)" if measured else "world model"


def coverage_map(model: WorldModel, capture: CaptureArtifact, world: ReconstructArtifact,
                 cv: CaptureViews, inputs: StageInputs, conf: dict[str, Any]
                 ) -> tuple[CoverageMap, str]:
    """The coverage map of config `solve.coverage` over the capture views
    (`coverage_depth_views`) with the world model's sky shell, and where its depth came
    from."""
    from photoagent.world.coverage import CoverageMap, SkyShell

    views, source = coverage_depth_views(model, capture, world, cv, inputs, conf["width"],
                                         conf["min_alpha"])
    sky = (None if world.sky is None else
           SkyShell(np.array(world.sky.center), world.sky.radius))
    return CoverageMap.from_config(model, views, conf, sky), source


def sim_arm_start(capture: CaptureArtifact, run_dir: Path) -> SimStart | None:
    """Where the sim driver's arm starts (photoagent/robots/sim.py): the capture's scene,
    the bases and joints of its views (the last is where the arm is) and what it saw
    (the capture's depth in `run_dir` with the poses it believes, the base lidar's scans);
    None when the capture is not simulated."""
    from photoagent.images import read_depth
    from photoagent.robots.occlusion import DepthView, LidarScan
    from photoagent.robots.sim import SimStart

    if capture.source != "sim" or capture.scene is None or not capture.views:
        return None
    bases = [np.array([v.base[0], v.base[1], math.radians(v.base[2])]) for v in capture.views]
    scans = [LidarScan(base[:2], np.array(v.base_scan).reshape(-1, 2))
             for base, v in zip(bases, capture.views, strict=True)]
    K = Intrinsics.from_json(capture.intrinsics.model_dump())
    views = [DepthView(read_depth(run_dir / f.depth, capture.intrinsics.size),
                       np.array(f.T_world_cam), K)
             for f in capture.frames if f.depth is not None and f.T_world_cam is not None]
    joints = [np.array(v.joints) for v in capture.views]
    return SimStart(capture.scene, capture.seed, bases, joints, scans, views)
