"""PhotoBench-Sim's missions: drawn from data/benchmarks/photobench.yaml and a seed.

A mission is a scene family (a scene file) whose layout is redrawn across its support,
changed as its category asks (clutter, an occluder between the capture arc and the
subject, the subject at a table's edge or before a wall), and an instruction: one meaning
of the definitions, said in one of its phrasings, about the objects it names. Its checks
(the meaning's, with the names filled in) are judged on the ground truth.

Mission i is drawn from numpy's default_rng([seed, i]) alone, so `--missions 20` is the
first 20 of the 200 and every machine draws the same ones. Layouts are new draws, not
jitters: positions are uniform over the table (or the floor around the capture's focus)
and yaws over the full turn, with objects kept apart by their footprint circles. Frames
as in DESIGN.md §3 (world z up, yaws counter-clockwise seen from above).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from photoagent.bench.instruction_cases import load_cases
from photoagent.errors import InputError
from photoagent.sim.scene import ObjectSpec, SceneSpec, load_scene

SUITE = Path(__file__).resolve().parents[2] / "data" / "benchmarks" / "photobench.yaml"
_NAMES = ("A", "B", "C")
_UNNAMED = {"debris", "contents"}  # never what an instruction is about
_TABLE_MARGIN = 0.03  # m between a footprint and the table's edge
_ROBOT_CLEARANCE = 0.6  # m kept free around the arm's base on the floor
OBJECT = "object"  # the kind of a subject the definitions' kinds do not list
# a determiner before the subject, perhaps with words between ("the whole {A}", "a
# lonely old {A}")
_ARTICLES = re.compile(r"(?:\b(?:the|a|an|my|your|our|this|that)|'s)\s+(?:\w+\s+){0,3}$",
                       re.IGNORECASE)


@dataclass(frozen=True)
class Mission:
    id: str  # pb-000
    category: str
    family: str  # the scene file redrawn
    meaning: str  # a key of the definitions' meanings
    instruction: str
    names: dict[str, str]  # A, B, C -> the labels the instruction names
    checks: list[list[str]]  # [kind, label(, label or region)], judged on the truth
    scene: SceneSpec
    kind: str = OBJECT  # what A is (the definitions' kinds): its phrasing was for that
    mood: bool = False  # a mood's meaning: reported apart from the headline

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "category": self.category, "family": self.family,
                "meaning": self.meaning, "instruction": self.instruction,
                "names": self.names, "checks": self.checks, "kind": self.kind,
                "mood": self.mood}


def load_suite(path: Path = SUITE) -> dict[str, Any]:
    """The suite's definitions, checked enough that a typo names its field."""
    try:
        defs = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: suite definitions not found") from None
    for field in ("seed", "missions", "categories", "meanings", "regions", "clutter"):
        if field not in defs:
            raise InputError(f"{path}: missing field '{field}'")
    for name, category in defs["categories"].items():
        for meaning in category.get("meanings", []):
            if meaning not in defs["meanings"]:
                raise InputError(f"{path}: categories.{name}.meanings: unknown meaning "
                                 f"{meaning!r}; expected one of {', '.join(defs['meanings'])}")
    for name, meaning in defs["meanings"].items():
        for field in ("checks", "say"):
            if not meaning.get(field):
                raise InputError(f"{path}: meanings.{name}: missing field '{field}'")
    if defs.get("phrasings_from"):
        _add_phrasings(defs, path.parent / defs["phrasings_from"])
    return defs


# A case about a person or animal says "his face", "her gown": with another object as {A}
# the pronoun would name nothing in the scene.
_GENDERED = re.compile(r"\b(he|she|him|his|her|hers)\b", re.IGNORECASE)


def kind_of(defs: dict[str, Any], name: str) -> str:
    """The kind (a key of the definitions' `kinds`) a subject's name is listed under, or
    OBJECT."""
    return next((k for k, names in defs.get("kinds", {}).items() if name.lower() in names),
                OBJECT)


