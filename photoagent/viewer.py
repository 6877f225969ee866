"""A run directory in the browser: the world model's Gaussians, the capture cameras, T0,
T* and the reflect candidates in a viser scene (`photoagent view RUN`).

Only what the run's stages have written is shown; a stage that has not run is left out
and named in `RunScene.left_out`. A stale artifact (an input changed since it was made)
is shown as it is and named in `RunScene.notes`. Nothing here writes to the run.

Frames: the world is z up (viser's default up direction too) and our cameras are OpenCV
(x right, y down, z forward), which is also the convention of viser's camera frusta
(client/src/CameraFrustumVariants.tsx draws the image plane at +z with its top edge
towards -y), so a pose T_world_cam carries over as it is (`viser_pose`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from photoagent.artifacts import (
    CaptureArtifact,
    DetectionsArtifact,
    IntentArtifact,
    ReconstructArtifact,
    ReflectArtifact,
    SolveArtifact,
)
from photoagent.errors import InputError, StaleArtifact
from photoagent.geometry import Intrinsics, camera_center, matrix_to_quat_wxyz
from photoagent.rundir import Artifact, load_artifact

if TYPE_CHECKING:
    import viser

    from photoagent.views import CaptureViews
    from photoagent.world.gaussians import Gaussians

_A = TypeVar("_A", bound=Artifact)

THUMBNAIL_WIDTH = 160  # px: capture and candidate images drawn on their frusta
CAPTURE_COLOR = (120, 120, 120)
T0_COLOR = (255, 140, 0)  # orange: the closed-form pose of solve
T_STAR_COLOR = (0, 200, 80)  # green: the chosen pose
CANDIDATE_LOW, CANDIDATE_HIGH = (70, 90, 200), (250, 220, 40)  # blue to yellow by score


@dataclass(frozen=True)
class Splats:
    """Gaussians as viser draws them: centres [N, 3] world, covariances [N, 3, 3] world,
    RGB [N, 3] in [0, 1] (the SH DC term), opacities [N, 1] in (0, 1)."""

    centers: np.ndarray
    covariances: np.ndarray
    rgbs: np.ndarray
    opacities: np.ndarray


@dataclass(frozen=True)
class Camera:
    """One frustum: a pose T_world_cam [4, 4] (OpenCV camera), its camera, a colour and
    an optional thumbnail [h, w, 3] uint8."""

    name: str  # scene-tree path, e.g. /capture/0003
    T_world_cam: np.ndarray
    intrinsics: Intrinsics
    color: tuple[int, int, int]
    image: np.ndarray | None = None


@dataclass
class RunScene:
    """What `photoagent view` shows of one run directory."""

    run_dir: Path
    focus: np.ndarray  # [3] world: where the viewer looks first
    reference: np.ndarray  # T_world_cam [4, 4] of the reference capture view
    splats: Splats | None = None
    cameras: list[Camera] = field(default_factory=list)
    labels: list[tuple[str, str, np.ndarray]] = field(default_factory=list)  # name, text, [3]
    shown: list[str] = field(default_factory=list)  # e.g. "8 capture cameras"
    left_out: list[str] = field(default_factory=list)  # e.g. "reflect (not run)"
    notes: list[str] = field(default_factory=list)  # e.g. stale artifacts

    def scale(self) -> float:
        """m: a length for frusta, a twentieth of the median camera distance to the focus."""
        distances = [np.linalg.norm(camera_center(c.T_world_cam) - self.focus)
                     for c in self.cameras]
        return 0.05 * float(np.median(distances))


def viser_pose(T_world_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """viser's (wxyz [4], position [3]) of a scene node placed at the camera pose
    T_world_cam [4, 4] (OpenCV camera, world z up). viser's node transform is
    R_parent_local as a w, x, y, z quaternion and its frusta are OpenCV cameras, so the
    camera-to-world rotation is the quaternion as it is."""
    T = np.asarray(T_world_cam, dtype=float)
    return matrix_to_quat_wxyz(T[:3, :3]), T[:3, 3].copy()


def splats_of(g: Gaussians) -> Splats:
    """The covariance R S S^T R^T of each Gaussian (R from its normalised quaternion, S its
    scales), its colour from the SH DC term (3DGS's 0.5 offset, clipped to [0, 1]) and its
    opacity through the sigmoid. View-dependent SH terms are dropped: viser draws one
    colour per splat."""
    from photoagent.world.gaussians import SH_C0
    from photoagent.world.rasterize import quat_to_rotmat

    R = quat_to_rotmat(g.quats.detach().float()).numpy().astype(np.float64)
    scales = np.exp(g.log_scales.detach().numpy().astype(np.float64))
    M = R * scales[:, None, :]  # R @ diag(s)
    rgb = np.clip(0.5 + SH_C0 * g.sh[:, 0].detach().numpy(), 0.0, 1.0)
    opacity = 1.0 / (1.0 + np.exp(-g.opacity_logits.detach().numpy().astype(np.float64)))
    return Splats(g.means.detach().numpy().astype(np.float32), M @ M.transpose(0, 2, 1),
                  rgb.astype(np.float32), opacity[:, None].astype(np.float32))


def load_run_scene(run_dir: Path) -> RunScene:
    """Read whichever stages of `run_dir` have run. A missing capture is an InputError
    (there is nothing to show); a missing later stage is left out."""
    from photoagent.views import capture_views

    stages = _Stages(run_dir)
    capture = stages.load(CaptureArtifact)
    if capture is None:
        raise InputError(f"{run_dir / CaptureArtifact.FILE}: missing, nothing to show; "
                         f"run `photoagent capture {run_dir}` first")
    world = stages.load(ReconstructArtifact)
    if world is None and all(f.T_world_cam is None for f in capture.frames):
        raise InputError(f"{run_dir / CaptureArtifact.FILE}: no frame has a pose (field "
                         f"'frames[].T_world_cam'), nothing to place; run `photoagent "
                         f"reconstruct {run_dir}` to estimate them")
    views = capture_views(capture, world)
    splats, shown = None, []
    if world is not None:
        from photoagent.world.gaussians import read_ply

        gaussians, _ = read_ply(_file(run_dir, world.gaussians, ReconstructArtifact))
        splats = splats_of(gaussians)
        shown.append(f"{len(gaussians)} Gaussians")
    scene = RunScene(run_dir, _focus(views, splats), views.poses[views.reference], splats,
                     shown=shown, left_out=stages.left_out, notes=stages.notes)
    for i in views.registered:
        frame = capture.frames[i]
        scene.cameras.append(Camera(
            f"/capture/{i:04d}", views.poses[i], views.cameras[i], CAPTURE_COLOR,
            _thumbnail(_file(run_dir, frame.rgb, CaptureArtifact))))
    unposed = len(capture.frames) - len(views.registered)
    scene.shown.append(f"{len(views.registered)} capture cameras"
                       + (f" ({unposed} without a pose)" if unposed else ""))

    detections = stages.load(DetectionsArtifact)
    intent = stages.load(IntentArtifact)
    if detections is not None:
        anchor = intent.anchor if intent is not None else None
        for o in detections.objects:
            text = f"anchor: {o.label}" if o.id == anchor else o.label
            scene.labels.append((f"/detect/{o.id}", text, np.array(o.center_world)))
        scene.shown.append(f"{len(detections.objects)} detected objects"
                           + (f", anchor {anchor}" if anchor else ""))

    solved = stages.load(SolveArtifact)
    reflected = stages.load(ReflectArtifact)
    K = views.intrinsics
    if solved is not None:
        scene.cameras.append(Camera("/solve/T0", np.array(solved.T0), K, T0_COLOR))
        scene.shown.append("T0")
    if reflected is not None:
        scene.cameras.append(Camera("/reflect/T_star", np.array(reflected.T_star), K,
                                    T_STAR_COLOR))
        scene.shown.append("T* (reflect)")
        candidates = _candidates(run_dir, reflected, K)
        scene.cameras.extend(candidates)
        scene.shown.append(f"{len(candidates)} reflect candidates")
        unposed = sum(len(it.candidates) for it in reflected.iterations) - len(candidates)
        if unposed:
            scene.left_out.append(f"{unposed} reflect candidates (reflect.json records no "
                                  f"pose for them: rerun `photoagent reflect {run_dir}`)")
    elif solved is not None:
        scene.cameras.append(Camera("/solve/T_star", np.array(solved.T_star), K, T_STAR_COLOR))
        scene.shown.append("T* (solve; reflect has not refined it)")
    return scene


RESOLVE_SECONDS = 5.0  # a host name that takes longer to resolve is refused


def check_address(host: str, port: int) -> None:
    """Refuse (InputError) a `port` outside 0-65535 and a `host` that is no address of
    this machine (an IP address that is not one of its own, a name that does not resolve
    within RESOLVE_SECONDS), before a server thread would fail on them or hang."""
    import concurrent.futures
    import socket

    if not 0 <= port <= 65535:
        raise InputError(f"--port {port}: expected a port from 0 to 65535")
    pool = concurrent.futures.ThreadPoolExecutor(1)
    try:
        found = pool.submit(socket.getaddrinfo, host, None, type=socket.SOCK_STREAM)
        family, *_, address = found.result(timeout=RESOLVE_SECONDS)[0]
    except concurrent.futures.TimeoutError:
        raise InputError(f"--host {host}: did not resolve within {RESOLVE_SECONDS:.0f} s"
                         ) from None
    except (socket.gaierror, UnicodeError) as e:
        raise InputError(f"--host {host}: not an address or a known host name ({e})") from None
    finally:
        pool.shutdown(wait=False)
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((address[0], 0))
        except OSError as e:
            raise InputError(f"--host {host}: not an address of this machine "
                             f"({e.strerror})") from None


def show(scene: RunScene, host: str = "127.0.0.1", port: int = 8080) -> viser.ViserServer:
    """Start a viser server on `host`:`port` (the next free port when it is taken; 0: any
    free one; `server.get_port()` tells which) with `scene` in it; it serves from a
    background thread until `server.stop()`. The address is checked first (check_address)."""
    import viser

    check_address(host, port)
    server = viser.ViserServer(host=host, port=port, label=f"PhotoAgent: {scene.run_dir.name}",
                               verbose=False)
    # No share button: a share URL would send the run through viser's public tunnel.
    server.gui.configure_theme(show_share_button=False)
    server.scene.set_up_direction("+z")
    if scene.splats is not None:
        s = scene.splats
        server.scene.add_gaussian_splats("/world/gaussians", centers=s.centers,
                                         covariances=s.covariances, rgbs=s.rgbs,
                                         opacities=s.opacities)
    size = scene.scale()
    for camera in scene.cameras:
        wxyz, position = viser_pose(camera.T_world_cam)
        K = camera.intrinsics
        server.scene.add_camera_frustum(
            camera.name, fov=2 * math.atan(K.height / (2 * K.fy)), aspect=K.width / K.height,
            scale=size * (0.5 if camera.name.startswith("/reflect/candidates/") else 1.0),
            thickness=0.02 * size, color=camera.color, image=camera.image,
            wxyz=wxyz, position=position)
    for name, text, position in scene.labels:
        server.scene.add_label(name, text, position=position)
    # Start on the reference view's side, farther and higher: the focus in the middle,
    # the reference camera's frustum below it rather than in front of it.
    offset = camera_center(scene.reference) - scene.focus
    eye = scene.focus + 1.5 * offset + np.array([0.0, 0.0, 0.75 * np.linalg.norm(offset)])
    server.initial_camera.position = tuple(eye)
    server.initial_camera.look_at = tuple(scene.focus)
    server.initial_camera.up = (0.0, 0.0, 1.0)
    return server


def serve(run_dir: Path, host: str = "127.0.0.1", port: int = 8080) -> viser.ViserServer:
    """`show(load_run_scene(run_dir), host, port)`: the run in a viser server that serves
    from a background thread until `server.stop()`."""
    return show(load_run_scene(run_dir), host, port)


class _Stages:
    """Reads a run's artifacts, noting the stages that have not run and the stale ones."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = run_dir
        self.left_out: list[str] = []  # e.g. "reflect (not run)"
        self.notes: list[str] = []  # stale artifacts, shown as they are

    def load(self, cls: type[_A]) -> _A | None:
        """The artifact, or None when its stage has not run."""
        if not (self.run_dir / cls.FILE).exists():
            self.left_out.append(f"{cls.STAGE} (not run)")
            return None
        try:
            return load_artifact(self.run_dir, cls)
        except StaleArtifact as e:
            self.notes.append(str(e))
            return load_artifact(self.run_dir, cls, check_inputs=False)


def _focus(views: CaptureViews, splats: Splats | None) -> np.ndarray:
    """[3] world: where the capture was aimed (its optical axes' convergence); where they
    do not converge (one view, parallel views), the Gaussians' median, else a point 1 m
    in front of the reference view."""
    try:
        return views.focus()
    except ValueError:
        if splats is not None and len(splats.centers):
            return np.median(splats.centers, axis=0).astype(float)
        T = views.poses[views.reference]
        return T[:3, 3] + T[:3, 2]


def _file(run_dir: Path, rel_path: str, maker: type[Artifact]) -> Path:
    path = run_dir / rel_path
    if not path.is_file():
        raise InputError(f"{path}: missing, though {maker.FILE} names it; rerun "
                         f"`photoagent {maker.STAGE} {run_dir} --force`")
    return path


def _thumbnail(path: Path) -> np.ndarray:
    """[h, w, 3] uint8 RGB, THUMBNAIL_WIDTH wide (images are sent to every browser)."""
    import cv2

    from photoagent.images import read_rgb

    rgb = read_rgb(path)
    height = max(1, round(rgb.shape[0] * THUMBNAIL_WIDTH / rgb.shape[1]))
    return cv2.resize(rgb, (THUMBNAIL_WIDTH, height), interpolation=cv2.INTER_AREA)


def _candidates(run_dir: Path, reflected: ReflectArtifact, K: Intrinsics) -> list[Camera]:
    """Every scored candidate of every iteration as a small frustum at the pose reflect
    rendered it from, coloured by score; a candidate of a reflect.json that records no
    pose (one made before poses were recorded) is left out."""
    scores = [c.score for it in reflected.iterations for c in it.candidates]
    low, high = min(scores, default=0.0), max(scores, default=1.0)
    cameras = []
    for i, it in enumerate(reflected.iterations):
        for j, c in enumerate(it.candidates):
            if c.T_world_cam is None:
                continue
            share = (c.score - low) / (high - low) if high > low else 1.0
            color = tuple(int(round(a + share * (b - a)))
                          for a, b in zip(CANDIDATE_LOW, CANDIDATE_HIGH, strict=True))
            cameras.append(Camera(f"/reflect/candidates/{i:02d}_{j}", np.array(c.T_world_cam),
                                  K, color,
                                  _thumbnail(_file(run_dir, c.image, ReflectArtifact))))
    return cameras
