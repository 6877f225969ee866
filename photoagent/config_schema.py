"""The declared type and range of every configuration key (configs/default.yaml).

configs/default.yaml holds the values; this module holds only what a value may be, so a
bad one is refused when the configuration is built, whichever stage would read it first,
with the key, the value and what was expected. No field has a default here: a key missing
from the defaults is a mistake in this file, not a silent fallback.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, le=1)]
OpenFraction = Annotated[float, Field(gt=0, lt=1)]
# Upper bounds for counts and sizes, so that no value can ask for more than a 24 GB
# machine holds (a billion views, a million iterations of reflect): generous against the
# defaults, finite everywhere.
MAX_VIEWS = 64  # capture views, and views a check asks for
MAX_PIXELS_SIDE = 8192  # an image's side in pixels
MAX_POINTS = 10_000_000  # points or pixels a threshold counts
MAX_GAUSSIANS = 5_000_000  # about 1 KB each in training (the parameters and Adam's moments)
MAX_TRAINING_STEPS = 100_000
MAX_SOLVER_ITERATIONS = 10_000  # an IK solve, a servo, a registration
MAX_TRIES = 1_000  # restarts, attempts, warm-up frames
MAX_LIST = 64  # entries of a list of candidates or queries
Seed = Annotated[int, Field(ge=0, le=2**32 - 1)]  # numpy's seed range
Degrees = Annotated[float, Field(ge=-360, le=360)]
PositiveDegrees = Annotated[float, Field(gt=0, le=180)]
Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
NonEmptyText = Annotated[str, Field(pattern=r"\S")]  # not blank


def _heldout_view(value: object) -> object:
    if value == "reference" or (isinstance(value, int) and not isinstance(value, bool)
                                and value >= 0):
        return value
    raise ValueError("expected 'reference' or the index of a capture view (an integer >= 0)")


def _background(value: object) -> object:
    if value == "mean":
        return value
    if (isinstance(value, list) and len(value) == 3
            and all(isinstance(c, int | float) and 0 <= c <= 1 for c in value)):
        return [float(c) for c in value]
    raise ValueError("expected 'mean' or an RGB triple [r, g, b] with each value in [0, 1]")


HeldoutView = Annotated[str | int, BeforeValidator(_heldout_view)]
Background = Annotated[str | list[float], BeforeValidator(_background)]


class _Section(BaseModel):
    model_config = _STRICT


class Transform(_Section):
    xyz: Vec3
    rpy_deg: Annotated[list[Degrees], Field(min_length=3, max_length=3)]


class RunSection(_Section):
    scene: str | None
    instruction: NonEmptyText | None
    seed: Seed


class CameraSection(_Section):
    width: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE)]
    height: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE)]
    vertical_fov_deg: Annotated[float, Field(gt=0, lt=180)]


NonNegativeRange = Annotated[list[NonNegative], Field(min_length=2, max_length=2)]


class PoseErrorsSection(_Section):
    enabled: bool
    hand_eye_m: NonNegativeRange
    hand_eye_deg: NonNegativeRange
    encoder_sigma_deg: NonNegative
    odometry_m_per_m: NonNegative
    odometry_deg_per_m: NonNegative

    @model_validator(mode="after")
    def _ordered(self) -> PoseErrorsSection:
        for name in ("hand_eye_m", "hand_eye_deg"):
            low, high = getattr(self, name)
            if low > high:
                raise ValueError(f"{name}: expected [low, high] with low <= high, got "
                                 f"[{low}, {high}]")
        return self


class PlanningSceneSection(_Section):
    voxel_m: Positive
    min_points: Annotated[int, Field(ge=1, le=MAX_POINTS)]
    floor_margin_m: NonNegative
    floor_noise_sigmas: NonNegative
    floor_tile_m: Positive
    occluded_depth_m: NonNegative
    lidar_column_m: NonNegative
    continuation_m: NonNegative
    unseen_range_m: NonNegative
    carve_margin_m: NonNegative
    ray_stride_px: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE)]
    base_inflation_m: NonNegative
    footprint_height_m: Positive


Vec3Positive = Annotated[list[Positive], Field(min_length=3, max_length=3)]
Vec7Positive = Annotated[list[Positive], Field(min_length=7, max_length=7)]


class MotionSection(_Section):
    timeout_s: Positive
    resolution: OpenFraction
    dt_s: Positive
    speed_scale: Annotated[float, Field(gt=0, le=1)]
    joint_velocity: Vec7Positive
    joint_acceleration: Vec7Positive
    base_velocity: Vec3Positive
    base_acceleration: Vec3Positive
    base_margin_m: NonNegative
    scan_every_m: Positive


class LocalisationSection(_Section):
    enabled: bool
    match_m: Positive
    line_m: Positive
    noise_m: Positive
    prior_m: Positive
    prior_deg: Positive
    iterations: Annotated[int, Field(ge=1, le=MAX_SOLVER_ITERATIONS)]
    min_matches: Annotated[int, Field(ge=1, le=MAX_POINTS)]
    max_correction_m: Positive
    max_correction_deg: Positive


class RobotSection(_Section):
    base_height: Positive
    base_size: Annotated[list[Positive], Field(min_length=2, max_length=2)]
    camera_mount: Transform
    home_joints: Annotated[list[float], Field(min_length=7, max_length=7)]
    allow_base_motion: bool
    base_search_radii: Annotated[list[Positive], Field(min_length=1)]
    ik_tolerance_m: Positive
    ik_tolerance_deg: Positive
    ik_restarts: Annotated[int, Field(ge=0, le=MAX_TRIES)]
    ik_iterations: Annotated[int, Field(ge=1, le=MAX_SOLVER_ITERATIONS)]
    clearance_m: NonNegative
    planning_scene: PlanningSceneSection
    motion: MotionSection
    localisation: LocalisationSection
    pose_errors: PoseErrorsSection


class D435Section(_Section):
    baseline_m: Positive
    disparity_noise_px: NonNegative
    min_depth_m: NonNegative
    max_depth_m: Positive
    dark_below: Fraction
    dark_hole_share: Fraction
    saturated_at: Annotated[int, Field(ge=0, le=256)]
    jump_fraction: Positive
    flying_share: Fraction
    exposure_sigma: NonNegative
    white_balance_sigma: NonNegative
    colour_noise: NonNegative
    intrinsics_error: Annotated[float, Field(ge=0, lt=0.2)]


class DepthFilterSection(_Section):
    enabled: bool
    window_px: Annotated[int, Field(ge=3)]
    max_incidence_deg: Annotated[float, Field(gt=0, lt=90)]
    noise_sigmas: NonNegative
    near_tolerance_m: NonNegative
    baseline_m: Positive
    disparity_noise_px: NonNegative


class CaptureSection(_Section):
    sensor: Literal["d435", "ideal"]
    d435: D435Section
    depth_filter: DepthFilterSection
    views: Annotated[int, Field(ge=2, le=MAX_VIEWS)]
    arc_deg: Annotated[float, Field(ge=0, le=360)]
    elevation_spread_deg: Annotated[float, Field(ge=0, le=45)]
    replace_azimuth_deg: Annotated[list[PositiveDegrees], Field(max_length=MAX_LIST)]
    replace_elevation_deg: Annotated[list[PositiveDegrees], Field(max_length=MAX_LIST)]
    replace_radius_fraction: Annotated[list[OpenFraction], Field(max_length=MAX_LIST)]
    max_image_side: Annotated[int, Field(ge=16, le=MAX_PIXELS_SIDE)]
    min_views: Annotated[int, Field(ge=2, le=MAX_VIEWS)]
    allow_damaged: bool
    interval_s: NonNegative
    realsense_warmup_frames: Annotated[int, Field(ge=0, le=MAX_TRIES)]


class FusionInit(_Section):
    cell_pixels: Positive
    scale_fraction: Positive
    edge_ratio: Positive | None
    budget_fraction: Annotated[float, Field(gt=0, le=1)]
    depth_trunc: Positive
    opacity: OpenFraction


class LearningRates(_Section):
    means: NonNegative
    means_final: NonNegative
    quats: NonNegative
    scales: NonNegative
    opacity: NonNegative
    sh: NonNegative


# An iteration of the schedule, or a fraction of the iterations.
ScheduleAt = Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)] | OpenFraction


class Densify(_Section):
    start: ScheduleAt = Field(alias="from")
    until: ScheduleAt
    every: Annotated[int, Field(ge=1, le=MAX_TRAINING_STEPS)]
    grad_threshold: Positive
    percent_dense: Positive
    prune_opacity: Fraction
    prune_scale: Positive


class AutoIterations(_Section):
    passes: Positive
    reference_pixels: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE ** 2)]
    min: Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)]
    max: Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)]


class EarlyStop(_Section):
    enabled: bool
    window: Annotated[int, Field(ge=1, le=MAX_TRAINING_STEPS)]
    min_improvement: Fraction


class AppearanceSection(_Section):
    enabled: bool | Literal["auto"]
    lr: NonNegative
    regularisation: NonNegative


class SkySection(_Section):
    enabled: bool
    radius_factor: Annotated[float, Field(gt=1)]
    pixels: Positive
    scale_fraction: Positive
    opacity: OpenFraction


class ReconstructSection(_Section):
    import_ply: NonEmptyText | None
    max_side: Annotated[int, Field(ge=16, le=MAX_PIXELS_SIDE)]
    iterations: Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)] | Literal["auto"]
    auto_iterations: AutoIterations
    early_stop: EarlyStop
    appearance: AppearanceSection
    sky: SkySection
    seed: Seed
    sh_degree: Annotated[int, Field(ge=0, le=3)]
    heldout_view: HeldoutView
    background: Background
    init: FusionInit
    max_gaussians: Annotated[int, Field(ge=1, le=MAX_GAUSSIANS)]
    lambda_dssim: Fraction
    lambda_depth: NonNegative
    lr: LearningRates
    densify: Densify


class OwlVitSection(_Section):
    model: NonEmptyText | None  # a local checkpoint directory or a Hugging Face model id
    threshold: Fraction
    queries: Annotated[list[NonEmptyText], Field(max_length=MAX_LIST)]


class Owlv2Section(OwlVitSection):
    """The same keys as owlvit's."""


