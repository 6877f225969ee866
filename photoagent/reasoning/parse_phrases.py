"""The lexicon's phrases in a text (lexicon.py): every match, and the set of matches
that do not overlap and cover the most words of meaning."""

from __future__ import annotations

import bisect
import re
from typing import Any

from photoagent.reasoning.lexicon import FILLER, TERMS, Term

# Compiled once: the lexicon has more phrases than `re` caches patterns, so compiling them
# on each read spent nine tenths of it compiling.
_PHRASE_PATTERNS = tuple((re.compile(rf"(?<![a-z']){re.escape(phrase)}s?(?![a-z])"), term,
                          " " in phrase) for term in TERMS for phrase in term.phrases)


def matches(text: str, taken: list[bool], several: bool = False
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


def most_words(found: list[tuple[int, int, Any, bool]], text: str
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
