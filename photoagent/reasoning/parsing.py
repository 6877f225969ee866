"""Reading an instruction into slots, without the scene (issue 21).

The text is ASCII-folded and lower-cased, then cut into clauses at commas, semicolons and
the conjunctions ("centre the cup and put the can in the upper-right quadrant"). In it:

- numbers, shares of the frame and lexicon phrases of several words come first: a noun
  inside them is theirs ("bird's eye", "half a metre");
- object mentions (vocabulary.py), two table nouns side by side as one ("toy car"), and
  noun phrases in the user's own words ("the old lighthouse"); a phrase right before a
  photo noun describes the photo ("a moody picture");
- lexicon phrases (lexicon.py), each filling slots; where they overlap, those covering the
  most words of meaning ("on the left third" is the left third). A one-word phrase that
  is an adjective of a noun belongs to the noun ("the low table", "the back door"), not
  to the photo; "close to" says where something is, not the shot size;
- negations ("not", "no", "don't", "avoid", "without", "rather than", ...): every phrase
  after one in its clause is excluded instead of filling its slot ("not from above");
- numbers with units: degrees of elevation or azimuth (by the words beside them), a
  distance (m, cm, mm, feet, inches) and a share of the frame (%, "half the frame"). A
  number no rule places is reported, never dropped;
- relations between two named objects, read before the phrases so that their words set
  no viewpoint: "X in front of Y", "X behind Y", "X next to / beside Y", "X and Y side by
  side", "X over Y's shoulder" (or "over Y's shoulder, X"), "X with Y in the background",
  "X with Y behind it";
- conflicts: two explicit phrases asking different values of one slot. The first one
  wins and the conflict is reported;
- unknown words: neither nouns, phrases, numbers nor filler.

Each slot records the words that filled it. The planner (offline.py) binds placements to
the objects they belong to (Reading.owner) and turns the slots into geometry.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field
from typing import Any

from lemminflect import getAllLemmas

from photoagent.reasoning.lexicon import (
    COMPOUND_MODIFIERS,
    FILLER,
    NOUN_PHRASE_STOPS,
    QUANTIFIERS,
    TERMS,
    Term,
)
from photoagent.reasoning.paraphrase import Paraphrase, Paraphraser
from photoagent.vocabulary import free_noun_phrase, free_noun_phrases, object_mentions

CLAUSE_BREAK = re.compile(r",|;|:|\band\b|\bthen\b|\bwhile\b|(?<!anything )\bbut\b")
# "don't forget to", "don't hesitate to", "I don't mind": no negation of what follows
NEGATION = re.compile(r"\b(?:not|no|never|don't|dont|didn't|doesn't|won't|shouldn't|"
                      r"without|avoid|avoiding|skip|out of|rather than|instead of|"
                      r"anything but|except)\b(?!\s+(?:forget|hesitate|mind|worry|matter)\b)")
# A phrase of one word before a noun is the noun's modifier, and these say where a thing
# is, not how near the camera goes.
_LOCATIVE = re.compile(r"\s+(?:to|by)\b")
_DETERMINED = re.compile(r"(?:^|\s)(?:the|a|an|this|that|my|your|our|his|her|their|"
                         r"[a-z]+'s)\s+$")
_NUMBER = re.compile(
    r"(?<![\w.])(\d+(?:\.\d+)?|half an?|a half|half|one|two|three|four|five|six|seven|eight|nine|"
    r"ten|fifteen|twenty|thirty|forty five|forty|fifty|sixty|seventy|eighty|ninety)"
    r"\s*(degrees?|deg\b|\u00b0|metres?|meters?|m\b|centimet(?:re|er)s?|cm\b|"
    r"millimet(?:re|er)s?|mm\b|feet|foot|ft\b|inch(?:es)?|percent|per cent|%)"
    # the side or height a number of degrees is counted toward, read with it
    r"(\s+(?:to\s+(?:the|its|his|her|their|[a-z]+'s)\s+|on\s+the\s+)?"
    r"(?:left|right)\b"
    r"|\s+(?:above|below|up|down|higher|lower)\b)?")
_WORD_NUMBERS = {"half a": 0.5, "half an": 0.5, "a half": 0.5, "half": 0.5, "one": 1,
                 "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7,
                 "eight": 8, "nine": 9, "ten": 10, "fifteen": 15, "twenty": 20,
                 "thirty": 30, "forty five": 45, "forty": 40, "fifty": 50, "sixty": 60,
                 "seventy": 70, "eighty": 80, "ninety": 90}
_METRES = {"m": 1.0, "metre": 1.0, "meter": 1.0, "cm": 0.01, "centimetre": 0.01,
           "centimeter": 0.01, "mm": 0.001, "millimetre": 0.001, "millimeter": 0.001,
           "feet": 0.3048, "foot": 0.3048, "ft": 0.3048, "inch": 0.0254, "inches": 0.0254}
_UP = re.compile(r"\b(?:above|up|high|higher|elevation|elevated|overhead|down on|"
                 r"looking down|tilted down|raised)\b")
_DOWN = re.compile(r"\b(?:below|under|underneath|low|lower|beneath|looking up)\b")
_AROUND = re.compile(r"\b(?:left|right|around|round|side|turn|turned|rotate|rotated|"
                     r"azimuth|off)\b")
_SUBJECTS_OWN = re.compile(r"\b(?:its|his|her|their|[a-z]+'s)\s+(?:own\s+)?(?:left|right)\b")
# A share of the frame in words: "half the frame", "a quarter of the picture".
_FRACTION = re.compile(r"(?<!left )(?<!right )(?<!top )(?<!bottom )(?<!upper )(?<!lower )"
                       r"\b(a quarter|one quarter|three quarters|a third|one third|two thirds|"
                       r"half)\s+(?:of\s+)?(?:the|my|your)\s+(?:frame|picture|image|photo|shot)")
_FRACTIONS = {"a quarter": 0.25, "one quarter": 0.25, "three quarters": 0.75,
              "a third": 1 / 3, "one third": 1 / 3, "two thirds": 2 / 3, "half": 0.5}
# The photo's own nouns.
_PHOTO_NOUNS = (r"(?:picture|photo|photograph|shot|image|portrait|view|composition|snap|"
                r"snapshot|pic)s?")
# A phrase right before a photo noun describes the photo ("a moody picture").
_PHOTO_NOUN = re.compile(rf"\s+{_PHOTO_NOUNS}\b")
_FRAME = re.compile(r"\b(?:frame|picture|image|photo|shot|fill|filling|fills|take|takes|"
                    r"taking|cover|covering|covers)\b")


# Words that ask for a photo of what they name ("a shot of", "photograph", "capture").
_ASKS_FOR_A_PHOTO = re.compile(rf"\b(?:{_PHOTO_NOUNS}|(?:capture|shoot|film|frame)s?)\b")
# A verb after its object: "make the sofa pop", "let the dog run".
_CAUSATIVE = re.compile(r"\b(?:make|makes|making|let|lets|have|help|watch|see)\s+"
                        r"(?:the|a|an|my|your|this|that|his|her|their)\s+$")
# Where the camera or the photographer goes: "camera on the floor", "get up on a chair".
_CAMERA_ON = re.compile(r"\b(?:camera|tripod|phone|yourself|get up|get down|stand|standing|"
                        r"kneel|kneeling|crouch|crouching|lie|lying|climb|climbing)\s+"
                        r"(?:flat\s+|down\s+|low\s+)?"
                        r"(?:on|onto|on top of|from|under|beneath|up on|down on)\s+"
                        r"(?:the|a|an|my|your)\s+$")
# Relation words after a noun, masked so that no noun phrase swallows them: "the bear and
# the rabbit shoulder to shoulder", "the baker's shoulder", "the barn far off", "the vase
# in the foreground".
_SIDE_BY_SIDE = re.compile(r"\b(?:side by side|next to each other|shoulder to shoulder)\b")
_RELATION_WORDS = re.compile(r"(?:'s|s')\s+shoulders?\b|\b(?:far off|far away|way off)\b"
                             r"|\bin the (?:fore|back) ?ground\b")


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


# Relation words between two mentions (X ... Y); "over Y's shoulder" and "with Y in the
# background" end after Y. Between X and them may stand a verb of position ("the cat
# hiding behind", "the jar standing behind", "should be behind").
_POSING = r"(?:(?:is|are|should be|sits|stands|[a-z]+ing|[a-z]+ed) )?(?:just |right )?"
_BETWEEN = {"in_front_of": rf"{_POSING}in front of",
            "behind": rf"{_POSING}behind",
            "side_by_side": rf"{_POSING}(?:next to|beside|alongside)",
            "over_shoulder": r"over",
            "in_background": r"with"}
_AFTER_Y = {"over_shoulder": r"'s shoulders?|s' shoulders?",
            "in_background": r"(?:far off |far away |way )?(?:in|at) the "
                             r"(?:back ?ground|distance|back)(?:\s+behind)?"}
# "X and Y side by side"; "X with Y (placed) behind it": Y behind X
_BOTH_BEFORE = re.compile(r"\s*(?:[a-z]+ing\s+)?(?:side by side|next to each other|"
                          r"shoulder to shoulder|together)\b")
_WITH_IT = re.compile(rf"\s*{_POSING}(behind|in front of)\s+(?:it|them|him|her)\b")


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


def fold_to_ascii(text: str) -> str:
    """Unicode dashes and quotes as their ASCII forms and accents dropped (NFKD), so
    'close\u2011up' and 'caf\u00e9' read as 'close-up' and 'cafe'; the degree sign is
    kept; what has no ASCII form (emoji, other scripts) is kept, to be reported."""
    import unicodedata

    out = []
    for ch in unicodedata.normalize("NFKD", text):
        category = unicodedata.category(ch)
        if category == "Mn":  # a combining accent
            continue
        out.append("-" if category == "Pd" else "'" if category in ("Pi", "Pf") else
                   " " if category.startswith("Z") else ch)
    return "".join(out)


def normalised(instruction: str) -> str:
    """The instruction as the parser reads it: ASCII-folded, lower case, hyphens as spaces,
    and a "left-hand" part of the frame as the left one ("the left-hand third")."""
    text = fold_to_ascii(instruction).lower().replace("-", " ")
    return re.sub(r"\b(left|right) hand (?=(?:third|half|corner|quadrant|edge)s?\b)", r"\1 ",
                  text)


def subject_in_own_words(instruction: str) -> tuple[int, str] | None:
    """(offset in `normalised(instruction)`, words) of the subject the user names in
    their own words, when no noun of the vocabulary names one: "take a full shot of the
    castle" -> "castle"; None when a known noun is named, or no phrase names anything."""
    text = _masked(normalised(instruction))
    if object_mentions(text):
        return None
    return free_noun_phrase(text, NOUN_PHRASE_STOPS)


