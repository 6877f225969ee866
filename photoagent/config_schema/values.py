"""The kinds of value configuration keys take (photoagent/config_schema): bounded numbers,
angles, vectors, the upper bounds of every count and size, and the strict base of every
section."""


from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)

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


class Section(BaseModel):
    model_config = STRICT


class Transform(Section):
    xyz: Vec3
    rpy_deg: Annotated[list[Degrees], Field(min_length=3, max_length=3)]
