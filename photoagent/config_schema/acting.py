"""The sections of what the robot decides and does: parse-intent, lmm, solve, reflect,
execute and the arms."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from photoagent.config_schema.values import (
    MAX_LIST,
    MAX_POINTS,
    MAX_SOLVER_ITERATIONS,
    MAX_TRIES,
    MAX_VIEWS,
    Fraction,
    NonEmptyText,
    NonNegative,
    OpenFraction,
    Positive,
    PositiveDegrees,
    Section,
    Transform,
    Vec3,
)


class ParseIntentSection(Section):
    backend: Literal["offline", "openai", "replay"]
    instruction: NonEmptyText | None
    reference: NonEmptyText | None
    replay_from: NonEmptyText | None
    prompt: NonEmptyText
    paraphrase: bool


class LmmSection(Section):
    base_url: NonEmptyText | None
    model: NonEmptyText
    api_key_env: NonEmptyText
    timeout_s: Positive
    max_attempts: Annotated[int, Field(ge=1, le=MAX_TRIES)]
    backoff_s: NonNegative
    temperature: Annotated[float, Field(ge=0, le=2)]


class ServoSection(Section):
    max_shift_fraction: Annotated[float, Field(gt=0, le=1)]
    tolerance_px: Positive
    max_updates: Annotated[int, Field(ge=1, le=MAX_SOLVER_ITERATIONS)]


class CoverageSection(Section):
    enabled: bool
    min_share: Fraction
    width: Annotated[int, Field(ge=8)]
    min_views: Annotated[int, Field(ge=1, le=MAX_VIEWS)]
    depth_tolerance: OpenFraction
    min_alpha: OpenFraction
    next_best_views: Annotated[int, Field(ge=0, le=MAX_LIST)]


class SolveSection(Section):
    arm: NonEmptyText
    alternatives_rho_fraction: Annotated[list[OpenFraction], Field(max_length=MAX_LIST)]
    alternatives_phi_deg: Annotated[list[PositiveDegrees], Field(max_length=MAX_LIST)]
    alternatives_theta_deg: Annotated[list[PositiveDegrees], Field(max_length=MAX_LIST)]
    alternatives_toward_captures: Annotated[int, Field(ge=0, le=MAX_LIST)]
    servo: ServoSection
    coverage: CoverageSection
    look_first: bool


class ReflectSection(Section):
    critic: Literal["offline", "lmm", "replay"]
    prompt: NonEmptyText
    replay_from: NonEmptyText | None
    K: Annotated[int, Field(ge=0, le=100)]  # 7 renders an iteration
    epsilon: NonNegative
    delta_theta_deg: PositiveDegrees
    delta_phi_deg: PositiveDegrees
    delta_rho_fraction: OpenFraction
    margin: NonNegative


class SafetySection(Section):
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


class RegistrationSection(Section):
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


class ExecuteSection(Section):
    driver: NonEmptyText
    confirmed: bool
    camera: NonEmptyText | None
    safety: SafetySection
    registration: RegistrationSection


class UrSection(Section):
    host: NonEmptyText
    speed: Positive
    acceleration: Positive
    stop_deceleration: Positive


class XarmSection(Section):
    host: NonEmptyText
    speed_mm_s: Positive
    acceleration_mm_s2: Positive
    timeout_s: Positive


class RosbridgeSection(Section):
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


class ArmSection(Section):
    base_in_world: Transform
    ur: UrSection
    xarm: XarmSection
    rosbridge: RosbridgeSection