def read(instruction: str, paraphraser: Paraphraser | None = None) -> Reading:
    """The slots of an instruction, with the words that filled them (module docstring);
    with a `paraphraser`, the words not understood that paraphrase a lexicon phrase fill
    its slots too (paraphrase.py)."""
    text = normalised(instruction)
    breaks = [m.start() for m in CLAUSE_BREAK.finditer(text)]

    def clause(at: int) -> int:
        return sum(1 for b in breaks if b < at)

    masked = _masked(text)
    mentions = _noun_phrases(text, masked, clause)
    taken = [False] * len(text)
    for h in mentions:
        taken[h.start:h.end] = [True] * (h.end - h.start)
    reading = Reading(text, mentions, [])
    # What relations, numbers and phrases claim; a phrase may be a noun too ("contents").
    claimed = [False] * len(text)
    reading.relations = _relations(text, mentions, claimed)
    _numbers(reading, claimed, clause)  # first: "45 degrees to the left" is no placement
    _fractions(reading, claimed, clause)
    reading.terms = _terms(text, masked, claimed, mentions, clause)
    negators = [(m.start(), clause(m.start())) for m in NEGATION.finditer(text)]
    for t in reading.terms:
        t.negated = any(at < t.start and c == t.clause for at, c in negators)
        _fill(reading, t)
    for m in NEGATION.finditer(text):
        claimed[m.start():m.end()] = [True] * (m.end() - m.start())
    for h in reading.mentions:
        claimed[h.start:h.end] = [True] * (h.end - h.start)
    unread = [m for m in re.finditer(r"[a-z0-9/]+(?:'[a-z]+)?|[^\x00-\x7f\u00b0]+", text)
              if not (taken[m.start()] or claimed[m.start()]) and not m.group(0).isdigit()]
    if paraphraser is not None:
        unread = _paraphrased(reading, unread, paraphraser, negators, clause)
    reading.unknown = list(dict.fromkeys(
        word for word in (re.sub(r"'s$", "", m.group(0)) for m in unread) if word not in FILLER))
    return reading


