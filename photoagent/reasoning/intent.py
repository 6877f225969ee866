"""What every reasoning backend answers for an instruction: the anchor, the constraints
g = (u*, v*, s, theta, phi) of Sec. III-B, structured criteria for the critic, and the
reasoning in the sections of the chain-of-thought prompt. The offline planner fills it
from its table; the LMM answers `LMMIntent`, converted to it."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from photoagent.artifacts import Constraints, Criteria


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
