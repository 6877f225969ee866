"""Algorithm 1 (Sec. III-D): visual reflection in the world model.

From x* = PoseToSpherical(T0), each iteration evaluates the seven candidates
{x*, x* +- d_rho, x* +- d_theta, x* +- d_phi} (single-axis perturbations; the caller
re-servoes each to (u*, v*)), and where x*'s render shows the subject more than
OCCLUDED_SHARE hidden, views around the occluder (`around_occluder`); it moves x* to the
best one, and stops when the best score gains less than epsilon over x*'s or after K
iterations. The result is the argmax over every candidate scored; `choose` sends it only
when it beats solve's view by a margin and keeps what solve met. Infeasible candidates
(the caller returns Skipped) are listed, never scored; a candidate outside covered space
(Scored.covered False) is scored and listed but ranks below every covered one.
`WorldModelEvaluation` is the evaluation of the reflect stage: render in the world
model, critique.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.geometry import Intrinsics, Spherical
from photoagent.reasoning import critic
from photoagent.reasoning.refine import ViewBounds
from photoagent.reasoning.solver import AnchorFrame, pose_at

if TYPE_CHECKING:
    from photoagent.reasoning.lmm_critic import LMMCritic
    from photoagent.robots.feasibility import Feasibility, Verdict
    from photoagent.world.model import WorldModel


@dataclass(frozen=True, eq=False)  # compared by identity: extra holds arrays
class Scored:
    x: Spherical
    score: float  # 1-5
    explanation: str
    extra: dict[str, Any] = field(default_factory=dict)  # image path, terms, pose
    # The view lies in space the capture covered (photoagent/world/coverage.py): a
    # candidate that is not is chosen only when no covered one was scored.
    covered: bool = True

    @property
    def rank(self) -> tuple[bool, float]:
        """Covered candidates first, then by score."""
        return self.covered, self.score


@dataclass(frozen=True)
class Skipped:
    x: Spherical
    reason: str


@dataclass
class Iteration:
    candidates: list[Scored | Skipped]
    changes: list[str]  # what each candidate is, relative to this iteration's x*
    best: int  # index of the best scored candidate


@dataclass
class ReflectResult:
    iterations: list[Iteration]
    best: Scored  # the global argmax
    stopped: str  # why the loop ended


Evaluate = Callable[[Spherical, str, Scored | None], "Scored | Skipped"]


@dataclass
class WorldModelEvaluation:
    """`Evaluate` in the world model. A candidate x is posed by SphericalToPose (look-at
    from x around `frame`, then the servo that puts the anchor at `placement`), checked
    by the arm when there is one (Skipped when it cannot take the pose), rendered, and
    scored by the composition critic; with an LMM critic the score and explanation are
    the model's, and the composition terms stay on record. Scored.extra: `image` (what
    `save_image` returned for the render), `terms` (the critic's), `T` (T_world_cam
    [4, 4]), `rgb` (the render, [H, W, 3] uint8) and `coverage` (the share of the view
    the capture covered, None when not measured). The arm's check is execute's target check
    (`Feasibility.target`); the path is checked for the one chosen (`choose`)."""

    frame: AnchorFrame  # the anchor point and the theta = 0 direction (world frame)
    placement: tuple[float, float]  # (u*, v*): the anchor's place, normalised image coords
    intrinsics: Intrinsics  # the capture's camera, which the servo places the anchor in
    servo: dict[str, Any]  # config solve.servo
    model: WorldModel
    render_intrinsics: Intrinsics  # the capture's camera at the world model's resolution
    scene: critic.CriticScene  # with `render_intrinsics`
    save_image: Callable[[np.ndarray], str]  # stores a render; returns the path to record
    feasibility: Feasibility | None = None  # the connected arm's; None: every pose is
    #                                       feasible
    lmm_critic: LMMCritic | None = None
    # The coverage of a pose T_world_cam [4, 4] (coverage.CoverageMap.score's share);
    # None: not measured, every candidate counts as covered.
    coverage: Callable[[np.ndarray], float] | None = None
    min_coverage: float = 0.0  # a candidate below this share is not covered
    # A follow-up's bounds (reasoning/refine.py): a candidate outside them is Skipped.
    bounds: ViewBounds | None = None
    render_seconds: float = 0.0  # the time spent rendering, summed over the candidates
    # Poses already solved for a view (view_key): solve's T* for reflect's first x*, so
    # that the arm's plan for it holds (servoing again can land a hair apart).
    posed: dict[tuple[float, float, float], np.ndarray] = field(default_factory=dict)

    def __call__(self, x: Spherical, change: str, current: Scored | None) -> Scored | Skipped:
        if self.bounds is not None:
            outside = self.bounds.why_outside(x.rho, math.degrees(x.theta),
                                              math.degrees(x.phi))
            if outside:
                return Skipped(x, outside)
        T = self.posed.get(view_key(x))
        if T is None:
            T = pose_at(self.frame, x, self.placement, self.intrinsics, self.servo)[1].T_world_cam
        if self.feasibility is not None:
            verdict = self.feasibility.target(T)
            if not verdict.ok:
                return Skipped(x, verdict.reason)
        t = time.perf_counter()
        view = self.model.render(T, self.render_intrinsics)
        self.render_seconds += time.perf_counter() - t
        terms = critic.measure(self.scene, T, view.depth, view.alpha)
        judged = critic.judge(terms, current.extra["terms"] if current else None, change)
        if self.lmm_critic is not None:  # the model's score and words; the terms stay on record
            answer = self.lmm_critic.judge(view.rgb, change,
                                           current.explanation if current else None)
            judged = critic.Judgement(float(answer.score), answer.explanation, judged.terms)
        image = self.save_image(view.rgb)
        share = self.coverage(T) if self.coverage is not None else None
        return Scored(x, judged.score, judged.explanation,
                      {"image": image, "terms": judged.terms, "T": T, "rgb": view.rgb,
                       "coverage": share},
                      covered=share is None or share >= self.min_coverage)


def view_key(x: Spherical) -> tuple[float, float, float]:
    """A view's key: equal views (to the last digits) are one candidate."""
    return round(x.rho, 9), round(x.theta, 9), round(x.phi, 9)


