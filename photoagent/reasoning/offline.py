"""The offline planner: a deterministic reading of the photographer's vocabulary
(photoagent/reasoning/lexicon.py) against the detections, giving the anchor, g and the
critic's criteria with the reasoning in the sections of the Sec. III-B prompt.

Reading an instruction: object nouns (vocabulary.py) and lexicon phrases are found in the
text; the instruction is cut into clauses at "and", commas and semicolons, and a
placement phrase belongs to the object of its clause ("centre the cup and put the can in
the upper-right quadrant"). The anchor is the first named object that was detected (the
head of "X's Y" is Y); a plural naming several detections frames them as a group. Words
that are neither nouns, lexicon phrases nor filler are reported, not ignored.

Geometry: the framed part of the anchor (a figure's top share for close shots) gives the
distance for the shot's target fill; s = rho0 / rho. When a second object must land in
a region of the frame, or another object hides the anchor, a small search over theta,
phi and rho near the worded view finds the closest view that satisfies it.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.artifacts import Constraints, Criteria, DetectedObject, Placement
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, Spherical, camera_center, project, spherical_to_look_at
from photoagent.perception.freespace import HIDDEN, FreeSpace
from photoagent.reasoning.intent import Diagnosis, Plan, Reasoning
from photoagent.reasoning.lexicon import FILLER, PERSON_PRONOUNS, PLACES, SHOTS
from photoagent.reasoning.parsing import Filled, Reading, Relation, read
from photoagent.reasoning.solver import AnchorFrame, anchor_frame, pose_at
from photoagent.vocabulary import canonical, is_plural, same_object

FIGURES = ("person", "doll")  # labels framed from the top for close shots
_MIN_CAMERA_HEIGHT = 0.05  # above the anchor's bottom (its support), m
# How much a view change costs against what it fixes: 30 deg of theta (or 1/e of rho)
# weighs as much as a quarter of the sight lines blocked.
_CHANGE_WEIGHT = 0.5
_PLACEMENT_TOLERANCE = 0.05  # a remaining placement miss worth turning far for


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


@dataclass
class _Subject:
    anchor: DetectedObject
    members: list[DetectedObject]  # the anchor alone, or a group
    named: str  # how the instruction named it
    not_found: list[str] = field(default_factory=list)
    # the user's own words named no detection: detect's likely subject stands in for them
    stands_in: bool = False


def _resolve_subject(parsed: Reading, objects: list[DetectedObject]) -> _Subject:
    order = list(parsed.mentions)
    for i in range(len(order) - 1):  # "the cleaning robot's cabin": the cabin is the head
        if parsed.text[order[i].end:order[i].end + 2] == "'s":
            order[i], order[i + 1] = order[i + 1], order[i]
    not_found, own = [], []
    for mention in order:
        matches = [o for o in objects if same_object(o.label, mention.noun)]
        if not matches:
            (own if mention.own_words else not_found).append(mention)
            continue
        members = matches if is_plural(mention.words) and len(matches) > 1 else matches[:1]
        return _Subject(members[0], members, mention.words, [m.noun for m in not_found])
    if own and not not_found:  # no detector could name it: detect's likely subject
        return _Subject(objects[0], objects[:1], f"{own[0].words} (in the user's own "
                        "words; detect's likely subject)", stands_in=True)
    not_found = [m.noun for m in not_found]
    if not_found:
        found = ", ".join(sorted({o.label for o in objects}))
        raise InputError(f"the instruction names {', '.join(map(repr, not_found))}, but the "
                         f"detections hold only: {found}")
    words = set(re.findall(r"[a-z]+", parsed.text))
    if words & PERSON_PRONOUNS:
        people = [o for o in objects if canonical(o.label) == "person"]
        if people:
            return _Subject(people[0], people[:1], "a pronoun for a person")
    return _Subject(objects[0], objects[:1], "no object named: detect's likely subject")


def _box(members: list[DetectedObject]) -> tuple[np.ndarray, np.ndarray]:
    """Union of the members' world boxes: (low [3], high [3])."""
    lows = [np.subtract(o.center_world, np.divide(o.extent, 2)) for o in members]
    highs = [np.add(o.center_world, np.divide(o.extent, 2)) for o in members]
    return np.min(lows, axis=0), np.max(highs, axis=0)