def _paraphrased(reading: Reading, unread: list[re.Match[str]], paraphraser: Paraphraser,
                 negators: list[tuple[int, int]], clause: Any) -> list[re.Match[str]]:
    """Runs of unread words (filler among them) holding a word not understood, that
    paraphrase a lexicon phrase ("from aloft"): filled like the phrase and recorded in
    `reading.paraphrases`. A run that matches nothing is tried word by word. Returns the
    words still unread."""
    text = reading.text
    runs: list[list[re.Match[str]]] = []
    for m in unread:
        if runs and not text[runs[-1][-1].end():m.start()].strip():
            runs[-1].append(m)
        else:
            runs.append([m])
    runs = [run for run in runs if any(m.group(0) not in FILLER for m in run)]
    tries = runs + [[m] for run in runs if len(run) > 1 for m in run
                    if m.group(0) not in FILLER]
    found = paraphraser.match([text[run[0].start():run[-1].end()] for run in tries])
    matched: set[int] = set()
    for run, paraphrase in zip(tries, found, strict=True):
        if paraphrase is None or any(m.start() in matched for m in run):
            continue
        start, end = run[0].start(), run[-1].end()
        hit = Hit(start, end, clause(start), term=paraphrase.term,
                  negated=any(at < start and c == clause(start) for at, c in negators))
        reading.terms.append(hit)
        reading.paraphrases.append(paraphrase)
        _fill(reading, hit)
        matched.update(m.start() for m in run)
    return [m for m in unread if m.start() not in matched]