def perturbations(x: Spherical, d_rho_fraction: float, d_theta: float, d_phi: float
                  ) -> list[tuple[str, Spherical]]:
    """The seven candidates of an iteration, x* first; phi stays within +-90 deg."""
    def phi(value: float) -> float:
        return max(-math.pi / 2, min(math.pi / 2, value))

    d_rho = d_rho_fraction * x.rho
    return [
        ("x*", x),
        ("rho +", Spherical(x.rho + d_rho, x.theta, x.phi)),
        ("rho -", Spherical(x.rho - d_rho, x.theta, x.phi)),
        ("theta +", Spherical(x.rho, x.theta + d_theta, x.phi)),
        ("theta -", Spherical(x.rho, x.theta - d_theta, x.phi)),
        ("phi +", Spherical(x.rho, x.theta, phi(x.phi + d_phi))),
        ("phi -", Spherical(x.rho, x.theta, phi(x.phi - d_phi))),
    ]


OCCLUDED_SHARE = 0.25  # x* hidden more than this: views around the occluder are tried too
AROUND_STEPS = (2, 3)  # those views go this many theta or phi steps from x*


def around_occluder(x: Spherical, results: list[Scored | Skipped], changes: list[str],
                    d_theta: float, d_phi: float) -> list[tuple[str, Spherical]]:
    """Views around what hides the subject at x*: theta steps of AROUND_STEPS toward the
    side where the rendered subject came free (the one of x*'s theta steps that left less
    of it hidden; both when neither did better), and views AROUND_STEPS phi steps higher.
    `results` and `changes`: the iteration's seven candidates (`perturbations`' order)."""
    occluded = {change: r.extra["terms"]["occluded"] for change, r in zip(changes, results,
                                                                          strict=True)
                if isinstance(r, Scored) and "occluded" in r.extra.get("terms", {})}
    here = occluded.get("x*", 0.0)
    sides = [sign for sign, change in ((1, "theta +"), (-1, "theta -"))
             if occluded.get(change, here) < here]
    if len(sides) == 2:  # both freer: the side that freed more
        sides = [1 if occluded["theta +"] <= occluded["theta -"] else -1]
    out = []
    for k in AROUND_STEPS:
        for sign in sides or [1, -1]:
            out.append((f"theta {'+' if sign > 0 else '-'}{k} (around the occluder)",
                        Spherical(x.rho, x.theta + sign * k * d_theta, x.phi)))
        higher = min(math.pi / 2, x.phi + k * d_phi)
        if higher > x.phi + d_phi:
            out.append((f"phi +{k} (over the occluder)", Spherical(x.rho, x.theta, higher)))
    return out


