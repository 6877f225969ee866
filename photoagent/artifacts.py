"""One pydantic model per stage artifact, with the fields of DESIGN.md §2 that other
stages and tools rely on. Stages add fields freely (extra fields are kept), but every
field another stage reads is declared here with its type and range, so a bad value is
refused by whichever stage reads the file first, naming the file, the field, the value
and what was expected. Renaming a field is a schema version bump.

Every number is finite. Poses are `T_world_cam`-style 4x4 nested lists, row-major,
checked to be rigid; image coordinates are normalised, (0, 0) top-left, (1, 1)
bottom-right.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from photoagent.errors import InputError
from photoagent.rundir import Artifact


def _check_rigid(m: list[list[float]]) -> list[list[float]]:
    T = np.asarray(m, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"expected a 4x4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError("expected finite numbers in the 4x4 pose")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6):
        raise ValueError("expected a last row of [0, 0, 0, 1]")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise ValueError("expected a rotation (orthonormal, det +1) in the top-left 3x3")
    return m


Pose = Annotated[list[list[float]], AfterValidator(_check_rigid)]
Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Unit = Annotated[float, Field(ge=0, le=1)]
Degrees = Annotated[float, Field(ge=-360, le=360)]
Elevation = Annotated[float, Field(ge=-90, le=90)]
RelativePath = Annotated[str, Field(min_length=1)]  # relative to the run directory


class _Record(BaseModel):
    model_config = ConfigDict(extra="allow", allow_inf_nan=False)


class IntrinsicsRecord(_Record):
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of every frame recorded with these intrinsics."""
        return self.width, self.height


class CaptureFrame(_Record):
    rgb: RelativePath
    depth: RelativePath | None = None  # uint16 PNG in millimetres, when the source has depth
    T_world_cam: Pose | None = None  # None when the source has no poses (reconstruct estimates)
    # This frame's camera where a photo set mixes cameras; None: the capture's `intrinsics`
    intrinsics: IntrinsicsRecord | None = None


class ArmView(_Record):
    """Where the simulated arm stood for one captured view."""

    base: Vec3  # mobile base x, y (m), yaw (deg)
    joints: Annotated[list[float], Field(min_length=1)]  # rad
    pos_err_m: float = Field(ge=0)  # IK: the camera's distance from the view asked for
    rot_err_deg: float = Field(ge=0)
    # The base's planar lidar there: obstacle hits [x, y] world (m), placed with the base
    # pose the robot believes.
    base_scan: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        default_factory=list)


class CaptureArtifact(Artifact):
    STAGE = "capture"
    FILE = "capture/capture.json"
    VERSION = 3  # 2: the scene file is an input; `calibrated`, `reference_view`, `views`
    #             3: sim frames as the sensor reports them, poses as the robot believes
    #                them (truth/ holds the true ones), `views[].base_scan`; optional
    #                `frames[].intrinsics` and `frames[].camera` (photo sets from several
    #                cameras) came later, leaving every version 3 file as it was

    intrinsics: IntrinsicsRecord  # the reference view's camera (every frame's, unless its own)
    frames: list[CaptureFrame] = Field(min_length=1)
    source: str
    scene: str | None = None
    seed: int = Field(0, ge=0)  # the scene variant (sim)
    metric: bool = True  # poses and depth in metres
    calibrated: bool = True  # False: the intrinsics are a guess SfM may refine
    reference_view: int | None = Field(None, ge=0)  # index into frames: the baseline view
    views: list[ArmView] = Field(default_factory=list)  # sim: the arm per view
    truth: RelativePath | None = None  # sim: the scene's ground truth (for the judge)

    @model_validator(mode="after")
    def _reference_is_a_frame(self) -> CaptureArtifact:
        if self.reference_view is not None and self.reference_view >= len(self.frames):
            raise ValueError(f"reference_view {self.reference_view} names no frame "
                             f"(there are {len(self.frames)})")
        return self

    def key_figure(self) -> str:
        return f"{len(self.frames)} views {self.intrinsics.width}x{self.intrinsics.height}"