def _group_facing(members: list[DetectedObject]) -> float | None:
    """A subject's facing (rad): a group's mean direction, or for a pair facing each other
    the first one's (so their profile view, theta = +-90 deg, shows both faces)."""
    yaws = [math.radians(o.facing_yaw_deg) for o in members if o.facing_yaw_deg is not None]
    if len(yaws) != len(members) or not yaws:
        return None
    mean = np.array([sum(math.cos(y) for y in yaws), sum(math.sin(y) for y in yaws)])
    if np.linalg.norm(mean) < 0.5 * len(yaws):
        return yaws[0]
    return math.atan2(mean[1], mean[0])


def plan(instruction: str, scene: PlannerScene, reference: Composition | None = None) -> Plan:
    """The offline answer for `instruction` in `scene`."""
    if not scene.objects:
        raise InputError("detections.json has no objects to photograph")
    scene = scene.completed()
    parsed = read(instruction)
    if not (parsed.mentions or parsed.slots or parsed.placements or parsed.excluded
            or parsed.distance_m or parsed.fill) and parsed.unknown:
        raise InputError(f"the instruction {instruction!r} asks for nothing this planner "
                         f"understands (not understood: {', '.join(parsed.unknown)}): name "
                         "the subject, a shot size, an angle or a placement")
    subject = _resolve_subject(parsed, scene.objects)
    anchor, members = subject.anchor, subject.members
    # A phrase in the user's own words that names no detection and stands for nothing
    # is words not understood ("with a flurbish glow").
    stood_for = subject.named.split(" (")[0] if subject.stands_in else None
    parsed.unknown = list(dict.fromkeys(parsed.unknown + [
        word for m in parsed.mentions if m.own_words and m.words != stood_for
        and not any(same_object(o.label, m.noun) for o in scene.objects)
        for word in m.words.split() if word not in FILLER]))
    group_ids = {o.id for o in members}
    notes: list[str] = []
    if subject.stands_in:
        notes.append(f"no detection is labelled as the instruction names its subject "
                     f"({subject.named.split(' (')[0]!r}): took detect's likely subject, "
                     f"{anchor.id}")

    # Placements bound to their clause's object; the anchor's is its place slot.
    slots = parsed.slots
    placed: dict[str, Filled] = {}  # object id -> its place
    for filled in parsed.placements:
        target = _owner_object(parsed, filled, scene.objects)
        key = anchor.id if target is None or target.id in group_ids else target.id
        if key in placed and placed[key].value != filled.value:
            parsed.conflicts.append(f"place of {key}: '{placed[key].words}' against "
                                    f"'{filled.words}'; the first kept")
        placed.setdefault(key, filled)
    if anchor.id in placed:
        parsed.offer("place", placed.pop(anchor.id))
    _avoid_excluded(parsed, notes)

    figure = all(canonical(o.label) in FIGURES for o in members)
    facing = _group_facing(members)
    related = _related(parsed, anchor, scene.objects, notes)
    # framed with the subject: what it stands in front of, behind or beside (not a
    # background, which may be a house behind a dog)
    framed = members + [o for r, o in related if r.kind != "in_background"
                        and o.id not in group_ids]
    low, high = _box(framed)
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
    corners = np.array([np.where(np.array(s) > 0, part_high, part_low)
                        for s in itertools.product((0, 1), repeat=3)])
    rho = rho_for_fill(corners, fill, frame, theta_deg, phi_deg, scene.K)
    if parsed.distance_m is not None:
        rho = float(parsed.distance_m.value)
        notes.append(f"{parsed.distance_m.why} (world units: metres in a metric world)")
    phi_deg = _keep_above_support(frame, rho, phi_deg, float(low[2]), notes)

    secondaries = []
    for oid, filled in placed.items():
        name = filled.value
        place = PLACES[name]
        if place.uv is None or place.region is None:
            notes.append(f"'{name}' for {oid}: only the anchor gets looking room; ignored")
            continue
        secondaries.append(Placement(object=oid, u=place.uv[0], v=place.uv[1],
                                     region=list(place.region), name=name))
    explicit = {k for k in ("theta_deg", "phi_deg") if k in slots and not slots[k].soft}
    whole = shot.whole and not cropped
    x = Spherical(rho, math.radians(theta_deg), math.radians(phi_deg))
    x, blocked, view_notes = _adjust_view(
        x, frame, uv, scene, framed, secondaries, 15.0 if "theta_deg" in explicit else 40.0,
        10.0 if "phi_deg" in explicit else 20.0, float(low[2]), whole,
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
    )
    g = Constraints(u=round(uv[0], 4), v=round(uv[1], 4), s=round(frame.rho0 / x.rho, 5),
                    theta_deg=round(math.degrees(x.theta), 3),
                    phi_deg=round(math.degrees(x.phi), 3))
    notes += [f"conflict: {c}" for c in parsed.conflicts]
    if parsed.unplaced_numbers:
        notes.append(f"numbers not understood (no effect): "
                     f"{', '.join(parsed.unplaced_numbers)}")
    if parsed.unknown:
        notes.append(f"words not understood (no effect): {', '.join(parsed.unknown)}")
        if not parsed.mentions:
            notes.append("no object noun recognised: if one of those words names the "
                         f"subject, it is not in the noun table; took {anchor.id}")
    reasoning = _reasoning(instruction, subject, others, slots, placed, g, x, frame, shot_name,
                           place_name, blocked, view_notes, facing is not None)
    return Plan(anchor=anchor.id, anchor_point_world=[round(float(v), 5) for v in frame.point],
                anchor_facing_yaw_deg=None if facing is None else math.degrees(facing),
                group=[o.id for o in members] if len(members) > 1 else [],
                g=g, criteria=criteria, reasoning=reasoning, notes=notes,
                unknown_words=parsed.unknown)


