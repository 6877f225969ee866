"""The instruction parser against data/benchmarks/instructions.yaml (issue 21): each case
asserts some slots of the reading of its text (its `expect`); a case is correct when
every asserted slot is. Prints the accuracy per category and the cases that failed.

    python -m photoagent.bench.instructions [CASES.yaml ...] [--failures N] [--paraphrase]

The expected values are meanings (parsing.py's values are the planner's): `phi`
top-down (>= 70 deg), high (25-70), eye-level (-5-25), low (< -5) or worm (<= -35, from
the ground: low too), or degrees; `theta` front, behind (or back), subject-left/right (its
own sides), viewer-left/right (as a viewer facing it sees: the subject's right/left),
profile, three-quarter, with `theta_deg` for a number; a slot given as null must stay
unset. With --paraphrase the reader matches the words it does not hold to the lexicon by
sentence embedding (reasoning/paraphrase.py), as parse-intent does with
`parse-intent.paraphrase: true`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from photoagent.bench.instruction_cases import load_cases
from photoagent.reasoning.parsing import normalised, read
from photoagent.reasoning.reading import Reading

CASES = Path(__file__).resolve().parents[2] / "data" / "benchmarks" / "instructions.yaml"
_THETA = {"front": 0.0, "behind": 180.0, "back": 180.0, "subject-left": 90.0,
          "subject-right": -90.0, "viewer-left": -90.0, "viewer-right": 90.0, "profile": "profile",
          "three-quarter": "three-quarter"}
_SLOT = {"shot": "shot", "phi": "phi_deg", "theta": "theta_deg", "theta_deg": "theta_deg",
         "place": "place"}


def phi_class(value: float) -> str:
    return ("top-down" if value >= 70 else "high" if value >= 25 else
            "eye-level" if value >= -5 else "low" if value > -35 else "worm")


def misses(case: dict[str, Any], reading: Reading) -> list[str]:
    """What `reading` gets wrong of the case's expect: one line per slot."""
    out = []
    expect = case["expect"]
    for key, want in expect.items():
        got = _got(key, want, expect, reading)
        if got is not True:
            out.append(f"{key}: want {want!r}, got {got!r}")
    return out


def _got(key: str, want: Any, expect: dict[str, Any], r: Reading) -> Any:
    """True when the reading holds `want` for `key`; else what it holds."""
    if key == "no_meaning":
        return True if r.usable() != bool(want) else (
            f"mentions {[m.words for m in r.mentions]}, unknown {r.unknown}")
    if key == "subject":
        words = [m.words for m in r.principal()]
        if want is None:
            return True if not words else words
        return True if words and _names(words[0], want) else words
    if key in _SLOT:
        filled = r.slots.get(_SLOT[key])
        if key == "place" and filled is None and r.placements:
            filled = r.placements[0]
        value = None if filled is None else filled.value
        if want is None:
            return True if value is None else value
        return True if _slot_matches(key, want, value, expect) else value
    if key == "placements":
        held = [(None if r.owner(p) is None else r.owner(p).words, p.value)
                for p in r.placements]
        ok = all(any(p == w["place"] and n is not None and _names(n, w["object"])
                     for n, p in held) for w in want)
        return True if ok else held
    if key == "not":
        if not want:
            return True if not r.excluded else {k: [f.value for f in v]
                                                for k, v in r.excluded.items()}
        for slot, value in want.items():
            values = [f.value for f in r.excluded.get(_SLOT.get(slot, slot), [])]
            if not any(_slot_matches(slot, value, v, {}) for v in values):
                return {k: [f.value for f in v] for k, v in r.excluded.items()}
        return True
    if key == "distance_m":
        d = None if r.distance_m is None else r.distance_m.value
        return True if d is not None and math.isclose(d, want, rel_tol=0.03) else d
    if key == "fill":
        f = None if r.fill is None else r.fill.value
        return True if f is not None and abs(f - want) < 0.015 else f
    if key == "conflicts":
        slots = {c.split(":")[0].split(" of ")[0] for c in r.conflicts}
        named = {_SLOT.get(w, w) for w in want}
        return True if named <= slots else r.conflicts
    if key == "relation":
        held = [(x.kind, x.subject.words, x.other.words) for x in r.relations]
        if want is None:
            return True if not held else held
        x, y = want["objects"]
        if want["kind"] == "left_right":  # read as placements: X to the left, Y the right
            placed = {(r.owner(p).words if r.owner(p) else None, p.value) for p in r.placements}
            lefts = [n for n, v in placed if n and "left" in v and _names(n, x)]
            rights = [n for n, v in placed if n and "right" in v and _names(n, y)]
            return True if lefts and rights else sorted(placed, key=str)
        ok = any(kind == want["kind"] and _names(a, x) and _names(b, y) for kind, a, b in held)
        return True if ok else held
    raise AssertionError(key)


