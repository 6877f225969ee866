"""What reading an instruction gives (parsing.py): the objects named (`Hit`), the
relations between them, and the slots each filled with the words that filled them
(`Filled`, `Reading`); and the clauses the text is cut into."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from photoagent.reasoning.lexicon import Term
from photoagent.reasoning.paraphrase import Paraphrase

CLAUSE_BREAK = re.compile(r",|;|:|\band\b|\bthen\b|\bwhile\b|(?<!anything )\bbut\b")

# The photo's own nouns.
PHOTO_NOUNS = (r"(?:picture|photo|photograph|shot|image|portrait|view|composition|snap|"
                r"snapshot|pic)s?")

# Words that ask for a photo of what they name ("a shot of", "photograph", "capture").
_ASKS_FOR_A_PHOTO = re.compile(rf"\b(?:{PHOTO_NOUNS}|(?:capture|shoot|film|frame)s?)\b")

# Where the camera or the photographer goes: "camera on the floor", "get up on a chair".
_CAMERA_ON = re.compile(r"\b(?:camera|tripod|phone|yourself|get up|get down|stand|standing|"
                        r"kneel|kneeling|crouch|crouching|lie|lying|climb|climbing)\s+"
                        r"(?:flat\s+|down\s+|low\s+)?"
                        r"(?:on|onto|on top of|from|under|beneath|up on|down on)\s+"
                        r"(?:the|a|an|my|your)\s+$")


@dataclass
class Hit:
    start: int
    end: int
    clause: int
    term: Term | None = None  # a lexicon phrase
    noun: str = ""  # an object mention
    words: str = ""
    own_words: bool = False  # a noun phrase outside the vocabulary ("the old lighthouse")
    negated: bool = False


@dataclass(frozen=True)
class Relation:
    """Where two named objects stand to each other, as worded: `kind` one of
    in_front_of, behind, side_by_side, over_shoulder (the subject seen over the other's
    shoulder), in_background (the other behind the subject)."""

    kind: str
    subject: Hit  # X: what the photo is of
    other: Hit  # Y
    words: str


@dataclass(frozen=True)
class Filled:
    """One slot's value and the words that gave it."""

    value: Any
    words: str
    why: str
    soft: bool = False  # a mood word's default, which explicit words override
    clause: int = 0
    at: int = 0  # character offset in the normalised text


@dataclass
class Reading:
    text: str  # the normalised instruction
    mentions: list[Hit]  # the objects named, in order
    terms: list[Hit]  # the lexicon phrases found (negated ones included, marked)
    slots: dict[str, Filled] = field(default_factory=dict)  # shot, phi_deg, theta_deg, place
    # hard placement phrases with their clauses: the planner binds each to its object
    placements: list[Filled] = field(default_factory=list)
    excluded: dict[str, list[Filled]] = field(default_factory=dict)  # ruled out by a negation
    relations: list[Relation] = field(default_factory=list)
    distance_m: Filled | None = None
    fill: Filled | None = None
    conflicts: list[str] = field(default_factory=list)
    unplaced_numbers: list[str] = field(default_factory=list)
    unknown: list[str] = field(default_factory=list)
    paraphrases: list[Paraphrase] = field(default_factory=list)  # words read by meaning

    def usable(self) -> bool:
        """Whether the instruction asks for something understood: a slot, a place, an
        exclusion, a number or a relation; or an object, named in a request for a photo
        or with every word read ("the lamp"). An object beside words not understood and
        no word asking for a photo ("make the sofa pop", "wow me with the lamp") is not:
        what is asked of it is unknown, and a default photo would hide that."""
        if (self.slots or self.placements or self.excluded or self.distance_m or self.fill
                or self.relations):
            return True
        return bool(self.mentions) and (not self.unknown or _ASKS_FOR_A_PHOTO.search(
            self.text) is not None)

    def principal(self) -> list[Hit]:
        """The mentions in the order they bid to be the subject: as written, but one seen
        over another's shoulder before that other ("over the man's shoulder, the
        laptop"; "the window in the background, the vase in the foreground"), and where the
        camera goes last ("put the camera on the floor")."""
        behind = {id(r.other): r.subject for r in self.relations
                  if r.kind in ("over_shoulder", "in_background")}
        out: list[Hit] = []
        for m in sorted(self.mentions, key=lambda h: _CAMERA_ON.search(
                self.text[:h.start]) is not None):
            seen = behind.get(id(m))
            if seen is not None and seen not in out:
                out.append(seen)
            if m not in out:
                out.append(m)
        return out

    def owner(self, filled: Filled) -> Hit | None:
        """The object a placement belongs to: the first named in its clause, else the
        last named before it ("put the dog in the corner and also in the top third")."""
        mine = [m for m in self.mentions if m.clause == filled.clause]
        before = [m for m in self.mentions if m.start < filled.at]
        return mine[0] if mine else before[-1] if before else None

    def offer(self, slot: str, filled: Filled) -> None:
        """Fill `slot` unless an explicit value holds it (a mood word never overrides);
        a second explicit value that differs is a conflict."""
        held = self.slots.get(slot)
        if held is not None and not held.soft:
            if not filled.soft and held.value != filled.value:
                self.conflicts.append(f"{slot}: '{held.words}' ({held.value}) against "
                                      f"'{filled.words}' ({filled.value}); the first kept")
            return
        if held is not None and filled.soft:
            return
        self.slots[slot] = filled


def clause_text(text: str, at: int, clause: Any) -> str:
    """The clause of `text` holding the offset `at`."""
    c = clause(at)
    starts = [0] + [m.end() for m in CLAUSE_BREAK.finditer(text)]
    ends = [m.start() for m in CLAUSE_BREAK.finditer(text)] + [len(text)]
    return text[starts[c]:ends[c]]