def _related(parsed: Reading, anchor: DetectedObject, objects: list[DetectedObject],
             notes: list[str]) -> list[tuple[Relation, DetectedObject]]:
    """The relations of the anchor X to other detections Y, with each Y."""
    out = []
    for relation in parsed.relations:
        if not same_object(anchor.label, relation.subject.noun):
            continue
        other = next((o for o in objects if o.id != anchor.id
                      and same_object(o.label, relation.other.noun)), None)
        if other is None:
            notes.append(f"'{relation.words}': {relation.other.words} is not detected")
        else:
            out.append((relation, other))
    return out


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


def _owner_object(parsed: Reading, filled: Filled, objects: list[DetectedObject]
                  ) -> DetectedObject | None:
    """The detection a placement belongs to (Reading.owner), if it is detected."""
    owner = parsed.owner(filled)
    if owner is None:
        return None
    return next((o for o in objects if same_object(o.label, owner.noun)), None)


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


def rho_for_fill(corners: np.ndarray, fill: float, frame: AnchorFrame, theta_deg: float,
                 phi_deg: float, K: Intrinsics) -> float:
    """The distance at which the points `corners` [N, 3] world (a box's) seen from (theta,
    phi) span `fill` of the frame's limiting side, perspective included (bisection on the
    projected points)."""
    size = float(np.linalg.norm(corners.max(axis=0) - corners.min(axis=0)))

    def span(rho: float) -> float:
        x = Spherical(rho, math.radians(theta_deg), math.radians(phi_deg))
        uv, z = project(corners, spherical_to_look_at(frame.point, x, frame.psi), K)
        if np.any(z <= 0):
            return math.inf
        extent = uv.max(axis=0) - uv.min(axis=0)
        return max(extent[0] / K.width, extent[1] / K.height)

    near, far = 0.5 * size + 0.01, 50.0 * size + 1.0
    for _ in range(40):
        middle = math.sqrt(near * far)
        near, far = (middle, far) if span(middle) > fill else (near, middle)
    return far