class HeldOut(_Record):
    psnr: float
    ssim: float
    views: list[Annotated[int, Field(ge=0)]]
    covisible: float | None = None  # share of the view's pixels a training view saw
    psnr_covisible: float | None = None  # PSNR over those pixels


class SkyRecord(_Record):
    gaussians: int = Field(ge=0)
    radius: float = Field(gt=0)  # world units, from `center`
    center: Vec3


class ReconstructArtifact(Artifact):
    STAGE = "reconstruct"
    FILE = "reconstruct/reconstruct.json"
    VERSION = 1

    num_gaussians: int = Field(ge=0)
    heldout: HeldOut
    init: str  # rgbd-fusion, triangulation, sfm
    gaussians: RelativePath = "reconstruct/gaussians.ply"
    points: RelativePath = "reconstruct/points.ply"
    resolution: Annotated[list[Annotated[int, Field(gt=0)]], Field(min_length=2, max_length=2)]
    background: Annotated[list[Unit], Field(min_length=3, max_length=3)]  # RGB
    metric: bool = True  # False: an SfM frame without metric scale
    # SfM only: poses (by frame index) and intrinsics it estimated: the reference view's
    # camera, and every registered frame's (by frame index)
    estimated_poses: dict[str, Pose] | None = None
    # The sky shell (world/init.py sky_shell) of a capture without depth; None: none
    sky: SkyRecord | None = None
    estimated_intrinsics: IntrinsicsRecord | None = None
    estimated_cameras: dict[str, IntrinsicsRecord] | None = None

    def key_figure(self) -> str:
        seen = (f", {self.heldout.psnr_covisible:.1f} dB where the capture saw"
                if self.heldout.psnr_covisible is not None else "")
        return f"{self.num_gaussians} gaussians, held-out PSNR {self.heldout.psnr:.1f} dB{seen}"


class DetectedObject(_Record):
    id: Annotated[str, Field(min_length=1)]
    label: str
    score: Unit
    bbox_xyxy: Annotated[list[Unit], Field(min_length=4, max_length=4)]  # clipped to the view
    center_uv: Vec2  # may lie outside [0, 1] for an object cut by the frame
    center_world: Vec3
    extent: Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=3, max_length=3)]
    facing_yaw_deg: Degrees | None = None
    # World (m): the face's surface at its centre, from the faces found on the object
    # (detect), the anchor for a portrait; None without a face or depth on it.
    head_world: Vec3 | None = None
    in_reference_view: bool = True  # False: behind the reference camera (no box)
    truncated: bool = False  # cut by the reference view's frame

    @model_validator(mode="after")
    def _box_ordered(self) -> DetectedObject:
        x0, y0, x1, y1 = self.bbox_xyxy
        if x0 > x1 or y0 > y1:
            raise ValueError(f"bbox_xyxy {self.bbox_xyxy} is not (x0, y0, x1, y1) with "
                             "x0 <= x1 and y0 <= y1")
        return self


class SupportPlane(_Record):
    horizontal: bool
    height: float | None = None  # world z (m) of a horizontal plane


class DetectionsArtifact(Artifact):
    STAGE = "detect"
    FILE = "detect/detections.json"
    VERSION = 1

    view: int = Field(ge=0)  # index of the capture frame the 2D boxes refer to
    objects: list[DetectedObject]
    planes: list[SupportPlane] = Field(default_factory=list)
    backend: str = ""  # the detector that labelled the objects
    # True when the labels came from the simulator's truth (the `sim` backend): an
    # ablation, never what a real robot knows (DESIGN.md §6); figures made with it say so.
    oracle: bool = False

    @model_validator(mode="after")
    def _ids_unique(self) -> DetectionsArtifact:
        ids = [o.id for o in self.objects]
        if len(set(ids)) != len(ids):
            raise ValueError(f"objects: ids must be unique, got {ids}")
        return self

    def object(self, object_id: str, file: str, field: str) -> DetectedObject:
        """The detection `object_id`, named by `field` of `file`; an InputError when none is."""
        for o in self.objects:
            if o.id == object_id:
                return o
        known = ", ".join(o.id for o in self.objects) or "none"
        raise InputError(f"{file}: field '{field}' is {object_id!r}, expected the id of an "
                         f"object in {self.FILE} ({known})")

    def key_figure(self) -> str:
        return f"{len(self.objects)} objects"