class GroundingDinoSection(OwlVitSection):
    text_threshold: Fraction  # the score of the prompt token that names a box


class DiscoverySection(_Section):
    focus_radius_fraction: Positive
    voxel: Positive
    plane_distance: Positive
    max_planes: Annotated[int, Field(ge=0, le=MAX_LIST)]
    min_plane_share: Fraction
    min_plane_total_share: Fraction
    horizontal_tolerance_deg: Annotated[float, Field(ge=0, le=90)]
    cluster_eps: Positive
    cluster_min_points: Annotated[int, Field(ge=1, le=MAX_POINTS)]
    min_cluster_points: Annotated[int, Field(ge=1, le=MAX_POINTS)]


class SearchSection(_Section):
    views: Annotated[int, Field(ge=0, le=12)]
    min_seen_share: Fraction
    grid: Annotated[int, Field(ge=2, le=64)]
    width: Annotated[int, Field(ge=16, le=320)]


class LearnedSection(_Section):
    model: NonEmptyText | None  # a folder with segmenter.pt, classifier.pt and model.json


class DetectSection(_Section):
    backend: Literal["auto", "sim", "learned", "owlvit", "owlv2", "grounding_dino", "geometric"]
    learned: LearnedSection
    owlvit: OwlVitSection
    owlv2: Owlv2Section
    grounding_dino: GroundingDinoSection
    faces: bool
    min_pixels: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE ** 2)]
    discovery: DiscoverySection
    confident_score: Fraction
    search: SearchSection


