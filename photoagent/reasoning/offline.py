"""The offline planner: an instruction's reading (parsing.py) against the detections,
giving the anchor, g and the critic's criteria with the reasoning in the sections of the
Sec. III-B prompt (prose.py).

The anchor is the first named object that was detected (subjects.py); a placement
belongs to the object its clause names. The framed part of the anchor (a figure's top
share for close shots) gives the distance for the shot's target fill, or the distance
the instruction gives; s = rho0 / rho. When a second object must land in a region of the
frame, or another object hides the anchor, a small search near the worded view
(view_search.py) finds the closest view that satisfies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.artifacts import Constraints, Criteria, DetectedObject, Placement
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, Spherical, camera_center
from photoagent.perception.freespace import FreeSpace
from photoagent.reasoning.critic import VIEW_TOLERANCE_DEG, corners
from photoagent.reasoning.intent import Plan
from photoagent.reasoning.lexicon import FILLER, PLACES, SHOTS
from photoagent.reasoning.paraphrase import Paraphraser
from photoagent.reasoning.parsing import read
from photoagent.reasoning.prose import reasoning_prose
from photoagent.reasoning.reading import Filled, Reading, Relation
from photoagent.reasoning.solver import AnchorFrame, anchor_frame
from photoagent.reasoning.subjects import (
    Subject,
    box_of,
    group_facing,
    owner_object,
    related_objects,
    resolve_subject,
)
from photoagent.reasoning.view_search import adjust_view, keep_above_support, rho_for_fill
from photoagent.vocabulary import canonical, same_object

FIGURES = ("person", "doll")  # labels framed from the top for close shots


@dataclass(frozen=True)
class PlannerScene:
    """The planner's Z: detections, the camera and the reference view."""

    objects: list[DetectedObject]  # subject first (detect's order)
    K: Intrinsics
    T_reference: np.ndarray  # [4, 4] T_world_cam of the view the detections refer to
    servo: dict[str, Any]  # the solve.servo config
    free_space: FreeSpace | None = None  # the captured depth's evidence of empty space
    support_heights: tuple[float, ...] = ()  # z of the horizontal planes detect found

    def completed(self) -> PlannerScene:
        """The scene with each truncated object's box reaching down to the support below
        it (the highest plane under it, else z = 0): an object cut by the frame of every
        view still stands on something."""
        objects = []
        for o in self.objects:
            if not o.truncated:
                objects.append(o)
                continue
            low = o.center_world[2] - o.extent[2] / 2
            high = o.center_world[2] + o.extent[2] / 2
            floor = max((h for h in self.support_heights if h < low - 0.02), default=0.0)
            floor = min(floor, low)
            objects.append(o.model_copy(update={
                "center_world": [o.center_world[0], o.center_world[1], (floor + high) / 2],
                "extent": [o.extent[0], o.extent[1], high - floor]}))
        return PlannerScene(objects, self.K, self.T_reference, self.servo, self.free_space,
                            self.support_heights)


@dataclass(frozen=True)
class Composition:
    """A reference photo's measured composition (photoagent/reasoning/reference.py)."""

    center_uv: tuple[float, float]
    fill: float  # share of the frame's limiting side the dominant subject spans
    horizon_tilt_deg: float | None


