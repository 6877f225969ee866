"""The sections of what the robot senses and builds: run, camera, robot, capture,
reconstruct and detect."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from photoagent.config_schema.values import (
    MAX_GAUSSIANS,
    MAX_LIST,
    MAX_PIXELS_SIDE,
    MAX_POINTS,
    MAX_SOLVER_ITERATIONS,
    MAX_TRAINING_STEPS,
    MAX_TRIES,
    MAX_VIEWS,
    Background,
    Fraction,
    HeldoutView,
    NonEmptyText,
    NonNegative,
    OpenFraction,
    Positive,
    PositiveDegrees,
    Section,
    Seed,
    Transform,
)


class RunSection(Section):
    scene: str | None
    instruction: NonEmptyText | None
    seed: Seed


class CameraSection(Section):
    width: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE)]
    height: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE)]
    vertical_fov_deg: Annotated[float, Field(gt=0, lt=180)]


NonNegativeRange = Annotated[list[NonNegative], Field(min_length=2, max_length=2)]


class PoseErrorsSection(Section):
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


class PlanningSceneSection(Section):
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


class MotionSection(Section):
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


class LocalisationSection(Section):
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


class RobotSection(Section):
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


class D435Section(Section):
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


class DepthFilterSection(Section):
    enabled: bool
    window_px: Annotated[int, Field(ge=3)]
    max_incidence_deg: Annotated[float, Field(gt=0, lt=90)]
    noise_sigmas: NonNegative
    near_tolerance_m: NonNegative
    baseline_m: Positive
    disparity_noise_px: NonNegative


class CaptureSection(Section):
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


class FusionInit(Section):
    cell_pixels: Positive
    scale_fraction: Positive
    edge_ratio: Positive | None
    budget_fraction: Annotated[float, Field(gt=0, le=1)]
    depth_trunc: Positive
    opacity: OpenFraction


class LearningRates(Section):
    means: NonNegative
    means_final: NonNegative
    quats: NonNegative
    scales: NonNegative
    opacity: NonNegative
    sh: NonNegative


# An iteration of the schedule, or a fraction of the iterations.
ScheduleAt = Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)] | OpenFraction


class Densify(Section):
    start: ScheduleAt = Field(alias="from")
    until: ScheduleAt
    every: Annotated[int, Field(ge=1, le=MAX_TRAINING_STEPS)]
    grad_threshold: Positive
    percent_dense: Positive
    prune_opacity: Fraction
    prune_scale: Positive


class AutoIterations(Section):
    passes: Positive
    reference_pixels: Annotated[int, Field(ge=1, le=MAX_PIXELS_SIDE ** 2)]
    min: Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)]
    max: Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)]


class EarlyStop(Section):
    enabled: bool
    window: Annotated[int, Field(ge=1, le=MAX_TRAINING_STEPS)]
    min_improvement: Fraction


class AppearanceSection(Section):
    enabled: bool | Literal["auto"]
    lr: NonNegative
    regularisation: NonNegative


class PoseRefinementSection(Section):
    enabled: bool
    lr: NonNegative
    regularisation: NonNegative


class SkySection(Section):
    enabled: bool
    radius_factor: Annotated[float, Field(gt=1)]
    pixels: Positive
    scale_fraction: Positive
    opacity: OpenFraction


class ReconstructSection(Section):
    import_ply: NonEmptyText | None
    max_side: Annotated[int, Field(ge=16, le=MAX_PIXELS_SIDE)]
    iterations: Annotated[int, Field(ge=0, le=MAX_TRAINING_STEPS)] | Literal["auto"]
    auto_iterations: AutoIterations
    early_stop: EarlyStop
    appearance: AppearanceSection
    pose_refinement: PoseRefinementSection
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


class OwlVitSection(Section):
    model: NonEmptyText | None  # a local checkpoint directory or a Hugging Face model id
    threshold: Fraction
    queries: Annotated[list[NonEmptyText], Field(max_length=MAX_LIST)]


class Owlv2Section(OwlVitSection):
    """The same keys as owlvit's."""


class GroundingDinoSection(OwlVitSection):
    text_threshold: Fraction  # the score of the prompt token that names a box


class DiscoverySection(Section):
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


class SearchSection(Section):
    views: Annotated[int, Field(ge=0, le=12)]
    min_seen_share: Fraction
    grid: Annotated[int, Field(ge=2, le=64)]
    width: Annotated[int, Field(ge=16, le=320)]


class LearnedSection(Section):
    model: NonEmptyText | None  # a folder with segmenter.pt, classifier.pt and model.json


class DetectSection(Section):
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
