"""The declared type and range of every configuration key (configs/default.yaml).

configs/default.yaml holds the values; this package holds only what a value may be, so a
bad one is refused when the configuration is built, whichever stage would read it first,
with the key, the value and what was expected. No field has a default here: a key missing
from the defaults is a mistake here, not a silent fallback. values.py: the kinds of value
and the bounds; sensing.py and acting.py: the sections; here, the whole.
"""

from __future__ import annotations

from pydantic import Field

from photoagent.config_schema.acting import (
    ArmSection,
    ExecuteSection,
    LmmSection,
    ParseIntentSection,
    ReflectSection,
    SolveSection,
)
from photoagent.config_schema.sensing import (
    CameraSection,
    CaptureSection,
    DetectSection,
    ReconstructSection,
    RobotSection,
    RunSection,
)
from photoagent.config_schema.values import Section


class ConfigSchema(Section):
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