def plan(instruction: str, scene: PlannerScene, reference: Composition | None = None,
         paraphraser: Paraphraser | None = None) -> Plan:
    """The offline answer for `instruction` in `scene`; with a `paraphraser`, words the
    lexicon does not hold are read by meaning too (paraphrase.py)."""
    if not scene.objects:
        raise InputError("detections.json has no objects to photograph")
    scene = scene.completed()
    parsed = _understood(instruction, paraphraser)
    subject = resolve_subject(parsed, scene.objects)
    anchor, members = subject.anchor, subject.members
    _own_words_unmatched(parsed, subject, scene.objects)
    group_ids = {o.id for o in members}
    notes: list[str] = []
    if subject.stands_in:
        notes.append(f"no detection is labelled as the instruction names its subject "
                     f"({subject.named.split(' (')[0]!r}): took detect's likely subject, "
                     f"{anchor.id}")
    slots = parsed.slots
    placed = _bind_placements(parsed, anchor, group_ids, scene.objects)
    _avoid_excluded(parsed, notes)

    figure = all(canonical(o.label) in FIGURES for o in members)
    facing = group_facing(members)
    related = related_objects(parsed, anchor, scene.objects, notes)
    # framed with the subject: what it stands in front of, behind or beside (not a
    # background, which may be a house behind a dog)
    framed = members + [o for r, o in related if r.kind != "in_background"
                        and o.id not in group_ids]
    low, high = box_of(framed)
    shot_name = _value(slots, "shot", "full" if len(members) > 1 else "medium")
    if "shot" not in slots:
        notes.append(f"no shot size given: a {shot_name} shot")
    shot = SHOTS[shot_name]
    fill = shot.fill
    if parsed.fill is not None:
        fill = float(np.clip(parsed.fill.value, 0.05, 1.5))
        notes.append(f"{parsed.fill.why}: the fill {fill:.2f} instead of the shot's")

    # The framed part: a figure's top share for close shots, else the whole box.
    point = (low + high) / 2
    height = float(high[2] - low[2])
    cropped = figure and len(members) == 1 and shot.figure_part < 1.0
    if cropped:
        height *= shot.figure_part
        point = np.array([point[0], point[1], high[2] - height / 2])
        notes.append(f"a {shot_name} of a figure frames its top {shot.figure_part:.0%}")

    frame = anchor_frame(point, facing, scene.T_reference)
    reference_azimuth = _azimuth_of_reference(frame, scene.T_reference)
    _relation_view(parsed, related, anchor, frame, reference_azimuth)
    theta_deg = _theta(slots, frame, reference_azimuth, facing is not None, notes)
    phi_deg = float(_value(slots, "phi_deg", np.clip(
        _elevation_of_reference(frame, scene.T_reference), 5.0, 35.0)))
    if "phi_deg" not in slots:
        notes.append(f"no angle given: the first view's elevation, kept within 5-35 deg "
                     f"({phi_deg:.0f} deg)")

    uv, anchor_region, place_name = _anchor_placement(slots, theta_deg, figure, shot_name,
                                                      facing is not None)
    if reference is not None:
        uv, fill = reference.center_uv, reference.fill
        anchor_region, place_name = None, "as in the reference"
        notes.append(f"the reference photo sets the placement ({uv[0]:.2f}, {uv[1]:.2f}) "
                     f"and the fill {fill:.2f}"
                     + ("" if reference.horizon_tilt_deg is None else
                        f"; its horizon tilts {reference.horizon_tilt_deg:.1f} deg, but the "
                        "camera keeps zero roll (DESIGN.md §3)"))

    part_low = np.array([low[0], low[1], frame.point[2] - height / 2])
    part_high = np.array([high[0], high[1], frame.point[2] + height / 2])
    rho = rho_for_fill(corners((part_low, part_high)), fill, frame, theta_deg, phi_deg, scene.K)
    if parsed.distance_m is not None:
        rho = float(parsed.distance_m.value)
        notes.append(f"{parsed.distance_m.why} (world units: metres in a metric world)")
    phi_deg = keep_above_support(frame, rho, phi_deg, float(low[2]), notes)

    secondaries = _secondaries(placed, notes)
    explicit = {k for k in ("theta_deg", "phi_deg") if k in slots and not slots[k].soft}
    whole = shot.whole and not cropped
    x = Spherical(rho, math.radians(theta_deg), math.radians(phi_deg))
    x, blocked, view_notes = adjust_view(
        x, frame, uv, scene, framed, secondaries,
        VIEW_TOLERANCE_DEG["theta"] if "theta_deg" in explicit else 40.0,
        VIEW_TOLERANCE_DEG["phi"] if "phi_deg" in explicit else 20.0, float(low[2]), whole,
        free_theta="theta_deg" not in explicit)
    notes += view_notes

    others = [o for o in scene.objects if o.id not in group_ids]
    criteria = Criteria(
        shot=shot_name, target_fill=round(fill, 4), anchor_whole=whole,
        in_frame=[o.id for o in framed if whole] + [p.object for p in secondaries]
        + [o.id for r, o in related if r.kind == "in_background"],
        placements=[Placement(object=anchor.id, u=uv[0], v=uv[1],
                              region=None if anchor_region is None else list(anchor_region),
                              name=place_name), *secondaries],
        min_elevation_deg=60.0 if phi_deg >= 60 else None,
        worded_theta_deg=round(theta_deg, 3) if "theta_deg" in explicit else None,
        worded_phi_deg=round(phi_deg, 3) if "phi_deg" in explicit else None,
    )
    g = Constraints(u=round(uv[0], 4), v=round(uv[1], 4), s=round(frame.rho0 / x.rho, 5),
                    theta_deg=round(math.degrees(x.theta), 3),
                    phi_deg=round(math.degrees(x.phi), 3))
    notes += _reading_notes(parsed, anchor)
    reasoning = reasoning_prose(instruction, subject, others, slots, placed, g, x, frame,
                                shot_name, place_name, blocked, view_notes, facing is not None)
    return Plan(anchor=anchor.id, anchor_point_world=[round(float(v), 5) for v in frame.point],
                anchor_facing_yaw_deg=None if facing is None else math.degrees(facing),
                group=[o.id for o in members] if len(members) > 1 else [],
                g=g, criteria=criteria, reasoning=reasoning, notes=notes,
                unknown_words=parsed.unknown)