def _keep_above_support(frame: AnchorFrame, rho: float, phi_deg: float, bottom: float,
                        notes: list[str]) -> float:
    lowest = (bottom + _MIN_CAMERA_HEIGHT - frame.point[2]) / rho
    if math.sin(math.radians(phi_deg)) >= lowest:
        return phi_deg
    raised = math.degrees(math.asin(float(np.clip(lowest, -1.0, 1.0))))
    notes.append(f"elevation raised from {phi_deg:.0f} to {raised:.0f} deg to keep the "
                 "camera above the subject's support")
    return raised


def _adjust_view(x: Spherical, frame: AnchorFrame, uv: tuple[float, float],
                 scene: PlannerScene, members: list[DetectedObject],
                 secondaries: list[Placement], max_theta_deg: float, max_phi_deg: float,
                 bottom: float, whole: bool, free_theta: bool
                 ) -> tuple[Spherical, float, list[str]]:
    """The view nearest `x` where the placed objects land in their regions, nothing hides
    the anchor and (when `whole`) all of it stays in frame; `x` itself when it does. With
    `free_theta` (no direction worded) a placement the near views miss is looked for all
    the way round the anchor."""
    by_id = {o.id: o for o in scene.objects}
    member_ids = {o.id for o in members}
    low, high = _box(members)
    blockers = [_box([o]) for o in scene.objects if o.id not in member_ids
                and not _boxes_touch(_box([o]), (low, high))]
    corners = np.array([np.where(np.array(s) > 0, high, low)
                        for s in itertools.product((0, 1), repeat=3)])
    # A placed object should be seen too: what may stand in front of each.
    placed_blockers = {p.object: [_box([o]) for o in scene.objects if o.id != p.object
                                  and not _boxes_touch(_box([o]), _box([by_id[p.object]]))]
                       for p in secondaries}

    costs: dict[tuple[float, float, float], tuple[float, float]] = {}

    def cost(candidate: Spherical) -> tuple[float, float]:
        # The all-round pass goes over the near views again: each is costed once.
        key = (candidate.rho, candidate.theta, candidate.phi)
        if key not in costs:
            costs[key] = view_cost(candidate)
        return costs[key]

    def view_cost(candidate: Spherical) -> tuple[float, float]:
        T = pose_at(frame, candidate, uv, scene.K, scene.servo)[1].T_world_cam
        eye = camera_center(T)
        blocked = _blocked_share(eye, low, high, blockers, scene.free_space)
        # Seeing the anchor matters more than seeing all of it: a capped overflow term.
        miss = 0.5 * min(_overflow(corners, T, scene.K), 1.0) if whole else 0.0
        for p in secondaries:
            miss += _placement_miss(by_id[p.object], p, T, scene.K)
            miss += _blocked_share(eye, *_box([by_id[p.object]]), placed_blockers[p.object],
                                   None)
        return miss + 2.0 * blocked, blocked

    base_cost, blocked = cost(x)
    if base_cost < 1e-6:
        return x, blocked, []
    phis = [s * d for d in (0.0, 10.0, 20.0) if d <= max_phi_deg for s in (1, -1)]
    scales = [1.0, 0.8, 0.6, 0.45, 0.3] + ([1.2, 1.45, 1.75] if secondaries else [])

    def search(thetas: list[float], theta_scale: float, best: tuple[Spherical, float, float]
               ) -> tuple[Spherical, float, float]:
        for dt, dp, k in itertools.product(thetas, phis, scales):
            phi = x.phi + math.radians(dp)
            if abs(phi) > math.pi / 2:
                continue
            candidate = Spherical(x.rho * k, x.theta + math.radians(dt), phi)
            if frame.point[2] + candidate.rho * math.sin(phi) < bottom + _MIN_CAMERA_HEIGHT:
                continue
            c, _ = cost(candidate)
            # Lowering the camera costs more than raising it: higher views see over
            # things, and an arm reaches them more easily.
            change = ((dt / theta_scale) ** 2 + (dp / (30 if dp > 0 else 15)) ** 2
                      + math.log(k) ** 2)
            total = c + _CHANGE_WEIGHT * change
            if total < best[1] - 1e-9:
                best = (candidate, total, c)
        return best

    near = [0.0] + [s * d for d in range(5, int(max_theta_deg) + 1, 5) for s in (1, -1)]
    best, _, best_cost = search(near, 30.0, (x, base_cost, base_cost))
    if free_theta and secondaries and best_cost > _PLACEMENT_TOLERANCE:
        # An unworded direction is a weak wish next to a worded placement: look all the
        # way round, where half a turn weighs as much as 30 deg does near the worded view.
        # Only a clear fix is worth the turn.
        far = [s * d for d in range(int(max_theta_deg) + 10, 181, 10) for s in (1, -1)]
        turned, _, turned_cost = search(near + far, 180.0, (x, base_cost, base_cost))
        if turned_cost < best_cost - _PLACEMENT_TOLERANCE:
            best, best_cost = turned, turned_cost
    notes = []
    if blocked > 0:
        notes.append(f"another object hides {blocked:.0%} of the anchor from the worded view")
    if best is not x:
        notes.append(
            f"moved the view by theta {math.degrees(best.theta - x.theta):+.0f} deg, phi "
            f"{math.degrees(best.phi - x.phi):+.0f} deg, rho x{best.rho / x.rho:.2f} so that "
            + ("the placed objects land where asked" if secondaries else "the anchor is clear")
            + (f" (remaining miss {best_cost:.2f})" if best_cost > 1e-3 else ""))
    return best, blocked, notes


