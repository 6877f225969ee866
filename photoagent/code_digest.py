"""The digest of the code a stage runs, so that an artifact made by other code is stale
(as Make and DVC track the code a step runs).

A module's code is its own source and that of every module of this project it imports,
transitively, wherever in the file the import is (imports inside functions count: the
stages import lazily), with the packages those modules live in (their __init__.py run
first). Only Python sources count: a compiled kernel is rebuilt from its source by
`make install`, and a model or data file a stage reads is an input or a config value.
"""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("photoagent", "stages")


@functools.cache
def module_files() -> dict[str, Path]:
    """Every module of PACKAGES by dotted name (a package by its own name)."""
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def source_of(module: str) -> Path:
    """The source file of `module`: one of ours, else wherever Python finds it (a stage
    defined in a test)."""
    import importlib.util

    path = module_files().get(module)
    if path is None:
        spec = importlib.util.find_spec(module)
        if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
            raise ValueError(f"code_digest: no Python source for module {module!r}")
        path = Path(spec.origin)
    return path


def imports_written(module: str, path: Path) -> list[tuple[int, str]]:
    """Each import in `module`'s source `path`, wherever in the file it is, as (line, the
    module or name it imports, relative imports resolved): `from photoagent.world import
    model` gives photoagent.world.model where that is a module of ours, else
    photoagent.world."""
    modules = module_files()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: `level - 1` packages above this module's package
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                       for a in node.names]
        else:
            continue
        found += [(node.lineno, target) for target in dict.fromkeys(targets)]
    return found


@functools.cache
def imported_by(module: str) -> frozenset[str]:
    """The modules of this project that `module` imports directly, and its packages."""
    modules = module_files()
    found = {".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 1)}
    for _, target in imports_written(module, source_of(module)):
        while target and target not in modules:  # a name inside a module: the module
            target = target.rpartition(".")[0]
        if target:
            found.add(target)
    return frozenset(found & modules.keys())


def closure(module: str) -> list[str]:
    """`module` and every module of ours it imports, transitively, sorted."""
    seen, todo = set(), [module]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(imported_by(name) - seen)
    return sorted(seen)


@functools.cache
def code_digest(module: str) -> str:
    """sha256 over the sources of `closure(module)` (each module's name and its file's
    bytes, in name order)."""
    digest = hashlib.sha256()
    for name in closure(module):
        digest.update(name.encode() + b"\0" + source_of(name).read_bytes() + b"\0")
    return digest.hexdigest()


def package_digest(package: str) -> str:
    """sha256 over the code digests of every module of `package` ("stages": the whole
    agent as the pipeline runs it), one digest for a benchmark's runs."""
    digest = hashlib.sha256()
    for name in sorted(module_files()):
        if name == package or name.startswith(f"{package}."):
            digest.update(code_digest(name).encode())
    return digest.hexdigest()