def _relations(text: str, mentions: list[Hit], taken: list[bool]) -> list[Relation]:
    """The relations between consecutive mentions (module docstring); marks their words
    in `taken`."""
    out = []
    for x, y in zip(mentions, mentions[1:], strict=False):
        gap = text[x.end:y.start]
        found = None
        ahead = re.search(r"\bover\s+(?:the |a |an |his |her |their |my )?$", text[:x.start])
        shoulder = re.match(r"(?:'s|s')\s+shoulders?\b", text[x.end:])
        if ahead and shoulder and re.fullmatch(r"[\s,]+(?:[a-z]+\s+)*?(?:the |a |an )?",
                                               text[x.end + shoulder.end():y.start]):
            # "over the man's shoulder, the laptop": the laptop seen over the man's
            start, end = ahead.start(), x.end + shoulder.end()
            taken[start:end] = [True] * (end - start)
            out.append(Relation("over_shoulder", y, x, text[start:y.end].strip()))
            continue
        grounds = [re.match(r"\s+(?:is |are |should be )?in the (fore|back) ?ground\b",
                            text[h.end:]) for h in (x, y)]
        if grounds[0] and grounds[1] and grounds[0].group(1) != grounds[1].group(1):
            # "the vase in the foreground and the window in the background", either order
            for h, g in zip((x, y), grounds, strict=True):
                taken[h.end:h.end + g.end()] = [True] * g.end()
            near, far = (x, y) if grounds[0].group(1) == "fore" else (y, x)
            out.append(Relation("in_background", near, far,
                                text[x.start:y.end + grounds[1].end()]))
            continue
        joined = re.fullmatch(r"\s+(?:and|&)\s+(?:the |a |an |my |its )?", gap)
        if joined and _BOTH_BEFORE.match(text[y.end:]):
            m = _BOTH_BEFORE.match(text[y.end:])
            assert m is not None
            found = ("side_by_side", x.end, y.end + m.end())
        if not found and re.fullmatch(r"\s+with\s+(?:the |a |an |its |his |her |my )?", gap):
            it = _WITH_IT.match(text[y.end:])
            if it:  # Y is the one behind or in front: the relation is Y's to X
                kind = "behind" if it.group(1) == "behind" else "in_front_of"
                taken[x.end:y.end + it.end()] = [True] * (y.end + it.end() - x.end)
                out.append(Relation(kind, y, x, text[x.start:y.end + it.end()].strip()))
                continue
        for kind, pattern in _BETWEEN.items():
            if found:
                break
            m = re.fullmatch(rf",?\s+{pattern}\s+(?:the |a |an |its |his |her |their |my )?",
                             gap)
            if m is None:
                continue
            if kind in _AFTER_Y:
                after = re.match(rf"\s*(?:{_AFTER_Y[kind]})", text[y.end:])
                if after is None:
                    continue
                found = (kind, x.end, y.end + after.end())
            else:
                found = (kind, x.end, y.start)
        if found:
            kind, start, end = found
            taken[start:end] = [True] * (end - start)
            out.append(Relation(kind, x, y, text[x.start:end].strip()))
    return out


