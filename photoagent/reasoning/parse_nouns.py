"""The objects an instruction names (parsing.py): vocabulary nouns, and noun phrases in
the user's own words, read as English noun phrases that end in their head."""

from __future__ import annotations

import re
from typing import Any

from lemminflect import getAllLemmas

from photoagent.reasoning.lexicon import COMPOUND_MODIFIERS, NOUN_PHRASE_STOPS, QUANTIFIERS
from photoagent.reasoning.parse_phrases import matches
from photoagent.reasoning.reading import PHOTO_NOUNS, Hit
from photoagent.vocabulary import free_noun_phrases, object_mentions

_DETERMINED = re.compile(r"(?:^|\s)(?:the|a|an|this|that|my|your|our|his|her|their|"
                         r"[a-z]+'s)\s+$")

# A phrase right before a photo noun describes the photo ("a moody picture").
PHOTO_NOUN = re.compile(rf"\s+{PHOTO_NOUNS}\b")

# A verb after its object: "make the sofa pop", "let the dog run".
_CAUSATIVE = re.compile(r"\b(?:make|makes|making|let|lets|have|help|watch|see)\s+"
                        r"(?:the|a|an|my|your|this|that|his|her|their)\s+$")


def noun_phrases(text: str, masked: str, clause: Any) -> list[Hit]:
    """The objects named, in order. English noun phrases end in their head: the words of
    a phrase ("the bread bin", "the toy train", "the old lighthouse") name one thing, of
    the vocabulary's noun when the head is one (a "bread bin" is a bin), else in the
    user's own words. A participle after a vocabulary noun is its verb, not its head
    ("the jar standing behind"); a phrase right before a photo noun describes the photo
    ("a moody picture"); a photo noun before "of" is the photo ("a portrait of ...")."""
    known = [Hit(start, start + len(words), clause(start), noun=noun, words=words)
             for start, words, noun in object_mentions(masked)
             if not (PHOTO_NOUN.match(" " + words) and re.match(r"\s+of\b",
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
        if (PHOTO_NOUN.match(text[end:]) or possessor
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
    text = re.sub(rf"(?<![a-z])({PHOTO_NOUNS}|#) of (?=[^\W\d_])", r"\1 my ", masked)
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
        words = phrase_from(masked, start)
        first = words.split()[0] if words else ""
        lemmas = getAllLemmas(first) if first and first not in NOUN_PHRASE_STOPS else {}
        if set(lemmas) == {"NOUN"} and (
                "#" in masked[start:stop] or matches(masked[start:stop], [False] * len(
                    masked[start:stop]))):
            out.append((start, words))
    return out


def _can_be_verb(word: str) -> bool:
    """Whether English uses `word` as a form of a verb (lemminflect's dictionary)."""
    return "VERB" in getAllLemmas(word)


def names_a_thing(text: str, start: int, rest: str) -> bool:
    """A one-word phrase at `start` is an adjective of a noun: a determiner before it
    and a word of no photographic or grammatical meaning after it ("the low table",
    "my close friend", "the back door")."""
    after = re.match(r"\s+([a-z][a-z0-9-]*)", rest)
    return (_DETERMINED.search(text[:start]) is not None and after is not None
            and after.group(1) not in NOUN_PHRASE_STOPS)


def phrase_from(text: str, start: int) -> str:
    """The words from `start` up to the next grammar or photographic word after the first,
    or punctuation: "low coffee table" of "the low coffee table from above"."""
    words = []
    for m in re.finditer(r"[a-z][a-z0-9-]*|[^a-z\s]", text[start:]):
        word = m.group(0)
        if words and (word in NOUN_PHRASE_STOPS or not word[0].isalpha()):
            break
        words.append(word)
    return " ".join(words)


def noun_follows(rest: str, starts: set[int], end: int) -> bool:
    """The word after a phrase ending at `end` begins an object mention."""
    m = re.match(r"\s+", rest)
    return m is not None and end + m.end() in starts
