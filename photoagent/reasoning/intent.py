"""What every reasoning backend answers for an instruction: the anchor, the constraints
g = (u*, v*, s, theta, phi) of Sec. III-B, structured criteria for the critic, and the
reasoning in the sections of the chain-of-thought prompt. The offline planner fills it
from its table; the LMM answers `LMMIntent`, converted to it."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from photoagent.artifacts import Constraints


class Placement(BaseModel):
    """Where an object's centre should land, normalised image coordinates."""

    model_config = ConfigDict(extra="forbid")

    object: str = Field(description="id of an object in the detections")
    u: float = Field(ge=0, le=1)
    v: float = Field(ge=0, le=1)
    region: list[float] | None = Field(
        None, min_length=4, max_length=4,
        description="u0, v0, u1, v1: the box the centre must fall in (a quadrant, a third)")
    name: str = Field("", description="the placement in words, e.g. 'upper-right quadrant'")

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

    model_config = ConfigDict(extra="forbid")

    shot: str = Field(description="extreme close-up, close-up, medium, full or wide")
    target_fill: float = Field(gt=0, description="share of the frame's limiting side the "
                               "framed part of the anchor should span")
    anchor_whole: bool = Field(description="the whole anchor must be in frame")
    in_frame: list[str] = Field(default_factory=list, description="ids that must be in frame")
    out_of_frame: list[str] = Field(default_factory=list,
                                    description="ids that should stay out of frame")
    placements: list[Placement] = Field(
        default_factory=list, description="target placements: the anchor's first, then "
        "other objects the instruction places")
    min_elevation_deg: float | None = Field(None, description="for views from above")


class Diagnosis(BaseModel):
    model_config = ConfigDict(extra="forbid")

    anchor_choice: str = Field(description="which object is the principal subject and why")
    occlusions: str = Field(description="what hides the subject in the current view")
    distractions: str = Field(description="what draws the eye away from the subject")
    correction: str = Field(description="the change of view that fixes it, in words")


class Reasoning(BaseModel):
    """The chain of thought of Sec. III-B, kept in intent.json."""

    model_config = ConfigDict(extra="forbid")

    intent_scene_alignment: str = Field(description="what is asked, matched to the scene")
    diagnosis: Diagnosis
    constraints_2d: str = Field(description="why u*, v* and s")
    constraints_3d: str = Field(description="why theta and phi")


class LMMIntent(BaseModel):
    """The structured answer the LMM must give (its JSON schema is sent with the prompt)."""

    model_config = ConfigDict(extra="forbid")

    reasoning: Reasoning
    anchor: str = Field(description="id of the principal subject in the detections")
    g: Constraints
    criteria: Criteria


class Plan(BaseModel):
    """A backend's answer, ready for intent.json."""

    anchor: str
    anchor_point_world: list[float] = Field(min_length=3, max_length=3)
    anchor_facing_yaw_deg: float | None  # None: the reference view's azimuth is theta = 0
    group: list[str] = Field(default_factory=list)  # ids framed together with the anchor
    g: Constraints
    criteria: Criteria
    reasoning: Reasoning
    notes: list[str] = Field(default_factory=list)  # how words became numbers
    unknown_words: list[str] = Field(default_factory=list)