def _terms(text: str, masked: str, taken: list[bool], mentions: list[Hit], clause: Any
           ) -> list[Hit]:
    """The lexicon phrases of `text` outside the object mentions, longest first (a plural
    's' allowed), leaving out one-word phrases that modify a noun and locatives; marks
    what they cover in `taken`."""
    starts = {h.start for h in mentions}
    found = [(start, end, term, " " not in text[start:end] and (
        _noun_follows(text[end:], starts, end) or _LOCATIVE.match(text[end:]) is not None
        or _names_a_thing(masked, start, masked[end:])))
        for start, end, term, _ in _matches(text, taken)]
    hits = []
    for start, end, term, modifier in _most_words(found, text):
        taken[start:end] = [True] * (end - start)
        if modifier and (text[start:end] in QUANTIFIERS or _PHOTO_NOUN.match(
                text[start + len(_phrase_from(text, start)):])):
            modifier = False  # "the whole tractor"; "a lonely feeling shot": the photo's
        if not modifier:  # "the low table", "close to the window": not the photo's
            hits.append(Hit(start, end, clause(start), term=term))
        elif _names_a_thing(masked, start, masked[end:]):  # the phrase "low coffee table"
            words = _phrase_from(text, start)
            end_words = start + len(words)
            if not any(h.start < end_words and start < h.end for h in mentions):
                taken[start:end_words] = [True] * len(words)
                mentions.append(Hit(start, end_words, clause(start), noun=words,
                                    words=words, own_words=True))
    mentions.sort(key=lambda h: h.start)
    return sorted(hits, key=lambda h: h.start)


def _masked(text: str) -> str:
    """`text` with its numbers, shares of the frame and phrases of several words hashed
    out (same length): they win over a noun inside them ("bird's eye", "head shot", "a
    metre") and end noun phrases ("the left third")."""
    spans = [(m.start(), m.end()) for m in _NUMBER.finditer(text)]
    spans += [(m.start(), m.end()) for m in _FRACTION.finditer(text)]
    spans += [(m.start(), m.end()) for m in _SIDE_BY_SIDE.finditer(text)]
    spans += [(m.start(), m.end()) for m in _RELATION_WORDS.finditer(text)]
    spans += [(start, end) for start, end, _, _ in _most_words(
        _matches(text, [False] * len(text), several=True), text)]
    for start, end in spans:
        text = text[:start] + "#" * (end - start) + text[end:]
    return text


