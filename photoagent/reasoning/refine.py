"""Follow-ups (issue 21): "a bit closer", "more from the left", "lower", "tighter", "less
empty space on the right", "include the mug", read relative to the photo an earlier run
took. `photoagent refine RUN WORDS --out NEW` makes the new run (stages/cli.py); its
parse-intent reads refine/previous.json and applies the change here.

A change moves the previous photo's camera, in spherical coordinates around the same
anchor point (DESIGN.md §3): nearer or farther (rho), to the camera's left or right
(theta: the camera's left is the clockwise way round, seen from above), higher or lower
(phi), and the subject across the frame (u, v). How much: "a bit", "slightly", "a little"
move little, "much", "a lot", "way" far, anything else between.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from photoagent.artifacts import Constraints, Criteria, DetectedObject
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, Spherical
from photoagent.reasoning.critic import corners
from photoagent.reasoning.parsing import normalised
from photoagent.reasoning.solver import AnchorFrame
from photoagent.reasoning.subjects import box_of
from photoagent.reasoning.view_search import rho_for_fill
from photoagent.vocabulary import same_object

# (rho factor for "closer", degrees for a turn or a tilt, shift of u or v) by amount
_AMOUNTS = {"small": (0.85, 10.0, 0.06), "medium": (0.72, 20.0, 0.12),
            "large": (0.55, 35.0, 0.2)}
_SMALL = re.compile(r"\b(?:a bit|a little|slightly|a touch|just a bit|a tad|somewhat)\b")
_LARGE = re.compile(r"\b(?:much|a lot|way|far|lots|significantly|considerably)\b")
_NEARER = re.compile(r"\b(?:closer|nearer|tighter|zoom in|move in|get in|bigger|larger|"
                     r"fill more)\b")
_FARTHER = re.compile(r"\b(?:farther|further|back|wider|looser|zoom out|smaller|pull back|"
                      r"step back|more room|more space around)\b")
_LEFT = re.compile(r"\b(?:more )?(?:from the |to the |towards the |toward the )?left\b")
_RIGHT = re.compile(r"\b(?:more )?(?:from the |to the |towards the |toward the )?right\b")
_LOWER = re.compile(r"\b(?:lower|lower down|from below|down a bit|get down)\b")
_HIGHER = re.compile(r"\b(?:higher|higher up|from above|up a bit|raise)\b")
# "less empty space on the right": the subject goes toward that side
_SPACE = re.compile(r"\b(less|more)\s+(?:empty\s+|negative\s+|free\s+)?(?:space|room)\s+"
                    r"(?:on|at|to)\s+the\s+(left|right|top|bottom)\b")
_INCLUDE = re.compile(r"\b(?:include|including|add|with|and)\s+(?:the|a|an|my)\s+"
                      r"([a-z][a-z ]*?)(?:\s+(?:too|as well|in it|in the frame|in frame))?"
                      r"\s*(?:[.,;!]|$)")


@dataclass
class Refinement:
    """A follow-up, read: each change with the words that asked it."""

    words: str
    rho_factor: float = 1.0
    dtheta_deg: float = 0.0  # + : the camera goes to its right round the subject
    dphi_deg: float = 0.0
    du: float = 0.0
    dv: float = 0.0
    include: list[str] = field(default_factory=list)
    why: list[str] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return (self.rho_factor == 1.0 and not self.dtheta_deg and not self.dphi_deg
                and not self.du and not self.dv and not self.include)


def read_refinement(text: str) -> Refinement:
    """The changes `text` asks for (module docstring)."""
    t = normalised(text)
    amount = "small" if _SMALL.search(t) else "large" if _LARGE.search(t) else "medium"
    factor, degrees, shift = _AMOUNTS[amount]
    r = Refinement(text)
    space = _SPACE.search(t)
    if space:  # a placement change, not a camera move: its side words are spent
        sign = 1.0 if space.group(1) == "less" else -1.0
        side = space.group(2)
        if side in ("left", "right"):
            r.du = sign * shift * (1.0 if side == "right" else -1.0)
        else:
            r.dv = sign * shift * (1.0 if side == "bottom" else -1.0)
        r.why.append(f"'{space.group(0)}': the subject {shift:.2f} of the frame "
                     f"{'toward' if sign > 0 else 'away from'} the {side}")
        t = t[:space.start()] + " " * (space.end() - space.start()) + t[space.end():]
    nearer = _one_way(t, _NEARER, _FARTHER)
    if nearer:
        sign, words = nearer
        r.rho_factor = factor if sign > 0 else 1.0 / factor
        r.why.append(f"'{words}': {1 - factor:.0%} nearer" if sign > 0 else
                     f"'{words}': {1 / factor - 1:.0%} farther")
    for found, slot, ways in ((_one_way(t, _RIGHT, _LEFT), "dtheta_deg",
                               ("round to the camera's right", "round to the camera's left")),
                              (_one_way(t, _HIGHER, _LOWER), "dphi_deg", ("higher", "lower"))):
        if found:
            sign, words = found
            setattr(r, slot, sign * degrees)
            r.why.append(f"'{words}': {degrees:g} deg {ways[0] if sign > 0 else ways[1]}")
    r.include = [m.group(1).strip() for m in _INCLUDE.finditer(t)]
    return r


def _one_way(text: str, plus: re.Pattern[str], minus: re.Pattern[str]
             ) -> tuple[float, str] | None:
    """(+1 or -1, the words) when `text` asks one of two opposite changes, None when it
    asks neither or both."""
    a, b = plus.search(text), minus.search(text)
    if (a is None) == (b is None):
        return None
    if a is not None:
        return 1.0, a.group(0)
    assert b is not None
    return -1.0, b.group(0)


def refine_spherical(rho: float, theta_deg: float, phi_deg: float, r: Refinement
                     ) -> tuple[float, float, float]:
    """The previous photo's (rho, theta, phi) around the anchor with `r`'s camera changes
    applied; the elevation stays within +-85 deg."""
    phi = max(-85.0, min(85.0, phi_deg + r.dphi_deg))
    theta = math.degrees(math.remainder(math.radians(theta_deg + r.dtheta_deg), math.tau))
    return rho * r.rho_factor, theta, phi


def apply_refinement(r: Refinement, x: Spherical, frame: AnchorFrame, g: Constraints,
                     criteria: Criteria, anchor: str, group: list[str],
                     objects: list[DetectedObject], K: Intrinsics
                     ) -> tuple[Constraints, Criteria, list[str], list[str], ViewBounds]:
    """The earlier intent's g and criteria changed by `r`, from the pose of its photo (`x`
    around `frame`): the new g, criteria (the fill follows the distance; an included
    object must be in frame, and the camera backs off until it is), group, notes and the
    view bounds. An included object no detection matches is an InputError."""
    rho, theta, phi = refine_spherical(x.rho, math.degrees(x.theta), math.degrees(x.phi), r)
    criteria = criteria.model_copy(deep=True)
    group, notes = list(group), list(r.why)
    for name in r.include:
        found = next((o for o in objects if same_object(o.label, name)), None)
        if found is None:
            raise InputError(f"run.yaml: refine {r.words!r} includes {name!r}, but the "
                             "detections hold only: "
                             f"{', '.join(sorted({o.label for o in objects}))}")
        members = [o for o in objects if o.id in {anchor, *group}]
        group = list(dict.fromkeys([anchor, *group, found.id]))
        criteria.in_frame = list(dict.fromkeys([*criteria.in_frame, found.id]))
        points = np.vstack([corners(box_of([o])) for o in [*members, found]])  # [8M, 3]
        fit = rho_for_fill(points, criteria.target_fill, frame, theta, phi, K)
        if fit > rho:
            notes.append(f"'include the {name}': back to {fit / rho:.2f} times the distance "
                         "so that it is in frame too")
            rho = fit
    criteria.target_fill = round(min(criteria.target_fill * x.rho / rho, 1.5), 4)
    u = float(np.clip(g.u + r.du, 0.05, 0.95))
    v = float(np.clip(g.v + r.dv, 0.05, 0.95))
    if criteria.placements:
        first = criteria.placements[0]
        moved = bool(r.du or r.dv)  # the worded region no longer holds
        criteria.placements[0] = first.model_copy(update={
            "u": u, "v": v, "region": None if moved else first.region})
    g = g.model_copy(update={"u": round(u, 4), "v": round(v, 4),
                             "s": round(frame.rho0 / rho, 5),
                             "theta_deg": round(theta, 3), "phi_deg": round(phi, 3)})
    bounds = bounds_for(r, x.rho, math.degrees(x.theta), math.degrees(x.phi))
    return g, criteria, group, notes, bounds


@dataclass(frozen=True)
class ViewBounds:
    """How far solve's alternatives and reflect's candidates may stray from a follow-up's
    view: never back past half of the change asked ("closer" stays at least half as much
    closer than the previous photo). Each bound in the anchor frame; None: free."""

    rho_max: float | None = None
    rho_min: float | None = None
    theta_max_deg: float | None = None  # theta compared on the circle around the previous
    theta_min_deg: float | None = None
    phi_max_deg: float | None = None
    phi_min_deg: float | None = None
    theta_from_deg: float = 0.0  # the previous photo's theta

    def why_outside(self, rho: float, theta_deg: float, phi_deg: float) -> str | None:
        """None inside; else which bound the view (rho, theta, phi) breaks."""
        turn = math.degrees(math.remainder(math.radians(theta_deg - self.theta_from_deg),
                                           math.tau))
        checks = [
            (self.rho_max is not None and rho > self.rho_max, "farther than asked"),
            (self.rho_min is not None and rho < self.rho_min, "nearer than asked"),
            (self.theta_max_deg is not None and turn > self.theta_max_deg - self.theta_from_deg,
             "back toward the right"),
            (self.theta_min_deg is not None and turn < self.theta_min_deg - self.theta_from_deg,
             "back toward the left"),
            (self.phi_max_deg is not None and phi_deg > self.phi_max_deg, "higher than asked"),
            (self.phi_min_deg is not None and phi_deg < self.phi_min_deg, "lower than asked")]
        broken = [why for bad, why in checks if bad]
        return f"undoes the follow-up: {', '.join(broken)}" if broken else None

    def to_json(self) -> dict[str, float | None]:
        return {k: None if v is None else round(v, 5) for k, v in self.__dict__.items()}


def view_bounds(record: dict[str, float | None] | None) -> ViewBounds | None:
    """The bounds an intent.json records (`view_bounds`), None when it has none."""
    return None if record is None else ViewBounds(**record)


def bounds_for(r: Refinement, rho: float, theta_deg: float, phi_deg: float) -> ViewBounds:
    """The bounds keeping at least half of `r`'s changes from the previous photo's
    (rho, theta, phi)."""
    half_rho = rho * (1 + r.rho_factor) / 2
    return ViewBounds(
        rho_max=half_rho if r.rho_factor < 1 else None,
        rho_min=half_rho if r.rho_factor > 1 else None,
        theta_max_deg=theta_deg + r.dtheta_deg / 2 if r.dtheta_deg < 0 else None,
        theta_min_deg=theta_deg + r.dtheta_deg / 2 if r.dtheta_deg > 0 else None,
        phi_max_deg=phi_deg + r.dphi_deg / 2 if r.dphi_deg < 0 else None,
        phi_min_deg=phi_deg + r.dphi_deg / 2 if r.dphi_deg > 0 else None,
        theta_from_deg=theta_deg)
