"""Declared settings: one declaration per key carries its default, check, unit and meaning; the config's defaults,
its validation and docs/settings.md all come from it."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest
from paths import ROOT

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.model import DriveSpec, InhibitionSpec, StdpRule, SynapseSpec, TimingSpec
from dmsnn.model.from_config import build_spec
from dmsnn.params import number, param, params_of
from dmsnn.settings import SECTIONS, defaults, section
from dmsnn.settings_reference import reference

REFERENCE = ROOT / "docs" / "settings.md"
KEYS = [(name, key) for name, cls in SECTIONS.items() for key in params_of(cls)]


def test_docs_settings_md_is_the_reference_of_the_declarations() -> None:
    """docs/settings.md is what `dmsnn config --reference` writes today (rewrite it when a declaration changes)."""
    assert REFERENCE.read_text() == reference()


def test_every_key_says_what_it_means_and_allows() -> None:
    for name, key in KEYS:
        p = params_of(SECTIONS[name])[key]
        assert p.doc, f"{name}.{key} has no meaning"
        assert p.check.allowed, f"{name}.{key} does not say what it allows"


def test_the_default_config_is_the_declared_defaults_and_validates() -> None:
    cfg = load_config(None)
    for name, key in KEYS:
        node = cfg
        for part in name.split("."):
            node = node[part]
        p = params_of(SECTIONS[name])[key]
        # network.layout's "auto" stands for a layout on the config's arm: the paper's on the paper's arm
        expected = "separate" if (name, key) == ("network", "layout") else p.check(key, p.default)
        assert node[key] == expected, f"{name}.{key}"
    assert set(cfg) == set(defaults()) and cfg["robot"] == defaults()["robot"]


@pytest.mark.parametrize(("name", "key"), KEYS, ids=[f"{n}.{k}" for n, k in KEYS])
def test_a_value_of_the_wrong_kind_is_refused_naming_the_key(name: str, key: str) -> None:
    """No declared check takes a made-up word: each refuses it with a ConfigError that names the dotted key."""
    with pytest.raises(ConfigError, match=f"{name}.{key}".replace(".", r"\.")):
        load_config(None, [f'{name}.{key}="no-such-value"'])


def test_the_network_description_classes_default_to_the_declared_values() -> None:
    """The spec built from the default config holds the classes' own defaults: the declaration is the one place."""
    cfg = load_config(None)
    spec = build_spec(cfg, {"theta1": [0, 1], "theta2": [0, 1], "xdot1": [-1, 1], "xdot2": [-1, 1],
                            "thetadot1": [-1, 1], "thetadot2": [-1, 1]}, 2, 2)  # fmt: skip
    assert (spec.stdp, spec.synapses, spec.drive, spec.timing, spec.inhibition) == (
        StdpRule(),
        SynapseSpec(),
        DriveSpec(),
        TimingSpec(),
        InhibitionSpec(),
    )


def test_a_section_is_its_typed_object() -> None:
    cfg = load_config("ur3-spatial", ["servo.targets=7"])
    servo = section(cfg, "servo")
    assert type(servo).__name__ == "Servo" and servo.targets == 7 and servo.success_mm == cfg["servo"]["success_mm"]
    assert section(cfg, "network.stdp") == StdpRule(**cfg["network"]["stdp"])
    with pytest.raises(dataclasses.FrozenInstanceError):
        servo.targets = 8  # type: ignore[misc]


def test_a_declaration_whose_default_fails_its_own_check_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"default must be a number in \[0\.0, 1\.0\], got 2\.0"):

        @dataclasses.dataclass(frozen=True)
        class Broken:
            x: float = param(2.0, number(0.0, 1.0), "", "a fraction")


def test_config_reference_prints_the_reference(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "--reference"]) == 0
    assert capsys.readouterr().out == reference()
    assert main(["config", "planar2dof", "--reference"]) == 2
    assert "give no CONFIG" in capsys.readouterr().err


def test_a_closed_stdout_ends_the_command_quietly() -> None:
    """``dmsnn config | head``: the reader leaves early; dmsnn stops with no error message (exit 141, SIGPIPE's)."""
    code = "import sys; from dmsnn.cli import main; sys.exit(main(['config', '--reference']))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait() == 141 and err == b""