def _slot_matches(key: str, want: Any, value: Any, expect: dict[str, Any]) -> bool:
    if value is None:
        return False
    if key == "phi":
        if isinstance(want, (int, float)):
            return isinstance(value, float) and abs(value - want) <= 1.0
        return isinstance(value, float) and (phi_class(value) == want
                                             or (want == "low" and value <= -35))
    if key in ("theta", "theta_deg"):
        if key == "theta_deg" or isinstance(want, (int, float)):
            side = expect.get("theta", "")
            sign = -1.0 if side in ("viewer-left", "subject-right") else 1.0
            return isinstance(value, float) and abs(value - sign * float(
                expect.get("theta_deg", want))) <= 1.0
        if "theta_deg" in expect:  # the number carries the side too
            return isinstance(value, float)
        target = _THETA.get(want, want)
        return value == target or (isinstance(value, float) and isinstance(target, float)
                                   and abs(value - target) <= 1.0)
    return value == want


def _names(words: str, want: str) -> bool:
    """The mention's words name the expected subject (its head word at least)."""
    want = normalised(want)
    head = want.split()[-1]
    return head in words.split() or want in words or words.endswith(head.rstrip("s"))


def main(argv: list[str] | None = None) -> int:
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument("cases", nargs="*", type=Path, default=[CASES])
    args.add_argument("--failures", type=int, default=5, help="failed cases shown a category")
    args.add_argument("--paraphrase", action="store_true",
                      help="match unread words by sentence embedding (all-MiniLM-L6-v2)")
    opts = args.parse_args(argv)
    paraphraser = None
    if opts.paraphrase:
        from photoagent.reasoning.paraphrase import minilm

        paraphraser = minilm()
        print(f"paraphrase margin, calibrated on the lexicon: {paraphraser.margin:.3f}")
    for path in opts.cases:
        _report(path, load_cases(path), paraphraser, opts.failures)
    return 0


def _report(path: Path, cases: list[dict[str, Any]], paraphraser: Any, failures: int) -> None:
    total, right = Counter(), Counter()
    failed: dict[str, list[str]] = {}
    paraphrased = []
    for case in cases:
        reading = read(case["text"], paraphraser)
        wrong = misses(case, reading)
        total[case["category"]] += 1
        right[case["category"]] += not wrong
        paraphrased += [f"  {p.words!r} -> {p.phrase!r} ({p.similarity:.2f}, margin "
                        f"{p.margin:.2f}){' (case failed)' if wrong else ''}"
                        for p in reading.paraphrases]
        if wrong:
            failed.setdefault(case["category"], []).append(
                f"  {case['text']!r}: {'; '.join(wrong)}")
    print(f"\n{path.name}\n{'category':<16} {'correct':>9} {'accuracy':>9}")
    for category in sorted(total):
        print(f"{category:<16} {right[category]:>4}/{total[category]:<4} "
              f"{right[category] / total[category]:>8.0%}")
    print(f"{'all':<16} {sum(right.values()):>4}/{sum(total.values()):<4} "
          f"{sum(right.values()) / sum(total.values()):>8.0%}")
    if paraphrased:
        print(f"\nread by paraphrase: {len(paraphrased)}")
        print("\n".join(paraphrased))
    for category, lines in sorted(failed.items()) if failures else ():
        print(f"\n{category}: {len(lines)} failed")
        print("\n".join(lines[:failures]))


if __name__ == "__main__":
    sys.exit(main())