def _boxes_touch(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return bool(np.all(a[0] <= b[1] + 0.005) and np.all(b[0] <= a[1] + 0.005))


def _blocked_share(eye: np.ndarray, low: np.ndarray, high: np.ndarray,
                   blockers: list[tuple[np.ndarray, np.ndarray]],
                   free_space: FreeSpace | None) -> float:
    """How much is in the way from `eye` to the anchor's box [0, 1]: the share of sight
    lines to points of the box that cross another object's box, or, where the captured
    depth tells, the share of the central sight line (and the eye) inside or behind
    something (space no view saw counts a tenth)."""
    if any(np.all(eye >= b[0] - 0.05) and np.all(eye <= b[1] + 0.05) for b in blockers):
        return 1.0
    center = (low + high) / 2
    half = 0.35 * (high - low)
    targets = [center] + [center + half * np.array(s)
                          for s in itertools.product((-1, 1), repeat=3)]
    boxed = sum(any(_segment_hits_box(eye, t, *b) for b in blockers) for t in targets)
    share = boxed / len(targets)
    if free_space is not None:
        reach = _entry(eye, center, low - 0.03, high + 0.03)
        samples = eye + np.linspace(0.0, reach, 16)[:, None] * (center - eye)
        state = free_space.classify(samples)
        # Space no capture view saw (outside every frustum) is only a mild doubt.
        evidence = (np.count_nonzero(state == HIDDEN)
                    + 0.1 * np.count_nonzero(state > HIDDEN)) / len(state)
        share = max(share, 1.0 if state[0] == HIDDEN else float(evidence))
    return share


def _entry(a: np.ndarray, b: np.ndarray, low: np.ndarray, high: np.ndarray) -> float:
    """The fraction of the way from a to b (b inside the box) where the segment enters it."""
    d = b - a
    t_in = 0.0
    for k in range(3):
        if abs(d[k]) > 1e-12:
            ta, tb = (low[k] - a[k]) / d[k], (high[k] - a[k]) / d[k]
            t_in = max(t_in, min(ta, tb))
    return float(np.clip(t_in, 0.0, 1.0))


def _segment_hits_box(a: np.ndarray, b: np.ndarray, low: np.ndarray, high: np.ndarray
                      ) -> bool:
    """Slab test of the segment a->b against an axis-aligned box."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if a[k] < low[k] or a[k] > high[k]:
                return False
            continue
        ta, tb = (low[k] - a[k]) / d[k], (high[k] - a[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def _overflow(points: np.ndarray, T: np.ndarray, K: Intrinsics) -> float:
    """How far points [N, 3] project outside the frame (normalised units, summed)."""
    uv, z = project(points, T, K)
    if np.any(z <= 0):
        return 10.0
    norm = K.to_normalized(uv)
    return float(np.clip(-norm, 0, None).sum() + np.clip(norm - 1, 0, None).sum())


def _placement_miss(obj: DetectedObject, p: Placement, T: np.ndarray, K: Intrinsics) -> float:
    """0 when the object's centre is inside its region with a margin and its box is in
    frame; grows with the distance otherwise."""
    corners = np.array([np.add(obj.center_world, np.multiply(obj.extent, s) / 2)
                        for s in itertools.product((-1, 1), repeat=3)])
    uv, z = project(np.vstack([np.array(obj.center_world)[None], corners]), T, K)
    if np.any(z <= 0):
        return 10.0
    return p.miss(K.to_normalized(uv)[0]) + _overflow(corners, T, K)


def _reasoning(instruction: str, subject: _Subject, others: list[DetectedObject],
               slots: dict[str, Filled], placed: dict[str, Filled], g: Constraints,
               x: Spherical, frame: AnchorFrame, shot: str, place: str, blocked: float,
               view_notes: list[str], has_front: bool) -> Reasoning:
    anchor = subject.anchor
    if len(subject.members) > 1:
        who = f"the group {', '.join(o.id for o in subject.members)}"
    else:
        who = anchor.id
    alignment = (f"'{instruction}' asks for a {shot} of {who} ({subject.named})"
                 + (f"; not among the detections: {', '.join(subject.not_found)}"
                    if subject.not_found else ""))
    in_view = [o.id for o in others if o.in_reference_view]
    words = "; ".join(slots[k].why for k in ("shot", "phi_deg", "theta_deg", "place")
                      if k in slots) or "no composition words: the defaults"
    diagnosis = Diagnosis(
        anchor_choice=f"{anchor.id} ({anchor.label}) is the principal subject: "
                      f"{subject.named}",
        occlusions=(f"{blocked:.0%} of the sight lines from the worded view to the anchor "
                    "are blocked" if blocked > 0 else "nothing found in the way of the "
                    "worded view (sight lines to the anchor's box, the captured depth)"),
        distractions=("also in the first view: " + ", ".join(in_view)) if in_view
        else "nothing else in the first view",
        correction=words + "".join(f"; {oid} goes to the {f.value} ({f.why})"
                                   for oid, f in placed.items())
        + "".join(f"; {note}" for note in view_notes[1 if blocked > 0 else 0:]),
    )
    return Reasoning(
        intent_scene_alignment=alignment,
        diagnosis=diagnosis,
        constraints_2d=(f"anchor at ({g.u:.2f}, {g.v:.2f}) ({place}); s = rho0 / rho = "
                        f"{frame.rho0:.3f} / {x.rho:.3f} = {g.s:.3f} for a {shot} shot"),
        constraints_3d=(f"theta {g.theta_deg:.0f} deg from "
                        + ("the subject's front" if has_front else "the first view's side")
                        + f", phi {g.phi_deg:.0f} deg"),
    )