def _matches(text: str, taken: list[bool], several: bool = False
             ) -> list[tuple[int, int, Term, bool]]:
    """Every match of a lexicon phrase (a plural 's' allowed) outside `taken`; only the
    phrases of several words when `several`."""
    out = []
    for pattern, term, several_words in _PHRASE_PATTERNS:
        if several and not several_words:
            continue
        for m in pattern.finditer(text):
            if not any(taken[m.start():m.end()]):
                out.append((m.start(), m.end(), term, False))
    return out


# Compiled once: the lexicon has more phrases than `re` caches patterns, so compiling them
# on each read spent nine tenths of it compiling.
_PHRASE_PATTERNS = tuple((re.compile(rf"(?<![a-z']){re.escape(phrase)}s?(?![a-z])"), term,
                          " " in phrase) for term in TERMS for phrase in term.phrases)


def _noun_phrases(text: str, masked: str, clause: Any) -> list[Hit]:
    """The objects named, in order. English noun phrases end in their head: the words of
    a phrase ("the bread bin", "the toy train", "the old lighthouse") name one thing, of
    the vocabulary's noun when the head is one (a "bread bin" is a bin), else in the
    user's own words. A participle after a vocabulary noun is its verb, not its head
    ("the jar standing behind"); a phrase right before a photo noun describes the photo
    ("a moody picture"); a photo noun before "of" is the photo ("a portrait of ...")."""
    known = [Hit(start, start + len(words), clause(start), noun=noun, words=words)
             for start, words, noun in object_mentions(masked)
             if not (_PHOTO_NOUN.match(" " + words) and re.match(r"\s+of\b",
                                                                  text[start + len(words):]))]
    out: list[Hit] = []
    modifiers = COMPOUND_MODIFIERS | QUANTIFIERS
    phrases = free_noun_phrases(_bare_nouns_opened(masked), NOUN_PHRASE_STOPS, modifiers)
    ends = {s + len(w) for s, w in phrases} | {h.end for h in known}
    phrases = free_noun_phrases(_bare_nouns_opened(masked, ends), NOUN_PHRASE_STOPS, modifiers)
    phrases = sorted(phrases + [p for p in _clause_initial_nouns(masked)
                                if p[0] not in {s for s, _ in phrases}])
    # "grandma's old teapot": the phrase from the possessive on names the thing
    possessives = {start for start, words in phrases if re.match(r"[^\s']+'s\b", words)}
    for start, words in phrases:
        if words.split()[0] in QUANTIFIERS:  # "the whole tractor": the tractor, shown whole
            start, words = start + len(words.split()[0]) + 1, words.split(" ", 1)[-1]
        end = start + len(words)
        inside = [h for h in known if start <= h.start and h.end <= end]
        possessor = end in {s + len(w.split("'")[0]) for s, w in phrases if s in possessives}
        if (_PHOTO_NOUN.match(text[end:]) or possessor
                or any((h.start < end and start < h.end and h not in inside)
                       or (start in possessives and h.start == start) for h in known)):
            continue  # the photo's; a possessor ("grandma's"), a known one's ("the man's"),
            # or cut off inside a known noun ("the soda can": "can" is filler too)
        if inside and end > inside[-1].end and re.fullmatch(
                r"\s+[a-z]+(?:ing|ed)", text[inside[-1].end:end]):
            end = inside[-1].end  # "the jar standing": the jar
        last = text[start:end].rsplit(" ", 1)
        if len(last) == 2 and _CAUSATIVE.search(text[:start]) and _can_be_verb(last[1]):
            end = start + len(last[0])  # "make the sofa pop": the sofa
        head = inside[-1] if inside and inside[-1].end == end else None
        for h in inside:
            known.remove(h)
        out.append(Hit(start, end, clause(start), noun=head.noun if head else text[start:end],
                       words=text[start:end], own_words=head is None))
    # a vocabulary noun in no phrase ("grandma and the dog", "shoot dogs")
    return sorted(out + known, key=lambda h: h.start)


