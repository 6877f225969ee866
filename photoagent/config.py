"""YAML configuration with dotted overrides.

The effective configuration is built in one order, later layers winning:
configs/default.yaml, then `--config FILE`, then the run's `run.yaml` overrides, then
`-o section.key=value` options. Overrides may only name keys that exist in the defaults, so
a typo is an error instead of a silently ignored setting.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from photoagent.errors import InputError

DEFAULT_CONFIG = Path(__file__).resolve().parent.parent / "configs" / "default.yaml"


def load_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping, with an error that names the file when it is not one."""
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except yaml.YAMLError as e:
        raise InputError(f"{path}: not valid YAML ({e.__class__.__name__}: {e})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def merge(base: dict[str, Any], layer: dict[str, Any], source: str, prefix: str = "") -> dict:
    """Deep-merge `layer` into a copy of `base`; every key of `layer` must exist in `base`."""
    merged = copy.deepcopy(base)
    for key, value in layer.items():
        dotted = f"{prefix}{key}"
        if key not in merged:
            known = ", ".join(sorted(map(str, merged))) or "none"
            raise InputError(f"{source}: unknown config key '{dotted}' (known here: {known})")
        if isinstance(merged[key], dict) and isinstance(value, dict):
            merged[key] = merge(merged[key], value, source, f"{dotted}.")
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
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        raise InputError(f"override '{text}': the value is not valid YAML") from None
    nested: dict[str, Any] = {}
    node = nested
    parts = key.strip().split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return nested


def load_config(
    config_file: Path | None = None,
    run_overrides: list[str] | None = None,
    cli_overrides: list[str] | None = None,
) -> dict[str, Any]:
    """The effective configuration (see the module docstring for the order of layers)."""
    config = load_yaml(DEFAULT_CONFIG)
    if config_file is not None:
        config = merge(config, load_yaml(config_file), str(config_file))
    for source, overrides in (("run.yaml overrides", run_overrides), ("-o", cli_overrides)):
        for text in overrides or []:
            config = merge(config, parse_override(text), f"{source} '{text}'")
    return config
