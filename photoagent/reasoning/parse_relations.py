"""Relations between two named objects in an instruction (parsing.py): "X in front of
Y", "X behind Y", "X next to Y", "X and Y side by side", "X over Y's shoulder", "X with Y
in the background", "X with Y behind it"."""

from __future__ import annotations

import re

from photoagent.reasoning.reading import Hit, Relation

# Relation words after a noun, masked so that no noun phrase swallows them: "the bear and
# the rabbit shoulder to shoulder", "the baker's shoulder", "the barn far off", "the vase
# in the foreground".
SIDE_BY_SIDE = re.compile(r"\b(?:side by side|next to each other|shoulder to shoulder)\b")

RELATION_WORDS = re.compile(r"(?:'s|s')\s+shoulders?\b|\b(?:far off|far away|way off)\b"
                             r"|\bin the (?:fore|back) ?ground\b")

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


def relations(text: str, mentions: list[Hit], taken: list[bool]) -> list[Relation]:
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