class Constraints(_Record):
    """g = (u*, v*, s, theta, phi) of Sec. III-B: where the anchor goes in the frame
    (normalised), how large it gets relative to the reference view, and the view direction
    around it (DESIGN.md §3)."""

    u: Unit
    v: Unit
    s: float = Field(gt=0, le=100)
    theta_deg: Degrees
    phi_deg: Elevation


class Placement(BaseModel):
    """Where an object's centre should land, normalised image coordinates."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    object: str = Field(description="id of an object in the detections")
    u: float = Field(ge=0, le=1)
    v: float = Field(ge=0, le=1)
    region: list[Unit] | None = Field(
        None, min_length=4, max_length=4,
        description="u0, v0, u1, v1: the box the centre must fall in (a quadrant, a third)")
    name: str = Field("", description="the placement in words, e.g. 'upper-right quadrant'")

    @model_validator(mode="after")
    def _region_ordered(self) -> Placement:
        if self.region is not None and (self.region[0] > self.region[2]
                                        or self.region[1] > self.region[3]):
            raise ValueError(f"region {self.region} is not (u0, v0, u1, v1) with u0 <= u1 "
                             "and v0 <= v1")
        return self

    def miss(self, center: tuple[float, float], margin: float = 0.06) -> float:
        """How far a normalised centre (u, v) is from where it should be: 0 inside the
        region shrunk by `margin`, at most to its middle (the target point when there is
        no region)."""
        u0, v0, u1, v1 = self.region or (self.u, self.v, self.u, self.v)
        mu, mv = min(margin, (u1 - u0) / 2), min(margin, (v1 - v0) / 2)
        du = max(u0 + mu - center[0], 0.0, center[0] - (u1 - mu))
        dv = max(v0 + mv - center[1], 0.0, center[1] - (v1 - mv))
        return math.hypot(du, dv)


class Criteria(BaseModel):
    """What the critic checks a view against."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    shot: str = Field(description="extreme close-up, close-up, medium close-up, medium, "
                                  "full or wide")
    target_fill: float = Field(gt=0, description="share of the frame's limiting side the "
                               "framed part of the anchor should span")
    anchor_whole: bool = Field(description="the whole anchor must be in frame")
    in_frame: list[str] = Field(default_factory=list, description="ids that must be in frame")
    out_of_frame: list[str] = Field(default_factory=list,
                                    description="ids that should stay out of frame")
    placements: list[Placement] = Field(
        default_factory=list, description="target placements: the anchor's first, then "
        "other objects the instruction places")
    min_elevation_deg: Elevation | None = Field(None, description="for views from above")
    # The view direction the words ask for, in the anchor's frame (DESIGN.md §3): "from
    # the front", "a back view" (theta), "at eye level", "from above" (phi); None where
    # the words name none and the view may turn freely.
    worded_theta_deg: Degrees | None = Field(None, description="the worded azimuth")
    worded_phi_deg: Elevation | None = Field(None, description="the worded elevation")


