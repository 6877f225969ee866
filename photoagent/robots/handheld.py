"""The photographer without an arm (`execute.driver: handheld`): where to stand and how to
aim for the target pose T*, told relative to the first photo's camera (the capture's
reference view), and a top-down map of the reconstruction that marks it.

Directions are gravity-aligned (world z up): right/left along the first camera's
horizontal right, forward/back along its horizontal viewing direction, up/down along
world z; the turn is the change of heading about world z, the tilt the change of the
optical axis' elevation. A world without metric scale (SfM of unposed photos) has its
distances told as multiples of the first photo's distance to the subject."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from photoagent.geometry import camera_center, wrap_angle, yaw_pitch_of

# Components smaller than these are left out of the words (kept in the numbers): a person
# with a phone places a camera no better than a few centimetres and degrees.
SMALL_M = 0.05
SMALL_OF_DISTANCE = 0.03  # without metric scale: a share of the first photo's distance
SMALL_DEG = 3.0
METRES = "m"
SUBJECT_DISTANCES = "first-photo subject distances"
_MAP_POINTS = 200_000  # enough for a figure; keeps the scatter quick


@dataclass(frozen=True)
class Guidance:
    """The move from the first photo's camera to T*, in the first camera's gravity-aligned
    frame: `right`, `forward`, `up` in `unit` (metres, or multiples of the first photo's
    distance to the subject), the heading change `turn_right_deg` (clockwise seen from
    above) and the elevation change `tilt_up_deg`."""

    right: float
    forward: float
    up: float
    turn_right_deg: float
    tilt_up_deg: float
    unit: str  # METRES or SUBJECT_DISTANCES
    subject_distance: float  # the first photo's camera to the subject, world units
    text: str

    def to_json(self) -> dict[str, float | str]:
        return {"text": self.text, "unit": self.unit, "right": round(self.right, 4),
                "forward": round(self.forward, 4), "up": round(self.up, 4),
                "turn_right_deg": round(self.turn_right_deg, 2),
                "tilt_up_deg": round(self.tilt_up_deg, 2),
                "subject_distance": round(self.subject_distance, 4)}


def horizontal_axes(T_world_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward [3], right [3]) world: the camera's heading in the horizontal plane and
    the horizontal direction to its right, whatever its roll (a phone held in portrait
    or tilted) and, looking straight down, taken from its x axis as `yaw_pitch_of` does."""
    yaw, _ = yaw_pitch_of(T_world_cam[:3, :3])
    forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    return forward, np.cross(forward, [0.0, 0.0, 1.0])


def relative_move(T_ref: np.ndarray, T_target: np.ndarray) -> tuple[float, float, float,
                                                                     float, float]:
    """(right, forward, up, turn_right, tilt_up) from camera T_ref to T_target [4, 4]
    T_world_cam: world units along `horizontal_axes(T_ref)` and world z; radians, the
    turn clockwise seen from above, the tilt positive when T_target looks higher."""
    forward, right = horizontal_axes(T_ref)
    step = camera_center(T_target) - camera_center(T_ref)
    yaw_ref, pitch_ref = yaw_pitch_of(T_ref[:3, :3])
    yaw, pitch = yaw_pitch_of(T_target[:3, :3])
    return (float(step @ right), float(step @ forward), float(step[2]),
            -wrap_angle(yaw - yaw_ref), pitch - pitch_ref)


def guidance(T_ref: np.ndarray, T_target: np.ndarray, metric: bool, subject: np.ndarray,
             subject_name: str = "the subject", reference_name: str = "the first photo"
             ) -> Guidance:
    """Where to stand and how to aim for T_target [4, 4], told from the camera T_ref [4, 4]
    of `reference_name` (both T_world_cam); `subject` [3] world is the anchor whose
    distance from T_ref is the unit when the world is not `metric`."""
    distance = float(np.linalg.norm(camera_center(T_ref) - np.asarray(subject, dtype=float)))
    if not metric and distance <= 0:
        raise ValueError("guidance: the first photo's camera sits on the subject")
    unit_length = 1.0 if metric else distance
    right, forward, up, turn, tilt = relative_move(T_ref, T_target)
    move = Guidance(right / unit_length, forward / unit_length, up / unit_length,
                    math.degrees(turn), math.degrees(tilt),
                    METRES if metric else SUBJECT_DISTANCES, distance, "")
    return replace(move, text=describe(move, subject_name, reference_name))


