"""Configuration layers and dotted overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

from photoagent.config import as_overrides, load_config, parse_override
from photoagent.errors import InputError


def test_defaults_carry_the_papers_reflection_settings():
    reflect = load_config()["reflect"]
    assert (reflect["K"], reflect["epsilon"], reflect["delta_theta_deg"]) == (3, 0.2, 8.0)


def test_layers_apply_in_order_and_values_parse_as_yaml(tmp_path):
    overlay = tmp_path / "fast.yaml"
    overlay.write_text("reflect:\n  K: 5\n  epsilon: 0.5\n")
    config = load_config(overlay, ["reflect.K=7"], ["reflect.K=9", "solve.servo.max_updates=4"])
    assert config["reflect"]["K"] == 9 and config["reflect"]["epsilon"] == 0.5
    assert config["solve"]["servo"]["max_updates"] == 4


def test_an_overlay_as_overrides_is_the_same_configuration(tmp_path):
    """bench hands --config on to its runs as overrides: the same configuration."""
    overlay = tmp_path / "preset.yaml"
    overlay.write_text("reconstruct:\n  max_side: 160\n  lr: {means: 1.0e-4}\n"
                       "run:\n  instruction: 'Centre it: now'\n"
                       "capture:\n  replace_azimuth_deg: [4.0, 8.0]\n")
    assert load_config(cli_overrides=as_overrides(overlay)) == load_config(overlay)
    quick = Path(__file__).resolve().parents[1] / "configs" / "quick.yaml"
    assert load_config(quick)["reconstruct"]["max_side"] < load_config()["reconstruct"][
        "max_side"]


def test_unknown_key_is_an_error_that_names_it_and_the_known_ones():
    with pytest.raises(InputError, match=r"unknown config key 'reflect\.kk' \(known here: .*K"):
        load_config(cli_overrides=["reflect.kk=3"])


def test_bad_override_and_bad_file_are_named(tmp_path):
    with pytest.raises(InputError, match="expected key.sub=value"):
        parse_override("reflect.K")
    bad = tmp_path / "bad.yaml"
    bad.write_text("- a list\n")
    with pytest.raises(InputError, match=f"{bad}: expected a mapping"):
        load_config(bad)
    with pytest.raises(InputError, match="is a section"):
        load_config(cli_overrides=["solve.servo=3"])