class ParseIntentSection(_Section):
    backend: Literal["offline", "openai", "replay"]
    instruction: NonEmptyText | None
    reference: NonEmptyText | None
    replay_from: NonEmptyText | None
    prompt: NonEmptyText
    paraphrase: bool


class LmmSection(_Section):
    base_url: NonEmptyText | None
    model: NonEmptyText
    api_key_env: NonEmptyText
    timeout_s: Positive
    max_attempts: Annotated[int, Field(ge=1, le=MAX_TRIES)]
    backoff_s: NonNegative
    temperature: Annotated[float, Field(ge=0, le=2)]


class ServoSection(_Section):
    max_shift_fraction: Annotated[float, Field(gt=0, le=1)]
    tolerance_px: Positive
    max_updates: Annotated[int, Field(ge=1, le=MAX_SOLVER_ITERATIONS)]


class CoverageSection(_Section):
    enabled: bool
    min_share: Fraction
    width: Annotated[int, Field(ge=8)]
    min_views: Annotated[int, Field(ge=1, le=MAX_VIEWS)]
    depth_tolerance: OpenFraction
    min_alpha: OpenFraction
    next_best_views: Annotated[int, Field(ge=0, le=MAX_LIST)]


class SolveSection(_Section):
    arm: NonEmptyText
    alternatives_rho_fraction: Annotated[list[OpenFraction], Field(max_length=MAX_LIST)]
    alternatives_phi_deg: Annotated[list[PositiveDegrees], Field(max_length=MAX_LIST)]
    alternatives_theta_deg: Annotated[list[PositiveDegrees], Field(max_length=MAX_LIST)]
    alternatives_toward_captures: Annotated[int, Field(ge=0, le=MAX_LIST)]
    servo: ServoSection
    coverage: CoverageSection
    look_first: bool


