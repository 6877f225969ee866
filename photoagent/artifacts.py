"""One pydantic model per stage artifact, with the fields of DESIGN.md §2 that other
stages and tools rely on. Stages add fields freely (extra fields are kept); renaming one
of these is a schema version bump.

Poses are `T_world_cam`-style 4x4 nested lists, row-major, checked to be rigid;
image coordinates are normalised to [0, 1].
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from photoagent.rundir import Artifact


def _check_rigid(m: list[list[float]]) -> list[list[float]]:
    T = np.asarray(m, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"expected a 4x4 matrix, got shape {T.shape}")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6):
        raise ValueError("expected a last row of [0, 0, 0, 1]")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise ValueError("expected a rotation (orthonormal, det +1) in the top-left 3x3")
    return m


Pose = Annotated[list[list[float]], AfterValidator(_check_rigid)]
Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class _Record(BaseModel):
    model_config = ConfigDict(extra="allow")


class IntrinsicsRecord(_Record):
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float


class CaptureFrame(_Record):
    rgb: str  # path relative to the run directory
    depth: str | None = None  # uint16 PNG in millimetres, when the source has depth
    T_world_cam: Pose | None = None  # None when the source has no poses (reconstruct estimates)


class CaptureArtifact(Artifact):
    STAGE = "capture"
    FILE = "capture/capture.json"
    VERSION = 2  # 2: the scene file is an input; `calibrated`, `reference_view`, `views`

    intrinsics: IntrinsicsRecord
    frames: list[CaptureFrame] = Field(min_length=1)
    source: str
    scene: str | None = None

    def key_figure(self) -> str:
        return f"{len(self.frames)} views {self.intrinsics.width}x{self.intrinsics.height}"


class HeldOut(_Record):
    psnr: float
    ssim: float
    views: list[int]
    covisible: float | None = None  # share of the view's pixels a training view saw
    psnr_covisible: float | None = None  # PSNR over those pixels


class ReconstructArtifact(Artifact):
    STAGE = "reconstruct"
    FILE = "reconstruct/reconstruct.json"
    VERSION = 1

    num_gaussians: int = Field(ge=0)
    heldout: HeldOut
    init: str  # rgbd-fusion, triangulation, sfm

    def key_figure(self) -> str:
        seen = (f", {self.heldout.psnr_covisible:.1f} dB where the capture saw"
                if self.heldout.psnr_covisible is not None else "")
        return f"{self.num_gaussians} gaussians, held-out PSNR {self.heldout.psnr:.1f} dB{seen}"


class DetectedObject(_Record):
    id: str
    label: str
    score: float
    bbox_xyxy: Annotated[list[float], Field(min_length=4, max_length=4)]  # normalised
    center_uv: Vec2  # normalised
    center_world: Vec3
    extent: Vec3  # metres
    facing_yaw_deg: float | None = None


class DetectionsArtifact(Artifact):
    STAGE = "detect"
    FILE = "detect/detections.json"
    VERSION = 1

    view: int  # index of the capture frame the 2D boxes refer to
    objects: list[DetectedObject]

    def key_figure(self) -> str:
        return f"{len(self.objects)} objects"


class Constraints(_Record):
    """g = (u*, v*, s, theta, phi) of Sec. III-B."""

    u: float
    v: float
    s: float = Field(gt=0)
    theta_deg: float
    phi_deg: float


class IntentArtifact(Artifact):
    STAGE = "parse-intent"
    FILE = "parse-intent/intent.json"
    VERSION = 1

    anchor: str  # id of an object in detections.json
    g: Constraints
    criteria: list[Any] | dict[str, Any]
    reasoning: str | dict[str, Any]
    backend: str

    def key_figure(self) -> str:
        return f"anchor {self.anchor} ({self.backend})"


class SphericalRecord(_Record):
    rho: float = Field(gt=0)
    theta_deg: float
    phi_deg: float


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


class ReflectIteration(_Record):
    candidates: list[Candidate]
    best: int  # index into candidates


class ReflectArtifact(Artifact):
    STAGE = "reflect"
    FILE = "reflect/reflect.json"
    VERSION = 1

    iterations: list[ReflectIteration]
    x_star: SphericalRecord
    T_star: Pose

    def key_figure(self) -> str:
        best = max((c.score for it in self.iterations for c in it.candidates), default=0.0)
        return f"best score {best:.2f} in {len(self.iterations)} iterations"


class ExecuteArtifact(Artifact):
    STAGE = "execute"
    FILE = "execute/execute.json"
    VERSION = 1

    driver: str
    dry_run: bool
    T_target: Pose
    T_reached: Pose | None = None  # None on a dry run
    joints: list[float] | None = None
    pos_err_m: float | None = None
    rot_err_deg: float | None = None
    photo: str | None = None

    def key_figure(self) -> str:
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