def _add_phrasings(defs: dict[str, Any], cases_path: Path) -> None:
    """Each meaning with an `expect` also says what the evaluation set's instructions say
    (issue 21): a case asserting its subject and exactly one of the meaning's `expect`
    alternatives, with its subject's words (found whole in its text) as {A}, "the {A}"
    where the case named it with no article ("a portrait of grandma"); a phrasing it
    already has or one with a gendered pronoun is left out. Each keeps the kind of its
    case's subject in the meaning's `kind_of` {phrasing: kind}: it is said only of a
    subject of that kind."""
    try:
        cases = load_cases(cases_path)
    except (FileNotFoundError, ValueError) as e:
        raise InputError(f"phrasings_from: {e}") from None
    for meaning in defs["meanings"].values():
        alternatives = meaning.get("expect", [])
        for case in cases:
            expect = dict(case["expect"])
            subject = expect.pop("subject", None)
            at = re.search(rf"\b{re.escape(subject)}\b", case["text"], re.IGNORECASE) \
                if isinstance(subject, str) else None
            if not at or expect not in alternatives or _GENDERED.search(case["text"]):
                continue
            text = case["text"].replace("{", "{{").replace("}", "}}")
            before, after = text[:at.start()], text[at.end():]
            if not _ARTICLES.search(before):
                before += "the "
            phrasing = f"{before}{{A}}{after}"
            if phrasing not in meaning["say"]:
                meaning["say"].append(phrasing)
                meaning.setdefault("kind_of", {})[phrasing] = kind_of(defs, subject)


def draw_missions(defs: dict[str, Any], count: int | None = None) -> list[Mission]:
    """The first `count` missions (all the definitions' `missions` by default)."""
    total = int(defs["missions"])
    return [draw_mission(defs, i) for i in range(total if count is None else min(count, total))]


def draw_mission(defs: dict[str, Any], index: int) -> Mission:
    rng = np.random.default_rng([int(defs["seed"]), index])
    categories = list(defs["categories"])
    category = categories[index % len(categories)]
    c = defs["categories"][category]
    family = str(rng.choice(c["families"]))
    base = load_scene(family)
    for _ in range(20):  # a draw with too few nameable objects is drawn again
        scene = _redraw(base, rng, c, defs["clutter"])
        mission = _instruct(defs, c, scene, rng)
        if mission is not None:
            break
    else:
        raise InputError(f"photobench mission {index}: {family} gave no layout that fits "
                         f"any meaning of category {category!r}")
    meaning, instruction, names, checks, kind = mission
    mission_id = f"pb-{index:03d}"
    scene = scene.model_copy(update={"name": mission_id, "instruction": instruction,
                                     "subject": names["A"], "seed": 0})
    return Mission(mission_id, category, family, meaning, instruction, names, checks, scene,
                   kind, bool(defs["meanings"][meaning].get("mood")))


def write_mission(mission: Mission, folder: Path) -> Path:
    """The mission's scene file (a scene YAML, `photoagent run --scene` reads it) and its
    definition beside it (<id>.json); the scene file's path."""
    from photoagent.rundir import atomic_write_text

    folder.mkdir(parents=True, exist_ok=True)
    scene_file = folder / f"{mission.id}.yaml"
    atomic_write_text(scene_file, yaml.safe_dump(mission.scene.model_dump(mode="json"),
                                                 sort_keys=False))
    atomic_write_text(folder / f"{mission.id}.json",
                      json.dumps({**mission.to_json(), "scene": str(scene_file)}, indent=1))
    return scene_file


# ------------------------------------------------------------------------ instructions


