"""Layers import only downward (README.md, Layout). Every module under photoagent/ and
stages/ is parsed and each of its imports, at the top or inside a function, is checked
against LAYERS; a failure names the file, the line and the import."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from photoagent.code_digest import PACKAGES, ROOT, imports_written, module_files

# Bottom first (README.md numbers them from 1, as the messages do). A unit is a top-level
# module or a sub-package of photoagent/ or stages/ (a package itself is its __init__.py).
# A unit imports its own modules and units of lower layers, nothing else: the units of
# one layer are independent of each other.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("photoagent", "photoagent.errors", "photoagent.geometry", "photoagent.config_schema",
     "photoagent.progress", "photoagent.vocabulary", "photoagent.code_digest"),
    ("photoagent.config", "photoagent.images", "photoagent.handeye", "photoagent.depth_filter",
     "photoagent.stagelog", "photoagent.memo"),
    # The world model, the simulated world (a stand-in for hardware, and the judge of sim
    # runs: it shares no definitions with perception or the planner), camera sources,
    # perception.
    ("photoagent.world", "photoagent.sim", "photoagent.sources", "photoagent.perception"),
    ("photoagent.robots",),
    # The run-directory contract: nothing below it knows the run directory.
    ("photoagent.rundir",),
    ("photoagent.artifacts",),
    ("photoagent.reasoning", "photoagent.views", "photoagent.report", "photoagent.training"),
    ("photoagent.bench", "photoagent.viewer"),
    ("stages", "stages.registry", "stages.guard"),
    # "stages.*": every stage module (the registry finds them by name, never imports them).
    ("stages.tools", "stages.*"),
    ("stages.cli",),
)


@dataclass(frozen=True)
class Import:
    file: Path  # relative to the repository root
    line: int
    importer: str  # the importing module's unit
    imported: str  # the imported module's unit
    written: str  # the imported module as resolved, e.g. photoagent.reasoning.lexicon

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: imports {self.written}"


def unit_of(module: str) -> str:
    return ".".join(module.split(".")[:2])


def imports_in(module: str, path: Path) -> Iterator[Import]:
    """The imports of our own modules in one file, wherever in the file they are."""
    for line, target in imports_written(module, path):
        if target.split(".")[0] in PACKAGES:
            yield Import(path.relative_to(ROOT), line, unit_of(module), unit_of(target), target)


def all_imports() -> list[Import]:
    return [i for module, path in module_files().items() for i in imports_in(module, path)]


def layer_of(unit: str) -> int | None:
    for index, layer in enumerate(LAYERS):
        if unit in layer:
            return index
    wildcard = f"{unit.split('.')[0]}.*"
    return next((index for index, layer in enumerate(LAYERS) if wildcard in layer), None)


def test_every_unit_has_a_layer():
    units = {unit_of(module) for module in module_files()}
    unplaced = sorted(u for u in units if layer_of(u) is None)
    assert not unplaced, f"add these to LAYERS in {Path(__file__).name}: {unplaced}"
    named = {u for layer in LAYERS for u in layer if not u.endswith(".*")}
    assert not named - units, f"LAYERS names units that do not exist: {sorted(named - units)}"


def test_units_import_only_from_lower_layers():
    breaches = []
    for i in all_imports():
        if i.importer == i.imported:
            continue
        mine, theirs = layer_of(i.importer), layer_of(i.imported)
        if mine is None or theirs is None:
            continue  # test_every_unit_has_a_layer names it
        if theirs >= mine:
            where = "the same layer" if theirs == mine else "a higher layer"
            breaches.append(f"{i}: {i.importer} (layer {mine + 1}) may not import "
                            f"{i.imported}, in {where} ({theirs + 1})")
    assert not breaches, "\n".join(breaches)


def test_no_cycle_between_units():
    edges: dict[str, dict[str, Import]] = {}
    for i in all_imports():
        if i.importer != i.imported:
            edges.setdefault(i.importer, {}).setdefault(i.imported, i)
    done: set[str] = set()

    def cycle_from(unit: str, path: list[str]) -> list[str] | None:
        if unit in path:
            return path[path.index(unit):] + [unit]
        if unit in done:
            return None
        for imported in edges.get(unit, {}):
            if found := cycle_from(imported, path + [unit]):
                return found
        done.add(unit)
        return None

    for unit in sorted(edges):
        if cycle := cycle_from(unit, []):
            steps = [str(edges[a][b]) for a, b in itertools.pairwise(cycle)]
            raise AssertionError(f"import cycle {' -> '.join(cycle)}:\n" + "\n".join(steps))


MAX_LINES = 450  # a module reads in one sitting


def test_no_module_is_longer_than_a_sitting():
    long = {str(path.relative_to(ROOT)): n for path in module_files().values()
            if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long, f"split these along their own sections (at most {MAX_LINES} lines): {long}"