def _bare_nouns_opened(masked: str, ends: set[int] = frozenset()) -> str:
    """`masked` with the words that open a bare noun phrase as articles of the same length
    (offsets hold): "of" after the photo's noun ("a photo of grandma"), and "and" right
    after a noun phrase ending at one of `ends` ("grandma and grandpa")."""
    text = re.sub(rf"(?<![a-z])({_PHOTO_NOUNS}|#) of (?=[^\W\d_])", r"\1 my ", masked)
    for end in sorted(ends):
        if re.match(r" and (?=[^\W\d_])", text[end:]):
            text = text[:end] + " the " + text[end + 5:]
    return text


def _clause_initial_nouns(masked: str) -> list[tuple[int, str]]:
    """Bare noun phrases that open a clause of photo words, as in notes ("Teapot on the
    left, cup on the right", "professor from the chest up"): a first word that English
    uses only as a noun (an imperative opens most clauses: "step back", "cup your hands";
    "first", "extreme"), in a clause with a lexicon phrase ("hi, how's your day" names
    nothing)."""
    out = []
    starts = [m.end() for m in re.finditer(r"(?:^|[,;:.!?])\s*", masked)]
    for start, stop in zip(starts, starts[1:] + [len(masked)], strict=True):
        words = _phrase_from(masked, start)
        first = words.split()[0] if words else ""
        lemmas = getAllLemmas(first) if first and first not in NOUN_PHRASE_STOPS else {}
        if set(lemmas) == {"NOUN"} and (
                "#" in masked[start:stop] or _matches(masked[start:stop], [False] * len(
                    masked[start:stop]))):
            out.append((start, words))
    return out


def _can_be_verb(word: str) -> bool:
    """Whether English uses `word` as a form of a verb (lemminflect's dictionary)."""
    return "VERB" in getAllLemmas(word)


def _names_a_thing(text: str, start: int, rest: str) -> bool:
    """A one-word phrase at `start` is an adjective of a noun: a determiner before it
    and a word of no photographic or grammatical meaning after it ("the low table",
    "my close friend", "the back door")."""
    after = re.match(r"\s+([a-z][a-z0-9-]*)", rest)
    return (_DETERMINED.search(text[:start]) is not None and after is not None
            and after.group(1) not in NOUN_PHRASE_STOPS)


def _phrase_from(text: str, start: int) -> str:
    """The words from `start` up to the next grammar or photographic word after the first,
    or punctuation: "low coffee table" of "the low coffee table from above"."""
    words = []
    for m in re.finditer(r"[a-z][a-z0-9-]*|[^a-z\s]", text[start:]):
        word = m.group(0)
        if words and (word in NOUN_PHRASE_STOPS or not word[0].isalpha()):
            break
        words.append(word)
    return " ".join(words)


def _most_words(found: list[tuple[int, int, Any, bool]], text: str
                ) -> list[tuple[int, int, Any, bool]]:
    """The non-overlapping phrase matches that cover the most words of meaning (not
    filler), then the most characters: "on the left third" reads as "left third", not
    as "on the left" and a stray "third" (weighted interval scheduling)."""
    def weight(match: tuple[int, int, Any, bool]) -> tuple[int, int]:
        words = re.findall(r"[a-z0-9/']+", text[match[0]:match[1]])
        return sum(w not in FILLER for w in words), match[1] - match[0]

    order = sorted(found, key=lambda m: m[1])
    ends = [m[1] for m in order]
    # best[i]: the best choice among the first i matches, and its (words, characters)
    best: list[tuple[tuple[int, int], list[tuple[int, int, Any, bool]]]] = [((0, 0), [])]
    for i, match in enumerate(order):
        before = bisect.bisect_right(ends, match[0], 0, i)  # matches ending by its start
        w = weight(match)
        (words, chars), chosen = best[before]
        took = ((words + w[0], chars + w[1]), chosen + [match])
        best.append(took if took[0] > best[i][0] else best[i])
    return best[-1][1]


def _noun_follows(rest: str, starts: set[int], end: int) -> bool:
    """The word after a phrase ending at `end` begins an object mention."""
    m = re.match(r"\s+", rest)
    return m is not None and end + m.end() in starts