def _instruct(defs: dict[str, Any], category: dict[str, Any], scene: SceneSpec,
              rng: np.random.Generator
              ) -> tuple[str, str, dict[str, str], list[list[str]], str] | None:
    """A meaning the scene allows, its phrasing (one written for a subject of A's kind),
    its checks and A's kind; None if none fits."""
    labels = [o.label for o in scene.objects]
    fixed = {o.label for o in scene.objects if not o.jitter}  # furniture, walls, boards
    nameable = [lb for lb in dict.fromkeys(labels) if labels.count(lb) == 1
                and lb not in _UNNAMED and lb not in fixed]
    facing = {o.label for o in scene.objects if o.front_deg is not None}
    first = scene.subject if scene.subject in nameable else None
    fits = []
    for name in category["meanings"]:
        meaning = defs["meanings"][name]
        wanted = int(meaning.get("objects", 1))
        subjects = [first] if first else nameable[:1]
        if meaning.get("facing"):
            subjects = [s for s in subjects if s in facing] or sorted(facing & set(nameable))[:1]
        if subjects and len(nameable) >= wanted:
            fits.append((name, subjects[0]))
    if not fits:
        return None
    name, subject = fits[int(rng.integers(len(fits)))]
    meaning = defs["meanings"][name]
    others = [lb for lb in nameable if lb != subject]
    order = rng.permutation(len(others))
    names = dict(zip(_NAMES, [subject, *(others[i] for i in order)], strict=False))
    names = {k: names[k] for k in _NAMES[:int(meaning.get("objects", 1))]}
    figure = any(o.label == subject and o.shape == "humanoid" for o in scene.objects)
    regions = [r for r in defs["regions"]
               if not (figure and r in meaning.get("not_for_figures", []))]
    region = str(rng.choice(regions))
    said = {**names, "R": str(rng.choice(defs["regions"][region]))}
    kind = "person" if figure else kind_of(defs, subject)
    fitting = [p for p in meaning["say"] if meaning.get("kind_of", {}).get(p, kind) == kind]
    phrasing = str(rng.choice(fitting))
    instruction = phrasing.format(**said)
    checks = [[c[0], *(names.get(a, region if a == "R" else a) for a in c[1:])]
              for c in meaning["checks"]]
    return name, instruction[0].upper() + instruction[1:], names, checks, kind


# ---------------------------------------------------------------------------- layouts


