"""Who the photo is of (photoagent/reasoning/offline.py): the anchor the instruction
names among the detections (the head of "X's Y" is Y; a plural frames a group; the
user's own words that no detection matches take detect's likely subject), the group's
box and facing, the objects its relations name and the objects placements belong to."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from photoagent.artifacts import DetectedObject
from photoagent.errors import InputError
from photoagent.reasoning.lexicon import PERSON_PRONOUNS
from photoagent.reasoning.reading import Filled, Reading, Relation
from photoagent.vocabulary import canonical, is_plural, same_object


@dataclass
class Subject:
    anchor: DetectedObject
    members: list[DetectedObject]  # the anchor alone, or a group
    named: str  # how the instruction named it
    not_found: list[str] = field(default_factory=list)
    # the user's own words named no detection: detect's likely subject stands in for them
    stands_in: bool = False


def resolve_subject(parsed: Reading, objects: list[DetectedObject]) -> Subject:
    order = parsed.principal()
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
        return Subject(members[0], members, mention.words, [m.noun for m in not_found])
    if own and not not_found:  # no detector could name it: detect's likely subject
        return Subject(objects[0], objects[:1], f"{own[0].words} (in the user's own "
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
            return Subject(people[0], people[:1], "a pronoun for a person")
    return Subject(objects[0], objects[:1], "no object named: detect's likely subject")


def box_of(members: list[DetectedObject]) -> tuple[np.ndarray, np.ndarray]:
    """Union of the members' world boxes: (low [3], high [3])."""
    lows = [np.subtract(o.center_world, np.divide(o.extent, 2)) for o in members]
    highs = [np.add(o.center_world, np.divide(o.extent, 2)) for o in members]
    return np.min(lows, axis=0), np.max(highs, axis=0)


def group_facing(members: list[DetectedObject]) -> float | None:
    """A subject's facing (rad): a group's mean direction, or for a pair facing each other
    the first one's (so their profile view, theta = +-90 deg, shows both faces)."""
    yaws = [math.radians(o.facing_yaw_deg) for o in members if o.facing_yaw_deg is not None]
    if len(yaws) != len(members) or not yaws:
        return None
    mean = np.array([sum(math.cos(y) for y in yaws), sum(math.sin(y) for y in yaws)])
    if np.linalg.norm(mean) < 0.5 * len(yaws):
        return yaws[0]
    return math.atan2(mean[1], mean[0])


def related_objects(parsed: Reading, anchor: DetectedObject, objects: list[DetectedObject],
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


def owner_object(parsed: Reading, filled: Filled, objects: list[DetectedObject]
                 ) -> DetectedObject | None:
    """The detection a placement belongs to (Reading.owner), if it is detected."""
    owner = parsed.owner(filled)
    if owner is None:
        return None
    return next((o for o in objects if same_object(o.label, owner.noun)), None)