def _understood(instruction: str, paraphraser: Paraphraser | None) -> Reading:
    """The instruction's reading; an InputError listing the words when it asks for
    nothing understood (Reading.usable: "Make it pop", "Wow me with the lamp")."""
    parsed = read(instruction, paraphraser)
    if not parsed.usable() and parsed.unknown:
        named = ", ".join(m.words for m in parsed.mentions)
        raise InputError(f"the instruction {instruction!r} asks for nothing this planner "
                         f"understands (not understood: {', '.join(parsed.unknown)}"
                         f"{'; named: ' + named if named else ''}): say what photo to take "
                         "of it: a shot size, an angle or a placement")
    return parsed


def _own_words_unmatched(parsed: Reading, subject: Subject, objects: list[DetectedObject]
                         ) -> None:
    """A phrase in the user's own words that names no detection and stands for nothing
    is words not understood ("with a flurbish glow")."""
    stood_for = subject.named.split(" (")[0] if subject.stands_in else None
    parsed.unknown = list(dict.fromkeys(parsed.unknown + [
        word for m in parsed.mentions if m.own_words and m.words != stood_for
        and not any(same_object(o.label, m.noun) for o in objects)
        for word in m.words.split() if word not in FILLER]))


def _bind_placements(parsed: Reading, anchor: DetectedObject, group_ids: set[str],
                     objects: list[DetectedObject]) -> dict[str, Filled]:
    """Each placement bound to its object (Reading.owner); the anchor's (or its group's)
    becomes the place slot, the others are returned by object id. Two places for one
    object are a conflict."""
    placed: dict[str, Filled] = {}
    for filled in parsed.placements:
        target = owner_object(parsed, filled, objects)
        key = anchor.id if target is None or target.id in group_ids else target.id
        if key in placed and placed[key].value != filled.value:
            parsed.conflicts.append(f"place of {key}: '{placed[key].words}' against "
                                    f"'{filled.words}'; the first kept")
        placed.setdefault(key, filled)
    if anchor.id in placed:
        parsed.offer("place", placed.pop(anchor.id))
    return placed


def _secondaries(placed: dict[str, Filled], notes: list[str]) -> list[Placement]:
    """The other objects' placements with their regions (looking room is the anchor's)."""
    out = []
    for oid, filled in placed.items():
        place = PLACES[filled.value]
        if place.uv is None or place.region is None:
            notes.append(f"'{filled.value}' for {oid}: only the anchor gets looking room; "
                         "ignored")
            continue
        out.append(Placement(object=oid, u=place.uv[0], v=place.uv[1],
                             region=list(place.region), name=filled.value))
    return out


def _reading_notes(parsed: Reading, anchor: DetectedObject) -> list[str]:
    """What the reading could not use: conflicts, numbers, words."""
    notes = [f"conflict: {c}" for c in parsed.conflicts]
    notes += [f"'{p.words}' read as '{p.phrase}' (a paraphrase: cosine {p.similarity:.2f}, "
              f"{p.margin:.2f} over another meaning)" for p in parsed.paraphrases]
    if parsed.unplaced_numbers:
        notes.append(f"numbers not understood (no effect): "
                     f"{', '.join(parsed.unplaced_numbers)}")
    if parsed.unknown:
        notes.append(f"words not understood (no effect): {', '.join(parsed.unknown)}")
        if not parsed.mentions:
            notes.append("no object noun recognised: if one of those words names the "
                         f"subject, it is not in the noun table; took {anchor.id}")
    return notes


