"""YAML configuration with dotted overrides.

The effective configuration is built in one order, later layers winning:
configs/default.yaml, then `--config FILE`, then the run's `run.yaml` overrides, then
`-o section.key=value` options. Overrides may only name keys that exist in the defaults, so
a typo is an error instead of a silently ignored setting. The result is checked against
the declared types and ranges (photoagent/config_schema/): a bad value is refused here,
naming the layer that set it, the key, the value and what was expected.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from photoagent.config_schema import ConfigSchema
from photoagent.errors import InputError, shorten, validation_message

DEFAULT_CONFIG = Path(__file__).resolve().parent.parent / "configs" / "default.yaml"


MAX_YAML_NODES = 100_000  # values a YAML document may stand for, aliases expanded


def parse_yaml(text: str) -> Any:
    """YAML text to its value (yaml.safe_load), refused (yaml.YAMLError) when it stands
    for more than MAX_YAML_NODES values with its aliases expanded: a few lines of aliases
    of aliases can stand for billions, which any reader of the value would walk."""
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_size(node, {}) > MAX_YAML_NODES:
            raise yaml.YAMLError(f"its aliases (*name) expand to more than {MAX_YAML_NODES} "
                                 "values")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _expanded_size(node: yaml.Node, sizes: dict[int, int]) -> int:
    """How many values `node` stands for, each alias counted as often as it is used
    (`sizes`: the nodes already counted, by id)."""
    if id(node) not in sizes:
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = node.value
        else:
            children = []
        sizes[id(node)] = 1 + sum(_expanded_size(c, sizes) for c in children)
    return sizes[id(node)]


def read_yaml(path: Path) -> Any:
    """A YAML file's value; an error that names the file when it is missing, not a file,
    not UTF-8 text or not valid YAML."""
    try:
        return parse_yaml(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, expected a YAML file") from None
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not UTF-8 text (byte {e.start}), expected a YAML file"
                         ) from None
    except yaml.YAMLError as e:
        raise InputError(f"{path}: not valid YAML ({e.__class__.__name__}: "
                         f"{shorten(str(e))})") from None


def load_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping, with an error that names the file when it is not one."""
    data = read_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def merge(base: dict[str, Any], layer: dict[str, Any], source: str, prefix: str = "",
          origins: dict[str, str] | None = None) -> dict:
    """Deep-merge `layer` into a copy of `base`; every key of `layer` must exist in `base`.
    `origins` (dotted key -> source) records which layer set each value."""
    merged = copy.deepcopy(base)
    for key, value in layer.items():
        dotted = f"{prefix}{key}"
        if origins is not None:
            origins[dotted] = source
        if key not in merged:
            known = ", ".join(sorted(map(str, merged))) or "none"
            raise InputError(f"{source}: unknown config key '{dotted}' (known here: {known})")
        if isinstance(merged[key], dict) and isinstance(value, dict):
            merged[key] = merge(merged[key], value, source, f"{dotted}.", origins)
        elif isinstance(merged[key], dict) and merged[key]:
            raise InputError(f"{source}: config key '{dotted}' is a section; set its keys instead")
        else:
            merged[key] = value
    return merged


def parse_override(text: str) -> dict[str, Any]:
    """`a.b.c=value` to {"a": {"b": {"c": value}}}; the value is parsed as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise InputError(f"override '{text}': expected key.sub=value")
    try:
        value = parse_yaml(raw)
    except yaml.YAMLError:
        raise InputError(f"override '{text}': the value is not valid YAML") from None
    nested: dict[str, Any] = {}
    node = nested
    parts = key.strip().split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return nested


def as_overrides(path: Path) -> list[str]:
    """A YAML config overlay as the `-o key=value` overrides that set each of its leaves
    (for commands that hand their configuration on to other processes, as bench does)."""
    def leaves(node: dict[str, Any], prefix: str) -> list[str]:
        found = []
        for key, value in node.items():
            if isinstance(value, dict) and value:
                found += leaves(value, f"{prefix}{key}.")
            else:
                found.append(f"{prefix}{key}=" + yaml.safe_dump(value, default_flow_style=True,
                                                                width=10**9).strip()
                             .removesuffix("\n..."))
        return found

    return leaves(load_yaml(path), "")


def load_config(
    config_file: Path | None = None,
    run_overrides: list[str] | None = None,
    cli_overrides: list[str] | None = None,
) -> dict[str, Any]:
    """The effective configuration (see the module docstring for the order of layers)."""
    config = load_yaml(DEFAULT_CONFIG)
    origins: dict[str, str] = {}
    if config_file is not None:
        config = merge(config, load_yaml(config_file), str(config_file), origins=origins)
    for source, overrides in (("run.yaml overrides", run_overrides), ("-o", cli_overrides)):
        for text in overrides or []:
            config = merge(config, parse_override(text), f"{source} '{shorten(text)}'",
                           origins=origins)
    return validate_config(config, origins)


def validate_config(config: dict[str, Any], origins: dict[str, str]) -> dict[str, Any]:
    """`config` with its values checked and converted to their declared types (an integer
    given for a float becomes a float), or an InputError naming the first bad key."""
    try:
        checked = ConfigSchema.model_validate(config)
    except ValidationError as e:
        err = e.errors()[0]
        dotted = _declared_key(err["loc"])
        message = validation_message(err, f"config key '{dotted}'")
        raise InputError(f"{_origin(dotted, origins)}: {message}") from None
    return checked.model_dump(by_alias=True)


def _declared_key(loc: tuple[Any, ...]) -> str:
    """The dotted config key of a pydantic error location, list indices as `[i]`, without
    the union branch names pydantic adds ('int', 'literal[...]', 'list[...]')."""
    parts: list[str] = []
    for part in loc:
        if isinstance(part, int):
            parts[-1] += f"[{part}]"
        elif "[" in part or part in {"int", "float", "str", "bool", "function-after"}:
            continue
        else:
            parts.append(part)
    return ".".join(parts)


def _origin(dotted: str, origins: dict[str, str]) -> str:
    key = dotted.split("[", 1)[0]
    while key:
        if key in origins:
            return origins[key]
        key = key.rpartition(".")[0]
    return str(DEFAULT_CONFIG)