def _redraw(base: SceneSpec, rng: np.random.Generator, category: dict[str, Any],
            clutter: list[str]) -> SceneSpec:
    """The family's objects placed anew (their attachments moved with them), and the
    category's additions: clutter to its object count, an occluder, a wall or an edge."""
    from photoagent.sim.synthetic import BY_NAME

    objects = list(base.objects)
    hosts = [o for o in objects if _top_level(o)]
    movable = [o for o in hosts if o.jitter]
    fixed = [o for o in hosts if not o.jitter]
    subject = next((o for o in movable if o.label == base.subject), movable[0])
    on_table = base.support.kind == "table"
    if "objects" in category:  # clutter up to a drawn count of movable objects
        lo, hi = category["objects"]
        want = int(rng.integers(lo, hi + 1)) - len(movable)
        present = {o.label for o in objects}
        kinds = [k for k in clutter if k not in present
                 and (on_table or k in ("ball", "toy robot", "crate", "bucket", "book"))]
        for name in rng.permutation(kinds)[:max(want, 0)]:
            fields = BY_NAME[str(name)].draw(rng)
            movable.append(ObjectSpec(label=str(name), position=[0.0, 0.0], **fields))
    placed: list[tuple[np.ndarray, float]] = []  # footprint circles: centre, radius
    furniture = [_box(o) for o in fixed]  # what stays where the scene has it: xy boxes
    robot_xy = np.array(base.robot.base[:2])
    focus_xy = np.array(base.capture.focus[:2])
    new: dict[int, ObjectSpec] = {}  # id(old spec) -> its redrawn spec
    added: list[ObjectSpec] = []

    def free(xy: np.ndarray, r: float) -> bool:
        if on_table:
            half = np.array(base.support.size) / 2 - r - _TABLE_MARGIN
            if np.any(np.abs(xy) > half):
                return False
        elif np.linalg.norm(xy - robot_xy) < r + _ROBOT_CLEARANCE:
            return False
        return (all(np.linalg.norm(xy - p) > r + q + 0.01 for p, q in placed)
                and all(np.linalg.norm(xy - np.clip(xy, lo, hi)) > r + 0.01
                        for lo, hi in furniture))

    def area(spread: float) -> tuple[np.ndarray, np.ndarray]:
        if on_table:
            half = np.array(base.support.size) / 2
            return -half, half
        return focus_xy - spread, focus_xy + spread

    def place(o: ObjectSpec, spread: float, at: np.ndarray | None = None) -> bool:
        r = _footprint(o)
        lo, hi = area(spread)
        for _ in range(60):
            xy = at if at is not None else rng.uniform(lo, hi)
            if free(xy, r):
                yaw = float(rng.uniform(-180, 180))
                new[id(o)] = o.model_copy(update={"position": np.round(xy, 3).tolist(),
                                                  "yaw_deg": round(yaw, 1)})
                placed.append((xy, r))
                return True
            if at is not None:
                return False
        return False

    r_subject = _footprint(subject)
    if category.get("edge") and on_table:
        half = np.array(base.support.size) / 2
        axis, side = int(rng.integers(2)), float(rng.choice([-1.0, 1.0]))
        xy = rng.uniform(-half + r_subject + 0.05, half - r_subject - 0.05)
        xy[axis] = side * (half[axis] - r_subject - _TABLE_MARGIN - 0.005)
        if not place(subject, 0.0, xy):
            place(subject, 0.3)
    elif not place(subject, 0.25 if not on_table else 0.0):
        new[id(subject)] = subject.model_copy(  # where the scene has it, turned anew
            update={"yaw_deg": round(float(rng.uniform(-180, 180)), 1)})
        placed.append((np.array(subject.position[:2]), r_subject))
    s_xy = np.array(new[id(subject)].position) if id(subject) in new else np.array(
        subject.position[:2])
    height = _height(subject)
    if category.get("edge") and not on_table:  # a wall just behind the subject
        away = s_xy - robot_xy
        for _ in range(20):  # turned about the subject until it stands clear of the rest
            angle = math.atan2(away[1], away[0]) + float(rng.uniform(-1.0, 1.0))
            gap = r_subject + float(rng.uniform(0.08, 0.25))
            xy = s_xy + gap * np.array([math.cos(angle), math.sin(angle)])
            wall = ObjectSpec(label="wall", shape="block", jitter=False,
                              params={"size": [0.06, max(1.2, 3 * r_subject),
                                               max(1.0, 1.3 * height)]},
                              position=np.round(xy, 3).tolist(),
                              yaw_deg=round(math.degrees(angle), 1))
            lo, hi = _box(wall)
            apart = all(np.any(lo > f_hi + 0.01) or np.any(hi < f_lo - 0.01)
                        for f_lo, f_hi in furniture)
            if apart and np.linalg.norm(robot_xy - np.clip(robot_xy, lo, hi)) > _ROBOT_CLEARANCE:
                added.append(wall.model_copy(update={"color": _grey(rng)}))
                furniture.append((lo, hi))  # what is placed later keeps clear of it
                break
    if category.get("occluder"):  # a board between the capture arc's middle and the subject
        el, az = math.radians(base.capture.elevation_deg), math.radians(base.capture.azimuth_deg)
        eye = np.array(base.capture.focus) + base.capture.radius * np.array(
            [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        towards = eye[:2] - s_xy
        towards /= np.linalg.norm(towards)
        gap = r_subject + float(rng.uniform(0.05, 0.12) if on_table else rng.uniform(0.2, 0.4))
        xy = s_xy + gap * towards
        board = ObjectSpec(
            label="board", shape="block", jitter=False,
            params={"size": [0.03, round(2 * r_subject * float(rng.uniform(0.9, 1.4)), 3),
                             round(height * float(rng.uniform(0.6, 1.0)), 3)]},
            position=np.round(xy, 3).tolist(),
            yaw_deg=round(math.degrees(math.atan2(towards[1], towards[0])), 1),
            color=_grey(rng))
        added.append(board)
        placed.append((xy, 0.5 * board.params["size"][1]))
    for o in movable:
        if o is not subject:
            place(o, 0.9)
    out: list[ObjectSpec] = []
    for o in objects:
        if id(o) in new:
            out.append(new[id(o)])
        elif _top_level(o):
            if o.jitter:
                continue  # no free spot: left out
            out.append(o)
        else:  # attached: moved and turned with its host
            host = _host(o, objects)
            moved = new.get(id(host))
            if moved is None:
                if host.jitter:
                    continue
                out.append(o)
                continue
            out.append(_carried(o, host, moved))
    out += [new[id(o)] for o in movable if id(o) in new and all(o is not p for p in objects)]
    return base.model_copy(update={"objects": out + added})


def _top_level(o: ObjectSpec) -> bool:
    return o.rests_on is None and len(o.position) == 2


def _host(o: ObjectSpec, objects: list[ObjectSpec]) -> ObjectSpec:
    """What an attached object moves with: what it rests on, else (one held in the air)
    the nearest object on the support."""
    if o.rests_on is not None:
        host = next(h for h in objects if h.label == o.rests_on)
        return host if _top_level(host) else _host(host, objects)
    xy = np.array(o.position[:2])
    return min((h for h in objects if _top_level(h)),
               key=lambda h: float(np.linalg.norm(np.array(h.position[:2]) - xy)))


def _carried(o: ObjectSpec, host: ObjectSpec, moved: ObjectSpec) -> ObjectSpec:
    turn = math.radians(moved.yaw_deg - host.yaw_deg)
    c, s = math.cos(turn), math.sin(turn)
    d = np.array(o.position[:2]) - np.array(host.position[:2])
    xy = np.array(moved.position[:2]) + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
    return o.model_copy(update={"position": [*np.round(xy, 3).tolist(), *o.position[2:]],
                                "yaw_deg": round(o.yaw_deg + math.degrees(turn), 1)})


def _grey(rng: np.random.Generator) -> list[float]:
    return [round(float(rng.uniform(0.35, 0.8)), 3)] * 3


def _probe_scene(spec: ObjectSpec) -> SceneSpec:
    return SceneSpec(name="probe", subject=spec.label, objects=[spec],
                     support={"kind": "floor", "room": None}, robot={"base": [5.0, 5.0, 0.0]},
                     capture={"focus": [0.0, 0.0, 0.0], "radius": 1.0})


@cache
def _extent(spec_json: str) -> np.ndarray:
    """[3] the size of one object's box, measured in pybullet at the spec's yaw."""
    from photoagent.sim.world import SimWorld

    with SimWorld(_probe_scene(ObjectSpec.model_validate_json(spec_json))) as world:
        return world.objects[0].extent


def _alone(o: ObjectSpec, yaw_deg: float) -> str:
    return o.model_copy(update={"position": [0.0, 0.0], "yaw_deg": yaw_deg, "rests_on": None,
                                "color": None}).model_dump_json()


def _footprint(o: ObjectSpec) -> float:
    """The radius of a circle about its centre that holds its footprint at every yaw."""
    extent = _extent(_alone(o, 0.0))
    return 0.5 * float(math.hypot(extent[0], extent[1]))


def _height(o: ObjectSpec) -> float:
    return float(_extent(_alone(o, 0.0))[2])


def _box(o: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """The xy box (lo, hi) [2] of an object left where the scene puts it."""
    half = _extent(_alone(o, o.yaw_deg))[:2] / 2
    xy = np.array(o.position[:2])
    return xy - half, xy + half