def reflect(x0: Spherical, evaluate: Evaluate, iterations: int, epsilon: float,
            d_rho_fraction: float, d_theta: float, d_phi: float) -> ReflectResult:
    """Run Algorithm 1. `evaluate(x, change, current)` renders and scores one candidate,
    or returns Skipped when the arm cannot take it; `current` is the judgement the change
    is measured from (x*'s for a perturbation, the previous iteration's best for x*), so
    the explanation can say what the change did."""
    cache: dict[tuple[float, float, float], Scored | Skipped] = {}

    def judged(x: Spherical, change: str, current: Scored | None) -> Scored | Skipped:
        key = view_key(x)
        if key not in cache:
            cache[key] = evaluate(x, change, current)
        return cache[key]

    x_star, previous = x0, None
    done: list[Iteration] = []
    stopped = f"K = {iterations} iterations"
    if iterations == 0:  # no reflection: x0 alone, scored so that it can be reported
        here = judged(x0, "x*", None)
        done.append(Iteration([here], ["x*"], 0 if isinstance(here, Scored) else -1))
    for _ in range(iterations):
        steps = perturbations(x_star, d_rho_fraction, d_theta, d_phi)
        (_, x), *others = steps
        here = judged(x, "x*", previous)
        current = here if isinstance(here, Scored) else None
        results = [here] + [judged(x, change, current) for change, x in others]
        changes = [c for c, _ in steps]
        if current is not None and current.extra.get("terms", {}).get(
                "occluded", 0.0) > OCCLUDED_SHARE:
            around = around_occluder(x, results, changes, d_theta, d_phi)
            results += [judged(y, change, current) for change, y in around]
            changes += [change for change, _ in around]
        scored = [(i, r) for i, r in enumerate(results) if isinstance(r, Scored)]
        if not scored:
            stopped = "no feasible candidate"
            done.append(Iteration(results, changes, -1))
            break
        best_index, best = max(scored, key=lambda ir: ir[1].rank)
        done.append(Iteration(results, changes, best_index))
        # Into covered space from outside it is progress whatever the score says.
        gain = (math.inf if current is None or (best.covered and not current.covered)
                else best.score - current.score)
        previous = best
        if gain < epsilon:
            stopped = f"gain {gain:.2f} < epsilon {epsilon}"
            break
        x_star = best.x
    every = [c for it in done for c in it.candidates if isinstance(c, Scored)]
    if not every:
        raise ValueError("reflect: no candidate could be scored (all infeasible)")
    return ReflectResult(done, max(every, key=lambda c: c.rank), stopped)


# The critic's terms that are the user's requirements, not matters of taste (critic.measure):
# the subject whole, each placed thing where asked, the required objects in (and the
# excluded out of) the frame. A requirement counts as met at or below REQUIREMENT_MET.
# The worded direction (the critic's `viewpoint`) is not one the gate keeps: where
# something hides the subject from it, walking round is the better photo (the score
# weighs the turn against the subject seen), and the candidate's terms record the trade.
REQUIREMENTS = {"cut": "the subject whole", "placement": "placed where asked",
                "required": "the required objects in frame"}
