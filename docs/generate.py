"""Write the documentation's reference pages from the code, so that they cannot drift:
the command line (the typer app), the configuration (photoagent/config_schema/'s types
and ranges, configs/default.yaml's values and comments), the artifacts (the pydantic
schemas of photoagent/artifacts.py) and the perception model's card (its README).
tests/test_docs.py fails when a page is out of date.

    python docs/generate.py            # rewrites docs/pages/reference/*.md
"""

from __future__ import annotations

import json
import re
import sys
import typing
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import click  # noqa: E402
import typer.main  # noqa: E402
import yaml  # noqa: E402
from pydantic import BaseModel  # noqa: E402

from photoagent.artifacts import PIPELINE_ARTIFACTS  # noqa: E402
from photoagent.config import DEFAULT_CONFIG  # noqa: E402
from photoagent.config_schema import ConfigSchema  # noqa: E402
from photoagent.rundir import Artifact  # noqa: E402
from stages.cli import app  # noqa: E402
from stages.registry import get_stage  # noqa: E402

REFERENCE = ROOT / "docs" / "pages" / "reference"
STAMP = "<!-- written by docs/generate.py from the code: do not edit by hand -->\n\n"


def cli_page() -> str:
    """Every command of `photoagent`, its help, arguments and options."""
    root = typer.main.get_command(app)
    parts = [STAMP, "# Command line\n\n",
             "Every command prints one line per error and exits with the code of the error's "
             "kind (see [Design](../design.md#exit-codes)).\n\n"]

    def command(cmd: click.Command, path: list[str]) -> None:
        ctx = click.Context(cmd, info_name=path[-1])
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                command(sub, [*path, name])
            return
        parts.append(f"## `{' '.join(path)}`\n\n{_clean(cmd.help or '')}\n\n")
        rows = []
        for p in cmd.get_params(ctx):
            if p.name == "help":
                continue
            option = p.param_type_name == "option"
            names = ", ".join(f"`{o}`" for o in p.opts) if option else f"`{p.name.upper()}`"
            default = f"`{p.default}`" if option and p.default not in (None, False, ()) else ""
            rows.append(f"| {names} | {_cell(getattr(p, 'help', None) or '')} | {default} |")
        if rows:
            parts.append("| argument or option | what it does | default |\n| --- | --- | --- |\n"
                         + "\n".join(rows) + "\n\n")

    for name, cmd in root.commands.items():
        command(cmd, ["photoagent", name])
    return "".join(parts).rstrip() + "\n"


def config_page() -> str:
    """Every configuration key: its type and range from the schema, its default and the
    comment beside it from configs/default.yaml."""
    defaults = yaml.safe_load(DEFAULT_CONFIG.read_text())
    comments = _yaml_comments(DEFAULT_CONFIG.read_text())
    parts = [STAMP, "# Configuration\n\n",
             "Every key of `configs/default.yaml`, with the type and range "
             "`photoagent/config_schema/` accepts. Set one with `-o section.key=value` on any "
             "command, with `--config FILE`, or in run.yaml's `overrides`.\n\n"]
    for name, field in ConfigSchema.model_fields.items():
        section = field.alias or name
        parts.append(f"## `{section}`\n\n| key | type and range | default | note |\n"
                     "| --- | --- | --- | --- |\n")
        for key, annotation, metadata in _leaves(field.annotation, [section]):
            value = defaults
            for k in key:
                value = value[k]
            parts.append(f"| `{'.'.join(key)}` | {_cell(_type_text(annotation, metadata))} | "
                         f"`{_cell(json.dumps(value))}` | "
                         f"{_cell(comments.get('.'.join(key), ''))} |\n")
        parts.append("\n")
    return "".join(parts).rstrip() + "\n"


def artifacts_page() -> str:
    """Each stage's artifact: its file, schema version and fields, with the types of the
    records they hold."""
    common = Artifact.model_fields
    parts = [STAMP, "# Artifacts\n\n",
             "Each stage writes one JSON artifact in the run directory (see "
             "[the run directory](../run-directory.md)). Besides the fields below every "
             "artifact has the common ones of photoagent/rundir.py `Artifact`, which the "
             "runner fills: the sha256 of each input and output, the stage's config, the "
             "versions, the digest of the code that made it, when it started and how long it "
             "took.\n\n" + _field_table(Artifact) + "\n"]
    records: dict[str, type[BaseModel]] = {}
    for stage, cls in PIPELINE_ARTIFACTS.items():
        parts.append(f"## {stage}: `{cls.FILE}` (`{cls.schema_name()}`)\n\n"
                     f"{get_stage(stage).summary}\n\n" + _field_table(cls, common) + "\n")
        for name, field in cls.model_fields.items():
            if name not in common:
                records.update(_records(field.annotation))
    parts.append("## Records\n\n")
    for name, model in sorted(records.items()):
        parts.append(f"### `{name}`\n\n{_clean(model.__doc__ or '')}\n\n"
                     + _field_table(model) + "\n")
    return "".join(parts).rstrip() + "\n"