def _fill(reading: Reading, hit: Hit) -> None:
    assert hit.term is not None
    words = reading.text[hit.start:hit.end]
    for slot, value in hit.term.sets.items():
        filled = Filled(value, words, f"'{words}': {hit.term.why}", hit.term.soft, hit.clause,
                        hit.start)
        if hit.negated:
            reading.excluded.setdefault(slot, []).append(filled)
        elif slot == "place" and not hit.term.soft:
            owner = reading.owner(filled)
            rival = next((p for p in reading.placements if reading.owner(p) is owner
                          and p.value != value), None)
            if rival is not None:  # one object, two places
                reading.conflicts.append(f"place: '{rival.words}' ({rival.value}) against "
                                         f"'{words}' ({value}); the first kept")
            else:
                reading.placements.append(filled)
        else:
            reading.offer(slot, filled)


def _numbers(reading: Reading, covered: list[bool], clause: Any) -> None:
    """Numbers with units: elevation or azimuth degrees, a distance, a share of the frame
    (module docstring); marks them in `covered`."""
    text = reading.text
    for m in _NUMBER.finditer(text):
        covered[m.start():m.end()] = [True] * (m.end() - m.start())
        raw, unit = m.group(1), m.group(2)
        number = float(_WORD_NUMBERS[raw] if raw in _WORD_NUMBERS else raw)
        minus = re.search(r"\b(?:minus|negative)\s+$", text[:m.start()])
        if minus and unit.startswith(("deg", "\u00b0")):  # "minus 15 degrees elevation"
            covered[minus.start():m.start()] = [True] * (m.start() - minus.start())
            number = -number
        words = m.group(0)
        c = clause(m.start())
        around = _clause_text(text, m.start(), clause)
        if unit.startswith(("deg", "\u00b0")):
            if _AROUND.search(around) and not _UP.search(around) and not _DOWN.search(around):
                own = _SUBJECTS_OWN.search(around)
                left = "left" in around
                # the viewer's left is the subject's right (theta < 0), "its left" is +
                sign = (1 if left else -1) if own else (-1 if left else 1)
                reading.offer("theta_deg", Filled(sign * number, words,
                                                  f"'{around.strip()}': {number:g} deg "
                                                  "around the subject", clause=c))
            elif _UP.search(around) or _DOWN.search(around):
                sign = -1 if _DOWN.search(around) and not _UP.search(around) else 1
                reading.offer("phi_deg", Filled(sign * number, words,
                                                f"'{around.strip()}': {sign * number:g} deg "
                                                "of elevation", clause=c))
            else:
                reading.unplaced_numbers.append(words)
        elif re.match(r"\s*(?:lens|focal|zoom)", text[m.end():]):
            reading.unplaced_numbers.append(f"{words} (a lens: the camera's is fixed)")
        elif unit.rstrip("s") in _METRES or unit in _METRES:
            scale = _METRES.get(unit, _METRES.get(unit.rstrip("s"), 1.0))
            reading.distance_m = reading.distance_m or Filled(
                number * scale, words, f"'{words}': the camera {number * scale:g} m from "
                "the subject", clause=c)
        elif _FRAME.search(around):
            reading.fill = reading.fill or Filled(number / 100, words,
                                                  f"'{words}' of the frame", clause=c)
        else:
            reading.unplaced_numbers.append(words)


def _fractions(reading: Reading, covered: list[bool], clause: Any) -> None:
    """A share of the frame in words ("half the frame"); marks it in `covered`."""
    for m in _FRACTION.finditer(reading.text):
        covered[m.start():m.end()] = [True] * (m.end() - m.start())
        reading.fill = reading.fill or Filled(_FRACTIONS[m.group(1)], m.group(0),
                                              f"'{m.group(0)}'", clause=clause(m.start()))


def _clause_text(text: str, at: int, clause: Any) -> str:
    """The clause of `text` holding the offset `at`."""
    c = clause(at)
    starts = [0] + [m.end() for m in CLAUSE_BREAK.finditer(text)]
    ends = [m.start() for m in CLAUSE_BREAK.finditer(text)] + [len(text)]
    return text[starts[c]:ends[c]]