class ReflectSection(_Section):
    critic: Literal["offline", "lmm", "replay"]
    prompt: NonEmptyText
    replay_from: NonEmptyText | None
    K: Annotated[int, Field(ge=0, le=100)]  # 7 renders an iteration
    epsilon: NonNegative
    delta_theta_deg: PositiveDegrees
    delta_phi_deg: PositiveDegrees
    delta_rho_fraction: OpenFraction
    margin: NonNegative


class SafetySection(_Section):
    workspace_min: Vec3
    workspace_max: Vec3
    clearance_m: Positive
    max_step_m: Positive
    max_step_deg: PositiveDegrees
    lifts_m: Annotated[list[Positive], Field(max_length=MAX_LIST)]
    known_within_m: Positive | None

    @model_validator(mode="after")
    def _box_not_empty(self) -> SafetySection:
        if any(lo >= hi for lo, hi in zip(self.workspace_min, self.workspace_max, strict=True)):
            raise ValueError("workspace_min must be below workspace_max on every axis")
        return self


class RegistrationSection(_Section):
    enabled: bool
    voxel_m: Positive
    max_pair_m: Positive
    max_depth_m: Positive
    iterations: Annotated[int, Field(ge=1, le=MAX_SOLVER_ITERATIONS)]
    min_points: Annotated[int, Field(ge=1, le=MAX_POINTS)]
    min_fitness: Annotated[float, Field(ge=0, le=1)]
    max_shift_m: Positive
    max_turn_deg: PositiveDegrees
    probe_m: Positive
    repeat_m: Positive
    repeat_deg: PositiveDegrees
    tolerance_m: Positive
    tolerance_deg: PositiveDegrees
    attempts: Annotated[int, Field(ge=0, le=MAX_TRIES)]


class ExecuteSection(_Section):
    driver: NonEmptyText
    confirmed: bool
    camera: NonEmptyText | None
    safety: SafetySection
    registration: RegistrationSection


class UrSection(_Section):
    host: NonEmptyText
    speed: Positive
    acceleration: Positive
    stop_deceleration: Positive


class XarmSection(_Section):
    host: NonEmptyText
    speed_mm_s: Positive
    acceleration_mm_s2: Positive
    timeout_s: Positive


class RosbridgeSection(_Section):
    host: NonEmptyText
    port: Annotated[int, Field(ge=1, le=65535)]
    connect_timeout_s: Positive
    timeout_s: Positive
    frame_id: NonEmptyText
    topic: NonEmptyText
    result_topic: NonEmptyText
    pose_topic: NonEmptyText
    stop_topic: NonEmptyText
    ik_service: NonEmptyText
    group: NonEmptyText
    ik_link: NonEmptyText


class ArmSection(_Section):
    base_in_world: Transform
    ur: UrSection
    xarm: XarmSection
    rosbridge: RosbridgeSection


class ConfigSchema(_Section):
    run: RunSection
    camera: CameraSection
    robot: RobotSection
    capture: CaptureSection
    reconstruct: ReconstructSection
    detect: DetectSection
    parse_intent: ParseIntentSection = Field(alias="parse-intent")
    lmm: LmmSection
    solve: SolveSection
    reflect: ReflectSection
    execute: ExecuteSection
    arm: ArmSection