def describe(move: Guidance, subject_name: str = "the subject",
             reference_name: str = "the first photo") -> str:
    """The move in words, e.g. "Stand 2.1 m to the left of where the first photo was
    taken, 0.4 m lower, turned 25° right, tilted 10° down."; components under SMALL_M
    (SMALL_OF_DISTANCE) and SMALL_DEG are left out."""
    metric = move.unit == METRES
    small = SMALL_M if metric else SMALL_OF_DISTANCE

    def amount(v: float) -> str:
        v = abs(v)
        text = f"{v:.1f}" if v >= 0.95 else f"{v:.2g}"
        return f"{text} m" if metric else f"{text} d"

    # (value, words as the first phrase, words after it)
    places = [(move.right, "to the right of", "to the right"),
              (-move.right, "to the left of", "to the left"),
              (move.forward, "in front of", "further forward"),
              (-move.forward, "behind", "further back"),
              (move.up, "higher than", "higher"),
              (-move.up, "lower than", "lower")]
    said = [(amount(v), first, later) for v, first, later in places if v >= small]
    where = f"where {reference_name} was taken"
    if said:
        phrases = [f"{said[0][0]} {said[0][1]} {where}"] + [f"{a} {later}"
                                                              for a, _, later in said[1:]]
    else:
        phrases = [where]
    aims = [(move.turn_right_deg, "turned {}° right"), (-move.turn_right_deg, "turned {}° left"),
            (move.tilt_up_deg, "tilted {}° up"), (-move.tilt_up_deg, "tilted {}° down")]
    turns = [words.format(round(v)) for v, words in aims if v >= SMALL_DEG]
    text = "Stand " + ", ".join(phrases + (turns or [f"aimed as {reference_name} was"])) + "."
    if not metric:
        text += (f" d is {reference_name}'s distance to {subject_name}: the world model has "
                 "no metric scale.")
    return text


def top_down_map(path: Path, points: np.ndarray, colours: np.ndarray | None,
                 cameras: list[np.ndarray], T_ref: np.ndarray, T_target: np.ndarray,
                 subject: np.ndarray, subject_name: str, unit_length: float, unit: str) -> None:
    """Write a PNG map seen from above, drawn in the first camera's gravity-aligned frame
    (origin at its camera, up the page its horizontal viewing direction, `unit_length`
    world units per axis unit `unit`): the reconstruction's `points` [N, 3] world with
    `colours` [N, 3] in [0, 1] (None: shaded by height), the capture `cameras`
    (T_world_cam [4, 4] each), the first photo (`T_ref`) and T* (`T_target`) with their
    headings, the subject [3] world and a dashed line from the first photo to T*."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    forward, right = horizontal_axes(T_ref)
    origin = camera_center(T_ref)

    def plane(xyz: np.ndarray) -> np.ndarray:  # [M, 3] world -> [M, 2] (right, forward)
        d = np.atleast_2d(xyz) - origin
        return np.stack([d @ right, d @ forward], axis=1) / unit_length

    def heading(T: np.ndarray) -> np.ndarray:  # [2] unit vector in the map
        h = horizontal_axes(T)[0]
        return np.array([h @ right, h @ forward])

    order = np.argsort(points[:, 2])  # highest drawn last: what is seen from above
    if len(order) > _MAP_POINTS:
        order = order[np.linspace(0, len(order) - 1, _MAP_POINTS).astype(int)]
    shown = points[order]
    xy = plane(shown)
    marks = plane(np.array([camera_center(T) for T in cameras] + [camera_center(T_target),
                                                                  np.asarray(subject)]))
    lo = np.minimum(np.quantile(xy, 0.01, axis=0), marks.min(axis=0))
    hi = np.maximum(np.quantile(xy, 0.99, axis=0), marks.max(axis=0))
    pad = 0.08 * float(np.max(hi - lo)) + 1e-6
    lo, hi = lo - pad, hi + pad
    arrow = 0.07 * float(np.max(hi - lo))

    fig, ax = plt.subplots(figsize=(7.5, 7.5), dpi=110)
    ax.set_facecolor("#f4f4f4")
    if colours is not None:
        ax.scatter(xy[:, 0], xy[:, 1], s=1.5, c=colours[order], linewidths=0, rasterized=True)
    else:
        ax.scatter(xy[:, 0], xy[:, 1], s=1.5, c=shown[:, 2], cmap="Greys", linewidths=0,
                   rasterized=True)
    for T in cameras:
        c, h = plane(camera_center(T))[0], heading(T)
        ax.plot(*c, "o", color="#555", ms=3)
        ax.plot(*np.stack([c, c + 0.5 * arrow * h]).T, color="#555", lw=0.8)
    start, goal = np.zeros(2), plane(camera_center(T_target))[0]
    ax.plot(*np.stack([start, goal]).T, "--", color="#d62728", lw=1.2)
    for c, h, colour, label in ((start, heading(T_ref), "#1f77b4", "first photo"),
                                (goal, heading(T_target), "#d62728", "stand here (T*)")):
        ax.annotate("", xy=c + arrow * h, xytext=c,
                    arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 2})
        ax.plot(*c, "o", color=colour, ms=8, label=label)
    ax.plot(*plane(subject)[0], "*", color="#ff7f0e", ms=16, markeredgecolor="k",
            label=subject_name)
    ax.plot([], [], "o", color="#555", ms=3, label="capture cameras")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel(f"right of the first photo ({unit})")
    ax.set_ylabel(f"forward, the first photo's heading ({unit})")
    ax.set_title("Top view: where to stand")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax.grid(color="#ccc", lw=0.5)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
