"""The object nouns people use for subjects, with their synonyms and plurals, in one
table. Detection labels and instruction words meet here: "teddy", "teddy bear" and
"teddies" all name the label `teddy bear`; "mug" names a `cup`. It sits below perception
(which names detections by it) and reasoning (which reads instructions with it)."""

from __future__ import annotations

import re

# canonical noun -> other words for it (lower case; plurals are derived).
OBJECT_NOUNS: dict[str, tuple[str, ...]] = {
    "teddy bear": ("teddy", "bear", "plush", "stuffed animal", "soft toy"),
    "cup": ("mug", "coffee cup", "tea cup"),
    "can": ("tin", "soda can", "drink can"),
    "duck": ("rubber duck", "duckie"),
    "book": ("novel", "notebook"),
    "tray": ("bin",),
    "banana": (),
    "napkin": ("cloth", "serviette"),
    "cleaning robot": ("robot vacuum", "vacuum", "roomba", "cleaner"),
    "cabin": ("dust bin", "dustbin", "compartment", "container"),
    "debris": ("dirt", "dust", "rubbish", "trash"),
    "bucket": ("pail",),
    "doll": ("toy", "figure", "figurine", "puppet"),
    "block": ("cube",),
    "person": ("girl", "boy", "man", "woman", "child", "kid", "lady", "guy", "people",
               "human", "model", "reader", "speaker", "presenter", "portrait",
               "men", "women", "children"),
    "shelf": ("bookshelf", "bookcase", "shelving", "rack"),
    "backdrop": ("background", "wall"),
    "whiteboard": ("board", "blackboard"),
    "robot dog": ("robodog", "quadruped", "dog", "robot"),
    "box": ("package", "parcel", "carton"),
    "contents": ("inside", "content", "items"),
    "crate": ("chest",),
    "pallet": (),
    "truck": ("lorry", "toy truck", "vehicle", "car"),
    "fox": ("fox figurine", "vixen"),
    "bottle": (), "chair": ("seat",), "table": ("desk",), "plant": ("flower",), "vase": (),
    "laptop": ("computer",), "phone": ("smartphone",), "ball": (), "lamp": (),
    "keyboard": (), "cat": ("kitten",), "clock": (), "shoe": ("sneaker",),
}


def _plural(word: str) -> str:
    head, _, last = word.rpartition(" ")
    if last.endswith(("s", "x", "ch", "sh")):
        last += "es"
    elif last.endswith("y") and last[-2:-1] not in "aeiou":
        last = last[:-1] + "ies"
    elif last == "person":
        last = "people"
    else:
        last += "s"
    return f"{head} {last}".strip()


def _surface_forms() -> list[tuple[str, str]]:
    """(words as written, canonical noun), longest first, so "teddy bear" wins over "bear"."""
    forms = {}
    for canonical, others in OBJECT_NOUNS.items():
        for word in (canonical, *others):
            forms.setdefault(word, canonical)
            forms.setdefault(_plural(word), canonical)
    return sorted(forms.items(), key=lambda item: -len(item[0]))


SURFACE_FORMS = _surface_forms()
# Compiled once: there are more forms than `re` caches patterns.
_SURFACE_PATTERNS = tuple((re.compile(rf"(?<![a-z-]){re.escape(form)}(?![a-z-])"), noun)
                          for form, noun in SURFACE_FORMS)
PLURAL_FORMS = frozenset(_plural(w) for c, others in OBJECT_NOUNS.items() for w in (c, *others)
                         if _plural(w) != w) | {"people", "men", "women", "children"}


def canonical(word: str) -> str:
    """The canonical noun of a word or label ("mugs" -> "cup"); unknown words unchanged."""
    text = word.lower().strip()
    text = re.sub(r"#\d+$", "", text).strip()
    return next((c for form, c in SURFACE_FORMS if form == text), text)


# Nouns that are also verbs, read as verbs before these words ("can you", "box in").
VERB_BEFORE = {"can": ("you", "i", "we", "it", "the robot"), "box": ("in", "up")}


def object_mentions(text: str) -> list[tuple[int, str, str]]:
    """The object nouns in `text`, in order: (character offset, words, canonical noun)."""
    lowered = text.lower()
    for verb, followers in VERB_BEFORE.items():
        pattern = rf"(?<![a-z-]){verb}(?= (?:{'|'.join(followers)})\b)"
        lowered = re.sub(pattern, lambda m: "#" * len(m.group(0)), lowered)
    taken = [False] * len(lowered)
    found = []
    for pattern, noun in _SURFACE_PATTERNS:
        for m in pattern.finditer(lowered):
            if not any(taken[m.start():m.end()]):
                taken[m.start():m.end()] = [True] * (m.end() - m.start())
                found.append((m.start(), m.group(0), noun))
    return sorted(found)