class IntentArtifact(Artifact):
    STAGE = "parse-intent"
    FILE = "parse-intent/intent.json"
    VERSION = 1

    anchor: Annotated[str, Field(min_length=1)]  # id of an object in detections.json
    g: Constraints
    criteria: Criteria
    reasoning: str | dict[str, Any]
    backend: str
    instruction: str = ""
    group: list[str] = Field(default_factory=list)  # ids framed together with the anchor
    anchor_point_world: Vec3 | None = None  # the point g is about (default: its centre)
    anchor_facing_yaw_deg: Degrees | None = None  # psi of DESIGN.md §3
    # A follow-up's (photoagent refine): how far solve and reflect may move its view
    # (reasoning/refine.py ViewBounds); None: free.
    view_bounds: dict[str, float | None] | None = None

    def key_figure(self) -> str:
        return f"anchor {self.anchor} ({self.backend})"


class SphericalRecord(_Record):
    rho: float = Field(gt=0, le=100)
    theta_deg: Degrees
    phi_deg: Elevation


class ServoRecord(_Record):
    iterations: int = Field(ge=0)
    final_error_px: float = Field(ge=0)


class SolveArtifact(Artifact):
    STAGE = "solve"
    FILE = "solve/solve.json"
    VERSION = 1

    T0: Pose
    T_star: Pose
    x_star: SphericalRecord
    servo: ServoRecord

    def key_figure(self) -> str:
        return f"servo {self.servo.final_error_px:.2f} px in {self.servo.iterations}"


class Candidate(_Record):
    x: SphericalRecord
    score: float
    explanation: str
    image: str
    T_world_cam: Pose | None = None  # where it was rendered from (files before it: none)


class ReflectIteration(_Record):
    candidates: list[Candidate] = Field(min_length=1)
    best: int = Field(ge=0)  # index into candidates

    @model_validator(mode="after")
    def _best_is_a_candidate(self) -> ReflectIteration:
        if self.best >= len(self.candidates):
            raise ValueError(f"best {self.best} names no candidate "
                             f"(there are {len(self.candidates)})")
        return self


class ChosenCandidate(_Record):
    image: RelativePath  # the world model's render at T*
    score: float
    explanation: str


class ReflectArtifact(Artifact):
    STAGE = "reflect"
    FILE = "reflect/reflect.json"
    VERSION = 3  # 2: `gate`, solve's T* kept unless a candidate beats it by reflect.margin;
    #              3: the critic measures silhouettes (`critic_measures`: how, by object)

    iterations: list[ReflectIteration]
    x_star: SphericalRecord
    T_star: Pose
    chosen: ChosenCandidate

    def key_figure(self) -> str:
        best = max((c.score for it in self.iterations for c in it.candidates), default=0.0)
        return f"best score {best:.2f} in {len(self.iterations)} iterations"


class ExecuteArtifact(Artifact):
    STAGE = "execute"
    FILE = "execute/execute.json"
    VERSION = 4  # 2: sim: a planned trajectory, execute/truth/pose.json for the judge;
    #              3: moves; 4: moves count the views capture --more took (`moves_by`)

    driver: str
    dry_run: bool
    T_target: Pose
    T_reached: Pose | None = None  # None on a dry run
    joints: list[float] | None = None
    pos_err_m: float | None = Field(None, ge=0)
    rot_err_deg: float | None = Field(None, ge=0)
    photo: str | None = None
    # motions sent to the arm: the first, its replans, registration's corrections, and the
    # views capture --more took before (to search, to look first)
    moves: int = Field(0, ge=0)

    def key_figure(self) -> str:
        guidance = (self.model_extra or {}).get("guidance")
        if guidance:  # handheld: what the person holding the camera needs to know
            return f"{self.driver}: {guidance['text']}"
        if self.pos_err_m is None:
            return f"{self.driver}, dry run"
        return f"{self.driver}, {1000 * self.pos_err_m:.1f} mm, {self.rot_err_deg:.2f} deg"


PIPELINE_ARTIFACTS: dict[str, type[Artifact]] = {
    cls.STAGE: cls
    for cls in (
        CaptureArtifact,
        ReconstructArtifact,
        DetectionsArtifact,
        IntentArtifact,
        SolveArtifact,
        ReflectArtifact,
        ExecuteArtifact,
    )
}
