"""The photographer's vocabulary of the offline planner, in one table.

Each `Term` maps phrases to values of the constraint slots the planner fills:

- `shot`: a shot size, a key of `SHOTS` (how much of the frame the subject fills);
- `phi_deg`: the camera's elevation around the subject (DESIGN.md §3; 90 looks down);
- `theta_deg`: the azimuth from the subject's front, counter-clockwise seen from above, or
  `"profile"` / `"three-quarter"` (the side nearer the first view is taken);
- `place`: a key of `PLACES` (where the subject goes in the frame).

A term with `soft=True` is a mood word: its values are defaults that explicit words in the
same instruction override. Directions follow the subject's own sides: "its left side" is
theta = +90 deg (a subject facing +x has its left towards +y), while "from the left", seen
by a viewer in front of it, is the subject's right (theta = -90 deg).

Phrases are matched on the lower-cased instruction with hyphens read as spaces, longest
first, so "extreme close up" wins over "close up".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Shot:
    fill: float  # share of the frame (its limiting side) the framed part spans
    figure_part: float  # for figures (people, dolls): share of the height framed, from the top
    whole: bool  # the whole subject must be in frame


SHOTS: dict[str, Shot] = {
    "extreme close-up": Shot(fill=1.1, figure_part=0.13, whole=False),  # a detail, cropped
    "close-up": Shot(fill=0.75, figure_part=0.3, whole=True),  # head and shoulders
    "medium close-up": Shot(fill=0.62, figure_part=0.42, whole=True),  # chest up
    "medium": Shot(fill=0.5, figure_part=0.55, whole=True),  # waist up
    "full": Shot(fill=0.62, figure_part=1.0, whole=True),  # all of it, with a margin
    "wide": Shot(fill=0.35, figure_part=1.0, whole=True),  # the subject in its setting
}


@dataclass(frozen=True)
class Place:
    uv: tuple[float, float] | None  # None: the looking-room third, chosen from the view
    region: tuple[float, float, float, float] | None  # u0, v0, u1, v1 the centre must be in


PLACES: dict[str, Place] = {
    "center": Place((0.5, 0.5), (0.45, 0.45, 0.55, 0.55)),
    "thirds": Place(None, None),
    "upper-left quadrant": Place((0.25, 0.25), (0.0, 0.0, 0.5, 0.5)),
    "upper-right quadrant": Place((0.75, 0.25), (0.5, 0.0, 1.0, 0.5)),
    "lower-left quadrant": Place((0.25, 0.75), (0.0, 0.5, 0.5, 1.0)),
    "lower-right quadrant": Place((0.75, 0.75), (0.5, 0.5, 1.0, 1.0)),
    "left third": Place((0.22, 0.5), (0.0, 0.0, 1 / 3, 1.0)),
    "right third": Place((0.78, 0.5), (2 / 3, 0.0, 1.0, 1.0)),
    "top third": Place((0.5, 0.22), (0.0, 0.0, 1.0, 1 / 3)),
    "bottom third": Place((0.5, 0.78), (0.0, 2 / 3, 1.0, 1.0)),
    "left": Place((0.3, 0.5), (0.0, 0.0, 0.5, 1.0)),
    "right": Place((0.7, 0.5), (0.5, 0.0, 1.0, 1.0)),
    "top": Place((0.5, 0.3), (0.0, 0.0, 1.0, 0.5)),
    "bottom": Place((0.5, 0.7), (0.0, 0.5, 1.0, 1.0)),
}


@dataclass(frozen=True)
class Term:
    phrases: tuple[str, ...]
    sets: dict[str, Any] = field(default_factory=dict)
    why: str = ""
    soft: bool = False


def _quadrant(vertical: str, horizontal: str) -> tuple[str, ...]:
    names = {"upper": ("upper", "top"), "lower": ("lower", "bottom")}[vertical]
    return tuple(f"{head}{v} {horizontal}{tail}" for head in ("", "at the ", "in the ")
                 for v in names for tail in (" quadrant", " corner", " quarter", ""))


def _room(side: str) -> tuple[str, ...]:
    """Empty frame on one side, in its usual words: "space to its left", "sky above"."""
    ways = [side] if " " not in side else [f"{prep} {whose} {side.split()[-1]}"
                                          for prep in ("on", "to", "at")
                                          for whose in ("the", "its", "his", "her", "their")]
    return tuple(f"{room} {way}" for room in ("space", "room", "sky", "air") for way in ways)


TERMS: tuple[Term, ...] = (
    # ---------------------------------------------------------------- shot sizes
    Term(("extreme close up", "extreme closeup", "macro", "detail shot", "details", "ecu"),
         {"shot": "extreme close-up"}, "a detail filling the frame"),
    Term(("close up", "closeup", "close shot", "tight shot", "headshot", "head shot",
          "up close", "close", "tight", "tightly", "tightly framed", "head and shoulders",
          "zoom in", "zoomed in", "fill the frame", "fills the frame", "filling the frame"),
         {"shot": "close-up"},
         "the subject fills most of the frame"),
    Term(("medium close up", "medium closeup", "chest up", "head and chest", "bust shot"),
         {"shot": "medium close-up"}, "between a close-up and a medium shot"),
    Term(("medium shot", "medium", "mid shot", "waist up", "half body", "knees up",
          "mid thigh", "cowboy shot", "american shot"),
         {"shot": "medium"}, "the subject with some room around it"),
    Term(("full shot", "full body", "full length", "whole body", "entire", "whole",
          "all of", "full view", "head to toe", "head to foot", "nothing cut off",
          "without cutting off", "top to bottom"), {"shot": "full"},
         "all of the subject in frame"),
    Term(("wide shot", "wide", "establishing shot", "long shot", "in its setting",
          "environment", "surroundings", "context", "zoom out", "zoomed out", "pull back",
          "step back", "extreme wide", "extreme long shot", "very wide", "from far away",
          "from a distance", "from afar", "tiny in", "small in the", "tiny against",
          "small against", "small figure", "tiny figure"),
         {"shot": "wide"},
         "the subject small in its surroundings"),
    # -------------------------------------------------------------------- angles
    Term(("eye level", "eye height", "straight on", "level", "same height", "own height",
          "its level", "his level", "her level", "their level"), {"phi_deg": 3.0},
         "the camera at the subject's height"),
    Term(("low angle", "from below", "low", "heroic", "looking up at", "look up at",
          "shoot up at", "upwards", "angle up", "angled up", "slightly below", "a bit below",
          "a little below", "just below"),
         {"phi_deg": -15.0}, "the camera below the subject, looking up"),
    Term(("worm's eye", "worms eye", "ground level", "from the ground", "from the floor",
          "straight up at", "pointing straight up", "steeply up"),
         {"phi_deg": -45.0}, "the camera low at the ground, looking steeply up"),
    Term(("high angle", "high", "higher", "slightly above", "a bit above", "a little above",
          "just above", "looking down at", "look down on", "looking down on", "down on",
          "down at", "angled down", "shoot down"),
         {"phi_deg": 45.0},
         "the camera above, looking down"),
    Term(("top down", "overhead", "from above", "straight above", "directly above",
          "directly overhead", "right above", "bird's eye", "birds eye", "flat lay",
          "straight down", "from the top"), {"phi_deg": 90.0}, "looking straight down"),
    Term(("contents", "inside", "is full", "what is in", "what's in"),
         {"phi_deg": 70.0}, "seeing into a container needs a steep view"),
    # ---------------------------------------------------------------- directions
    Term(("from the front", "front view", "front", "facing the camera", "head on",
          "face on", "frontal"), {"theta_deg": 0.0}, "in front of the subject"),
    Term(("from behind", "behind", "from the back", "back view", "rear view", "back",
          "rear"), {"theta_deg": 180.0}, "behind the subject"),
    Term(("its left side", "its left", "her left", "his left", "their left",
          "left side", "left hand side"), {"theta_deg": 90.0},
         "the subject's own left side"),
    Term(("its right side", "its right", "her right", "his right", "their right",
          "right side", "right hand side"), {"theta_deg": -90.0},
         "the subject's own right side"),
    Term(("from the left", "from the left hand side", "camera left", "to my left",
          "on my left", "to your left"), {"theta_deg": -90.0},
         "the viewer's left, seen from the front: the subject's right side"),
    Term(("from the right", "from the right hand side", "camera right", "to my right",
          "on my right", "to your right"), {"theta_deg": 90.0},
         "the viewer's right, seen from the front: the subject's left side"),
    Term(("profile", "side view", "from the side", "side on", "sideways"),
         {"theta_deg": "profile"}, "side on to the subject"),
    Term(("three quarter", "three quarters", "3/4", "angled view", "at an angle"),
         {"theta_deg": "three-quarter"}, "between the front and the side"),
    # ----------------------------------------------------------------- placement
    Term(("centered", "centred", "center", "centre", "in the middle", "middle"),
         {"place": "center"}, "in the middle of the frame"),
    Term(("rule of thirds", "thirds", "off center", "off centre", "looking room",
          "lead room"), {"place": "thirds"},
         "on a third line, with room on the side it looks towards"),
    Term(_quadrant("upper", "left"), {"place": "upper-left quadrant"}, "upper-left"),
    Term(_quadrant("upper", "right"), {"place": "upper-right quadrant"}, "upper-right"),
    Term(_quadrant("lower", "left"), {"place": "lower-left quadrant"}, "lower-left"),
    Term(_quadrant("lower", "right"), {"place": "lower-right quadrant"}, "lower-right"),
    Term(("left third",), {"place": "left third"}, "in the left third"),
    Term(("right third",), {"place": "right third"}, "in the right third"),
    Term(("top third", "upper third"), {"place": "top third"}, "in the top third"),
    Term(("bottom third", "lower third"), {"place": "bottom third"}, "in the bottom third"),
    Term(("on the left", "to the left", "left of the frame", "left side of the frame",
          "left half", "left hand side of the frame", "left hand side of the picture"),
         {"place": "left"}, "in the left half"),
    Term(("on the right", "to the right", "right of the frame", "right side of the frame",
          "right half", "right hand side of the frame", "right hand side of the picture"),
         {"place": "right"}, "in the right half"),
    Term(("at the top", "top of the frame", "top half", "upper half"), {"place": "top"},
         "in the top half"),
    Term(("at the bottom", "bottom of the frame", "bottom half", "lower half"),
         {"place": "bottom"}, "in the bottom half"),
    # Room left in the frame is on the other side of the subject.
    Term(_room("on the right"), {"place": "left"},
         "room on the right: the subject in the left half"),
    Term(_room("on the left"), {"place": "right"},
         "room on the left: the subject in the right half"),
    Term(_room("above"), {"place": "bottom"}, "room above: the subject in the bottom half"),
    Term(_room("below"), {"place": "top"}, "room below: the subject in the top half"),
    # ------------------------------------------- moods (documented default choices)
    Term(("dramatic", "drama", "epic", "powerful", "imposing", "monumental"),
         {"phi_deg": -12.0, "shot": "medium", "place": "thirds"},
         "drama: a low angle, tight, off-centre", soft=True),
    Term(("tension", "tense", "confrontation", "confronting", "face off", "facing off",
          "standoff", "conflict", "rivalry", "duel"),
         {"theta_deg": "profile", "phi_deg": 3.0, "shot": "medium", "place": "center"},
         "tension: side on at eye level, so the two face each other across the frame",
         soft=True),
    Term(("intimate", "personal", "tender", "cozy", "cosy"),
         {"shot": "close-up", "phi_deg": 3.0}, "intimacy: close and at eye level", soft=True),
    Term(("calm", "peaceful", "serene", "quiet", "tranquil", "relaxed", "minimal"),
         {"shot": "wide", "phi_deg": 10.0, "place": "center"},
         "calm: centred, level, with space around", soft=True),
    Term(("beautiful", "pretty", "lovely", "aesthetic", "artistic", "stunning",
          "gorgeous", "elegant"),
         {"theta_deg": "three-quarter", "phi_deg": 10.0, "place": "thirds"},
         "beauty: a three-quarter view slightly above, on a third line", soft=True),
    Term(("thoughtful", "pensive", "contemplative", "reflective", "introspective"),
         {"theta_deg": "three-quarter", "phi_deg": 3.0, "shot": "close-up",
          "place": "thirds"},
         "thoughtfulness: a three-quarter close-up with room to look into", soft=True),
    Term(("intently", "focused", "concentrating", "absorbed", "engrossed", "reading"),
         {"theta_deg": "three-quarter", "phi_deg": 10.0, "shot": "medium"},
         "absorption: a three-quarter view that shows the face and what it looks at",
         soft=True),
    Term(("joyful", "happy", "playful", "cheerful", "fun"),
         {"phi_deg": 3.0, "shot": "medium", "theta_deg": 0.0},
         "joy: at eye level, facing the camera", soft=True),
    Term(("mysterious", "lonely", "isolated", "solitary"),
         {"shot": "wide", "theta_deg": "three-quarter", "place": "thirds"},
         "isolation: small in a wide frame, off-centre", soft=True),
    Term(("inspection", "inspect", "check", "document", "documentation", "record"),
         {"place": "center"}, "inspection: centred and whole", soft=True),
)

# Words that carry no constraint of their own (articles, verbs of asking, the photo nouns).
FILLER: frozenset[str] = frozenset("""
a an the this that these those it its it's his her hers their them they he she him me my
our your you i we us of in on at to from for with by about over under near beside next
and or but so as than then while without into onto up down out off also too very really
just only please could would can will should may might must let lets let's kindly
take taking took get give giving make making capture capturing shoot shooting snap frame
framing photograph photographing photographed picture pictures photo photos shot shots
image images view views portrait composition compose show showing see seen look looking
put place placing position keep keeping move moving have has having want need like
be is are was being one two both each other another all some any anything nothing
so that whether if which what where how why there here now again
angle angles camera lens side sides way quadrant corner part
carefully clearly nicely properly well sharply quickly slowly gently
full expression visual visually robotic toy little small big large
bit lot lots plenty touch left right top bottom upper
something everything someone somebody everyone everybody whatever whichever
nice good great decent quick proper elevation azimuth degree degrees distance height
above below beneath across through toward towards around along between against upon
walk go come stand sit lie kneel crouch climb drop raise lift tilt pan turn swing
rotate circle orbit point pointing aim aiming hold zoom pull push
""".split())

# Filler words that may begin a noun phrase in the user's own words but not end one: "the
# little boat", "the corner shop", "the full moon"; "in the corner" names nothing.
COMPOUND_MODIFIERS: frozenset[str] = frozenset(
    "toy little small big large full robotic corner side camera half left right top bottom "
    "upper".split())

# A one-word phrase before a noun is usually that noun's adjective ("the low table"), but
# these say how much of it the photo shows ("the whole tractor"): they fill their slot.
QUANTIFIERS: frozenset[str] = frozenset({"whole", "entire"})

# What ends a noun phrase in the user's own words: the grammar's words and the one-word
# phrases ("the old lighthouse from above" names "old lighthouse"). A phrase of several
# words is masked before noun phrases are read, so "the top drawer" is a thing and "the
# top third" a place.
NOUN_PHRASE_STOPS: frozenset[str] = FILLER | frozenset(
    phrase for term in TERMS for phrase in term.phrases if " " not in phrase)

# Words that refer to a person without naming one.
PERSON_PRONOUNS: frozenset[str] = frozenset({"her", "him", "she", "he", "his", "hers"})
