"""Numbers with units in an instruction (parsing.py): degrees of elevation or azimuth,
a distance, a share of the frame in figures or in words. A number no rule places is
reported, never dropped."""

from __future__ import annotations

import re
from typing import Any

from photoagent.reasoning.reading import Filled, Reading, clause_text

NUMBER = re.compile(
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
FRACTION = re.compile(r"(?<!left )(?<!right )(?<!top )(?<!bottom )(?<!upper )(?<!lower )"
                       r"\b(a quarter|one quarter|three quarters|a third|one third|two thirds|"
                       r"half)\s+(?:of\s+)?(?:the|my|your)\s+(?:frame|picture|image|photo|shot)")

_FRACTIONS = {"a quarter": 0.25, "one quarter": 0.25, "three quarters": 0.75,
              "a third": 1 / 3, "one third": 1 / 3, "two thirds": 2 / 3, "half": 0.5}

_FRAME = re.compile(r"\b(?:frame|picture|image|photo|shot|fill|filling|fills|take|takes|"
                    r"taking|cover|covering|covers)\b")


def numbers(reading: Reading, covered: list[bool], clause: Any) -> None:
    """Numbers with units: elevation or azimuth degrees, a distance, a share of the frame
    (module docstring); marks them in `covered`."""
    text = reading.text
    for m in NUMBER.finditer(text):
        covered[m.start():m.end()] = [True] * (m.end() - m.start())
        raw, unit = m.group(1), m.group(2)
        number = float(_WORD_NUMBERS[raw] if raw in _WORD_NUMBERS else raw)
        minus = re.search(r"\b(?:minus|negative)\s+$", text[:m.start()])
        if minus and unit.startswith(("deg", "\u00b0")):  # "minus 15 degrees elevation"
            covered[minus.start():m.start()] = [True] * (m.start() - minus.start())
            number = -number
        words = m.group(0)
        c = clause(m.start())
        around = clause_text(text, m.start(), clause)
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


def fractions(reading: Reading, covered: list[bool], clause: Any) -> None:
    """A share of the frame in words ("half the frame"); marks it in `covered`."""
    for m in FRACTION.finditer(reading.text):
        covered[m.start():m.end()] = [True] * (m.end() - m.start())
        reading.fill = reading.fill or Filled(_FRACTIONS[m.group(1)], m.group(0),
                                              f"'{m.group(0)}'", clause=clause(m.start()))
