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

import re
from typing import Any

from photoagent.reasoning.lexicon import FILLER, NOUN_PHRASE_STOPS, QUANTIFIERS
from photoagent.reasoning.paraphrase import Paraphraser
from photoagent.reasoning.parse_nouns import (
    PHOTO_NOUN,
    names_a_thing,
    noun_follows,
    noun_phrases,
    phrase_from,
)
from photoagent.reasoning.parse_numbers import FRACTION, NUMBER, fractions, numbers
from photoagent.reasoning.parse_phrases import matches, most_words
from photoagent.reasoning.parse_relations import RELATION_WORDS, SIDE_BY_SIDE, relations
from photoagent.reasoning.reading import CLAUSE_BREAK, Filled, Hit, Reading
from photoagent.vocabulary import free_noun_phrase, object_mentions

# "don't forget to", "don't hesitate to", "I don't mind": no negation of what follows
NEGATION = re.compile(r"\b(?:not|no|never|don't|dont|didn't|doesn't|won't|shouldn't|"
                      r"without|avoid|avoiding|skip|out of|rather than|instead of|"
                      r"anything but|except)\b(?!\s+(?:forget|hesitate|mind|worry|matter)\b)")

# A phrase of one word before a noun is the noun's modifier, and these say where a thing
# is, not how near the camera goes.
_LOCATIVE = re.compile(r"\s+(?:to|by)\b")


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
    mentions = noun_phrases(text, masked, clause)
    taken = [False] * len(text)
    for h in mentions:
        taken[h.start:h.end] = [True] * (h.end - h.start)
    reading = Reading(text, mentions, [])
    # What relations, numbers and phrases claim; a phrase may be a noun too ("contents").
    claimed = [False] * len(text)
    reading.relations = relations(text, mentions, claimed)
    numbers(reading, claimed, clause)  # first: "45 degrees to the left" is no placement
    fractions(reading, claimed, clause)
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


def _terms(text: str, masked: str, taken: list[bool], mentions: list[Hit], clause: Any
           ) -> list[Hit]:
    """The lexicon phrases of `text` outside the object mentions, longest first (a plural
    's' allowed), leaving out one-word phrases that modify a noun and locatives; marks
    what they cover in `taken`."""
    starts = {h.start for h in mentions}
    found = [(start, end, term, " " not in text[start:end] and (
        noun_follows(text[end:], starts, end) or _LOCATIVE.match(text[end:]) is not None
        or names_a_thing(masked, start, masked[end:])))
        for start, end, term, _ in matches(text, taken)]
    hits = []
    for start, end, term, modifier in most_words(found, text):
        taken[start:end] = [True] * (end - start)
        if modifier and (text[start:end] in QUANTIFIERS or PHOTO_NOUN.match(
                text[start + len(phrase_from(text, start)):])):
            modifier = False  # "the whole tractor"; "a lonely feeling shot": the photo's
        if not modifier:  # "the low table", "close to the window": not the photo's
            hits.append(Hit(start, end, clause(start), term=term))
        elif names_a_thing(masked, start, masked[end:]):  # the phrase "low coffee table"
            words = phrase_from(text, start)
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
    spans = [(m.start(), m.end()) for m in NUMBER.finditer(text)]
    spans += [(m.start(), m.end()) for m in FRACTION.finditer(text)]
    spans += [(m.start(), m.end()) for m in SIDE_BY_SIDE.finditer(text)]
    spans += [(m.start(), m.end()) for m in RELATION_WORDS.finditer(text)]
    spans += [(start, end) for start, end, _, _ in most_words(
        matches(text, [False] * len(text), several=True), text)]
    for start, end in spans:
        text = text[:start] + "#" * (end - start) + text[end:]
    return text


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