REQUIREMENT_MET = 0.01
GATE_CHECKS = ("margin", "covered", *REQUIREMENTS)  # choose's own; the rest are the arm's


@dataclass(frozen=True)
class Decision:
    """What reflect made of one scored candidate: chosen, refused (and by which check:
    `margin`, `covered`, a REQUIREMENTS term, or the arm's path check), or not looked at
    (below the chosen)."""

    candidate: Scored
    outcome: str  # "chosen", "refused" or "below the chosen"
    check: str = ""
    reason: str = ""


def choose(result: ReflectResult, start: Scored | Skipped | None, margin: float,
           motion: Callable[[np.ndarray], Verdict] | None
           ) -> tuple[Scored | None, list[Decision]]:
    """The candidate reflect sends, never worse than solve's view `start` (x0 scored):
    by rank (ReflectResult.best's order), the first that scores at least `margin` above
    `start` (or brings the view into covered space from an uncovered `start`), stays in
    covered space when `start` is, keeps every requirement `start` meets (REQUIREMENTS),
    and whose path the robot can take (`motion(T)`: Feasibility.motion; None: no arm).
    `start` itself needs only its path. With no scored `start` (x0 infeasible) the gate
    is rank alone. When neither `start` nor any candidate the gate passes has a path, the
    best one the robot can reach is taken after all, its decision saying what it trades
    (a photo from a view the gate refused, rather than none). Returns the chosen (None
    when the robot can reach none) and the decision on every scored candidate, in rank
    order."""
    every = sorted((c for it in result.iterations for c in it.candidates
                    if isinstance(c, Scored)), key=lambda c: c.rank, reverse=True)
    base = start if isinstance(start, Scored) else None
    gate = {id(c): ("", "") if base is None or c is base else _worse_than(c, base, margin)
            for c in every}
    paths: dict[int, tuple[str, str]] = {}

    def path(c: Scored) -> tuple[str, str]:
        if id(c) not in paths:
            verdict = motion(c.extra["T"]) if motion is not None else None
            paths[id(c)] = ("", "") if verdict is None or verdict.ok else (verdict.check,
                                                                          verdict.reason)
        return paths[id(c)]

    chosen = next((c for c in every if not gate[id(c)][0] and not path(c)[0]), None)
    traded = ""
    if chosen is None:  # nothing the gate passes can be reached: the best that can
        chosen = next((c for c in every if not path(c)[0]), None)
        if chosen is not None:
            traded = (f"taken though {gate[id(chosen)][1]}: solve's view and every candidate "
                      "that passes have no path")
    decisions = []
    after = False  # past the chosen in rank order
    for c in every:
        if c is chosen:
            decisions.append(Decision(c, "chosen", gate[id(c)][0] if traded else "", traded))
            after = True
        elif after and id(c) not in paths:  # never looked at
            decisions.append(Decision(c, "below the chosen"))
        else:
            check, reason = gate[id(c)] if gate[id(c)][0] else path(c)
            decisions.append(Decision(c, "refused", check, reason))
    return chosen, decisions


def _worse_than(c: Scored, start: Scored, margin: float) -> tuple[str, str]:
    """Why `c` may not replace solve's view `start` (the check and its reason), or
    ("", "") when it may."""
    into_covered = c.covered and not start.covered
    if start.covered and not c.covered:
        return "covered", "outside the space the capture covered, where solve's view is not"
    if c.score < start.score + margin and not into_covered:
        return "margin", (f"score {c.score:.2f} is not {margin:.2f} above solve's "
                          f"{start.score:.2f}")
    for term, words in REQUIREMENTS.items():
        before, after = start.extra["terms"].get(term, 0.0), c.extra["terms"].get(term, 0.0)
        if before <= REQUIREMENT_MET < after:
            return term, (f"solve's view has {words} ({term} {before:.2f}), this one "
                          f"not ({term} {after:.2f})")
    return "", ""