def _relation_view(parsed: Reading, related: list[tuple[Relation, DetectedObject]],
                   anchor: DetectedObject, frame: AnchorFrame, reference_azimuth: float
                   ) -> None:
    """The view a relation asks for, as the theta slot when no direction is worded (a
    mood's yields): "X in front of Y" and "X with Y in the background" from X's side away
    from Y; "X behind Y" and "X over Y's shoulder" from beyond Y; "X next to Y" across
    the line between them, on the side nearer the first view."""
    for relation, other in related:
        away = np.subtract(anchor.center_world, other.center_world)[:2]
        azimuth = math.atan2(away[1], away[0])
        if relation.kind in ("behind", "over_shoulder"):
            azimuth += math.pi
        elif relation.kind == "side_by_side":
            sides = [azimuth + math.pi / 2, azimuth - math.pi / 2]
            azimuth = min(sides, key=lambda a: abs(math.remainder(
                a - frame.psi - math.radians(reference_azimuth), math.tau)))
        theta = math.degrees(math.remainder(azimuth - frame.psi, math.tau))
        held = parsed.slots.get("theta_deg")
        if held is None or held.soft:
            parsed.slots["theta_deg"] = Filled(
                round(theta, 3), relation.words,
                f"'{relation.words}': the view that shows it ({relation.kind.replace('_', ' ')})")


def _value(slots: dict[str, Filled], slot: str, default: Any) -> Any:
    return slots[slot].value if slot in slots else default


def _avoid_excluded(parsed: Reading, notes: list[str]) -> None:
    """Values a negation rules out ("not from above", "no close-up") fill no slot; an
    empty slot whose default they rule out takes the nearest other: a medium shot ruled
    out is a full one, the front a three-quarter view, an elevation below 20 deg (eye
    level, low) 30 deg. A mood word's value they rule out is dropped."""
    for slot, ruled_out in parsed.excluded.items():
        values = [f.value for f in ruled_out]
        words = ", ".join(f"'{f.words}'" for f in ruled_out)
        notes.append(f"ruled out by a negation: {words}")
        held = parsed.slots.get(slot)
        if held is not None and held.soft and held.value in values:
            del parsed.slots[slot]
        if slot in parsed.slots:
            continue
        instead = None
        if slot == "shot" and "medium" in values:
            instead = "full"
        elif slot == "theta_deg" and 0.0 in values:
            instead = "three-quarter"
        elif slot == "phi_deg" and any(isinstance(v, float) and v < 20 for v in values):
            instead = 30.0
        if instead is not None:
            parsed.slots[slot] = Filled(instead, ruled_out[0].words,
                                        f"{words} ruled out: {instead}")


def _azimuth_of_reference(frame: AnchorFrame, T_reference: np.ndarray) -> float:
    """The reference view's theta around the anchor (deg)."""
    offset = camera_center(T_reference) - frame.point
    return math.degrees(math.atan2(offset[1], offset[0]) - frame.psi)


def _elevation_of_reference(frame: AnchorFrame, T_reference: np.ndarray) -> float:
    offset = camera_center(T_reference) - frame.point
    return math.degrees(math.asin(offset[2] / np.linalg.norm(offset)))


def _theta(slots: dict[str, Filled], frame: AnchorFrame, reference_azimuth: float,
           has_front: bool, notes: list[str]) -> float:
    value = _value(slots, "theta_deg", 0.0)
    if isinstance(value, str):  # profile / three-quarter: the side nearer the first view
        magnitude = 90.0 if value == "profile" else 35.0
        side = math.sin(math.radians(reference_azimuth))
        value = magnitude if side >= 0 else -magnitude
    if "theta_deg" not in slots:
        notes.append("no direction given: " + ("from the front" if has_front
                                                else "from the side it was first seen"))
    elif not has_front:
        notes.append("the subject has no known front: directions are taken from the side "
                     "it was first seen")
    return float(value)


def _anchor_placement(slots: dict[str, Filled], theta_deg: float, figure: bool, shot: str,
                      has_front: bool) -> tuple[tuple[float, float],
                                                tuple[float, ...] | None, str]:
    name = _value(slots, "place", None)
    if name is None:
        side_on = abs(math.sin(math.radians(theta_deg))) > 0.5
        name = "thirds" if has_front and figure and side_on and shot != "wide" else "center"
    place = PLACES[name]
    if place.uv is not None:
        return place.uv, place.region, name
    # Looking room: the subject's facing points to image left when theta > 0.
    looks_left = math.sin(math.radians(theta_deg)) > 0 if has_front else False
    u = 2 / 3 if looks_left else 1 / 3
    return (u, 0.5), None, "on a third line with looking room" if has_front else "left third line"