def model_card_page() -> str:
    """The shipped perception model's card (data/models/perception/README.md), as it is."""
    card = ROOT / "data" / "models" / "perception" / "README.md"
    return STAMP + card.read_text().rstrip() + "\n"


def _field_table(model: type[BaseModel], leave_out: Any = ()) -> str:
    """A model's fields as a table: name (its JSON alias), type and range, default."""
    rows = [f"| `{field.alias or name}` | {_cell(_type_text(field.annotation, field.metadata))}"
            f" | {_default(field)} |\n" for name, field in model.model_fields.items()
            if name not in leave_out]
    return "| field | type | default |\n| --- | --- | --- |\n" + "".join(rows)


PAGES = {"cli.md": cli_page, "config.md": config_page, "artifacts.md": artifacts_page,
         "model-card.md": model_card_page}


def _leaves(annotation: Any, key: list[str]) -> list[tuple[list[str], Any, list[Any]]]:
    out = []
    for name, field in annotation.model_fields.items():
        if isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel):
            out += _leaves(field.annotation, [*key, field.alias or name])
        else:
            out.append(([*key, field.alias or name], field.annotation, field.metadata))
    return out


def _records(annotation: Any) -> dict[str, type[BaseModel]]:
    """The pydantic models an annotation holds, and theirs, by name."""
    found: dict[str, type[BaseModel]] = {}
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        found[annotation.__name__] = annotation
        for field in annotation.model_fields.values():
            found.update(_records(field.annotation))
    for arg in typing.get_args(annotation):
        found.update(_records(arg))
    return found


def _type_text(annotation: Any, metadata: list[Any]) -> str:
    text = re.sub(r"typing\.|photoagent\.\w+\.|<class '|'>", "", str(annotation))
    text = re.sub(r"Annotated\[(\w+), FieldInfo\([^]]*?metadata=\[([^]]*)\]\)\]", r"\1 (\2)", text)
    text = re.sub(r"Annotated\[(.*?), AfterValidator\(func=<function (\w+) at 0x[0-9a-f]+>\)\]",
                  r"\1 (checked by \2)", text)
    text = text.replace("NoneType", "None").replace("_PydanticGeneralMetadata(pattern='\\\\S')",
                                                    "not blank")
    text = re.sub(r"^Optional\[(.*)\]$", r"\1 or null", text)
    bounds = [_BOUND.sub(_bound, str(m)) for m in metadata if _BOUND.fullmatch(str(m))]
    return _BOUND.sub(_bound, text) + (f" ({', '.join(bounds)})" if bounds else "")


_BOUND = re.compile(r"(Ge|Le|Gt|Lt)\((?:ge|le|gt|lt)=([^)]*)\)")
_SIGNS = {"Ge": ">=", "Le": "<=", "Gt": ">", "Lt": "<"}


def _bound(match: re.Match) -> str:
    return f"{_SIGNS[match.group(1)]} {match.group(2)}"


def _default(field: Any) -> str:
    if field.is_required():
        return "required"
    if field.default_factory is not None:
        return f"`{field.default_factory()}`"
    return f"`{field.default!r}`"


def _yaml_comments(text: str) -> dict[str, str]:
    """The comment of each key of a block-style YAML file, by dotted key: the one on its
    line, else the comment lines right above it."""
    comments: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    above: list[str] = []
    for line in text.splitlines():
        if line.strip().startswith("#"):
            above.append(line.strip().lstrip("#").strip())
            continue
        match = re.match(r"^(\s*)([A-Za-z_][\w-]*):(.*)$", line)
        if not match:
            above = []
            continue
        indent, key, rest = len(match.group(1)), match.group(2), match.group(3)
        while stack and stack[-1][0] >= indent:
            stack.pop()
        stack.append((indent, key))
        note = rest.split("#", 1)[1].strip() if "#" in rest else " ".join(above)
        if note:
            comments[".".join(k for _, k in stack)] = note
        above = []
    return comments


def _clean(text: str) -> str:
    return re.sub(r"\n\s*\n", "\n\n", "\n".join(line.strip() for line in text.splitlines())).strip()


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def main() -> None:
    REFERENCE.mkdir(parents=True, exist_ok=True)
    for name, page in PAGES.items():
        (REFERENCE / name).write_text(page())
        print(f"wrote {REFERENCE / name}")


if __name__ == "__main__":
    main()