def is_plural(words: str) -> bool:
    """Whether the words of a mention ("teddies", "toys") name several objects."""
    return words.lower() in PLURAL_FORMS


# Words that stand for the subject without naming it ("center the subject").
GENERIC_NOUNS = frozenset({"subject", "object", "thing", "item", "one", "it"})
# What may open a noun phrase: articles, demonstratives, possessives ("grandma's").
_DETERMINER = re.compile(r"(?<![a-z'])(?:the|a|an|this|that|my|your|our|his|her|their|"
                         r"(?!(?:let|it|that|what|there|here|he|she|who)'s)[a-z]+'s)\s+")
# a word of letters in any script ("smorrebrod" folds to "sm\u00f8rrebr\u00f8d")
_WORD = re.compile(r"[^\W\d_][\w-]*")


def free_noun_phrase(text: str, function_words: frozenset[str]) -> tuple[int, str] | None:
    """The first noun phrase of `text` (lower case) that names something in the user's own
    words: an article, demonstrative or possessive ("grandma's"), then the words up to the
    first of `function_words` (the grammar and photographic words: "of", "from", "shot",
    "close-up") or punctuation. (character offset, words), e.g. "take a full shot of the
    red tractor" -> "red tractor" and "photograph grandma's vase" -> "grandma's vase";
    None when every phrase is empty or generic ("the subject")."""
    phrases = free_noun_phrases(text, function_words)
    return phrases[0] if phrases else None


def free_noun_phrases(text: str, function_words: frozenset[str],
                      modifiers: frozenset[str] = frozenset()) -> list[tuple[int, str]]:
    """Every noun phrase of `text` as `free_noun_phrase` reads the first, in order. A word
    of `modifiers` may stand inside a phrase but not end it ("the little boat", "the
    corner shop"; "in the corner" names nothing)."""
    out = []
    for m in _DETERMINER.finditer(text):
        opener = m.group(0).strip()
        words, at = [], m.end()
        for w in _WORD.finditer(text, m.end()):
            word = w.group(0)
            if text[at:w.start()].strip() or (word in function_words
                                              and word not in modifiers):
                break  # punctuation or a function word ends the phrase
            words.append(word)
            at = w.end()
        while words and words[-1] in modifiers:
            words.pop()
        if words and words[-1] not in GENERIC_NOUNS:
            phrase = " ".join(words)
            out.append((m.start(), f"{opener} {phrase}") if opener.endswith("'s")
                       else (m.end(), phrase))
    return out


def with_article(phrase: str) -> str:
    """The phrase as a sentence names it: "the fox", but "grandma's vase" and "my car"
    keep their own determiner."""
    return phrase if _DETERMINER.match(phrase.lower()) else f"the {phrase}"


def label_id(label: str) -> str:
    """The id stem of a label: its canonical noun in lower case, words joined by '_' and
    anything but letters and digits dropped ("grandma's vase" -> "grandmas_vase")."""
    words = re.findall(r"[a-z0-9]+", canonical(label).replace("'", ""))
    return "_".join(words) or "object"


def same_object(label: str, noun: str) -> bool:
    """Whether a detection `label` ("teddy bear", "doll#2") is named by `noun`."""
    return canonical(label) == canonical(noun)


_WITHIN = re.compile(r"\s+(?:of|in|inside|within)\s+(?:the\s+|a\s+|an\s+|its\s+)?")


def part_of_found(instruction: str, noun: str, found_labels: list[str]) -> bool:
    """Whether `instruction` names `noun` as part or content of an object that was found
    (one of `found_labels`): "the contents of the box", "the box's contents". Such a noun
    is unseen from the capture, but the planner can frame the found object."""
    mentions = object_mentions(instruction)
    found = [(start, words) for start, words, n in mentions
             if any(same_object(label, n) for label in found_labels)]
    lowered = instruction.lower()
    for start, words, n in mentions:
        if n != noun:
            continue
        end = start + len(words)
        after = _WITHIN.match(lowered, end)
        if after and any(s == after.end() for s, _ in found):
            return True
        if any(lowered[s + len(w):start] in ("'s ", "’s ") for s, w in found):
            return True
    return False
