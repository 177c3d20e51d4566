"""Declared settings: each config key is a dataclass field that carries its default, allowed range, unit and meaning.

As in Nengo (a ``NumberParam`` on the attribute), the class that uses a group of settings declares them, once::

    @dataclass(frozen=True)
    class TimingSpec:
        dt_ms: float = param(1.0, number(0.01, 10.0), "ms", "simulation time step")

:func:`params_of` reads the declarations back. :mod:`dmsnn.settings` lists which class owns which config table;
:mod:`dmsnn.config` takes the defaults and the checks from there, and ``dmsnn config --reference`` writes the table
of every setting (docs/settings.md). A check returns the value as the engine takes it (an integer given for a float
as a float, ``false`` for an optional setting as None) or raises ConfigError naming the key and the allowed range.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError


@dataclass(frozen=True)
class Check:
    """A validator ``(key, value) -> value`` and the words that say what it allows (for the reference table)."""

    fn: Callable[[str, Any], Any]
    allowed: str

    def __call__(self, field: str, value: Any) -> Any:
        return self.fn(field, value)


@dataclass(frozen=True)
class Param:
    """One setting: default (as a config file writes it: ``false`` for off), check, unit, meaning, and whether the
    default is the paper's value (else a choice the paper leaves open, docs/model.md)."""

    default: Any
    check: Check
    unit: str = ""
    doc: str = ""
    paper: bool = False


def param(default: Any, check: Check, unit: str = "", doc: str = "", paper: bool = False) -> Any:
    """A dataclass field declaring a setting. The field's own default is the checked default (a ``false`` that
    means off becomes None, as a config gives it to the class)."""
    meta = {"param": Param(default, check, unit, doc, paper)}
    value = check("default", default)
    if isinstance(value, (list, dict)):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(value), metadata=meta)
    return dataclasses.field(default=value, metadata=meta)


def layout_param(value: Any, check: Check, unit: str = "", doc: str = "", paper: bool = False) -> Any:
    """A dataclass field declaring a setting whose value depends on the network layout: its config default is
    ``"auto"``, which the layout resolves (:meth:`dmsnn.model.layouts.Layout.auto_values`); ``value`` is the paper's
    (separate) layout's, and the field's own default (a spec built without a config gets it)."""
    field = param(value, check, unit, doc, paper)
    meta = {"param": Param("auto", auto_or(check), unit, doc, paper), "layout_value": field.default}
    return dataclasses.field(default=field.default, metadata=meta)


def layout_values(cls: type) -> dict[str, Any]:
    """The paper's layout's value of each :func:`layout_param` setting of a dataclass (its field default)."""
    return {f.name: f.metadata["layout_value"] for f in dataclasses.fields(cls) if "layout_value" in f.metadata}


def params_of(cls: type) -> dict[str, Param]:
    """The declared settings of a dataclass, in declaration order."""
    return {f.name: f.metadata["param"] for f in dataclasses.fields(cls) if "param" in f.metadata}


def default_of(cls: type, key: str) -> Any:
    """The default of one declared setting, as the class gets it (checked)."""
    p = params_of(cls)[key]
    return p.check("default", p.default)


# -- checks ----------------------------------------------------------------------------------------------------


def _finite(value: int | float) -> bool:
    """Whether a number is finite as a float (an integer too large for a float is not: TOML integers are unbounded)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def number(lo: float, hi: float, integer: bool = False, lo_open: bool = False) -> Check:
    """A number (``integer``: an integer) in [lo, hi] (``lo_open``: (lo, hi])."""
    kind = "an integer" if integer else "a number"
    allowed = f"{kind} in {'(' if lo_open else '['}{lo}, {hi}]"

    def check(field: str, value: Any) -> Any:
        ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type or not _finite(value):
            raise ConfigError(f"{field} must be {allowed}, got {value!r}")
        if value < lo or value > hi or (lo_open and value == lo):
            raise ConfigError(f"{field} must be {allowed}, got {value!r}")
        return int(value) if integer else float(value)

    return Check(check, allowed)


def _boolean(field: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{field} must be true or false, got {value!r}")
    return value


BOOLEAN = Check(_boolean, "true or false")


def choice(*options: str) -> Check:
    """One of ``options``."""

    def check(field: str, value: Any) -> Any:
        if value not in options:
            raise ConfigError(f"{field} must be one of {list(options)}, got {value!r}")
        return value

    return Check(check, "one of " + ", ".join(f'"{o}"' for o in options))


def optional(inner: Check) -> Check:
    """``false`` (TOML has no null), 0 or None as 'off' (None), else ``inner``."""

    def check(field: str, value: Any) -> Any:
        if value is None or value is False or value == 0:
            return None
        return inner(field, value)

    return Check(check, f"false (off) or {inner.allowed}")


def auto_or(inner: Check) -> Check:
    """``"auto"`` (resolved where the setting is used), else ``inner``."""

    def check(field: str, value: Any) -> Any:
        return value if value == "auto" else inner(field, value)

    return Check(check, f'"auto" or {inner.allowed}')


def pair(lo: float, hi: float) -> Check:
    """[low, high] with lo <= low < high <= hi."""
    allowed = f"a pair [low, high] within [{lo}, {hi}]"

    def check(field: str, value: Any) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ConfigError(f"{field} must be {allowed}, got {value!r}")
        a = number(lo, hi)(field, value[0])
        b = number(lo, hi)(field, value[1])
        if not a < b:
            raise ConfigError(f"{field} must have low < high, got {value!r}")
        return [a, b]

    return Check(check, allowed)


def pair_or_data(lo: float, hi: float) -> Check:
    """ "data" (taken from the training data), or a pair as :func:`pair`."""
    inner = pair(lo, hi)

    def check(field: str, value: Any) -> Any:
        return value if value == "data" else inner(field, value)

    return Check(check, f'"data" or {inner.allowed}')


def numbers(lo: float, hi: float, integer: bool = False) -> Check:
    """A non-empty list of numbers (``integer``: integers) in [lo, hi]."""
    item = number(lo, hi, integer=integer)
    allowed = f"a non-empty list of {'integers' if integer else 'numbers'} in [{lo}, {hi}]"

    def check(field: str, value: Any) -> Any:
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{field} must be {allowed}, got {value!r}")
        return [item(f"{field}[{k}]", v) for k, v in enumerate(value)]

    return Check(check, allowed)


def choices(*options: str) -> Check:
    """A list of names, each one of ``options``."""
    item = choice(*options)

    def check(field: str, value: Any) -> Any:
        if not isinstance(value, list):
            raise ConfigError(f"{field} must be a list of names from {list(options)}, got {value!r}")
        return [item(f"{field}[{k}]", v) for k, v in enumerate(value)]

    return Check(check, "a list of " + item.allowed.replace("one of ", ""))


def number_or_choice(lo: float, hi: float, *options: str, integer: bool = False) -> Check:
    """One of ``options``, or a number (``integer``: an integer) in [lo, hi]."""
    inner = number(lo, hi, integer=integer)
    allowed = " or ".join(f'"{o}"' for o in options) + f" or {inner.allowed}"

    def check(field: str, value: Any) -> Any:
        if isinstance(value, str):
            return choice(*options)(field, value)
        try:
            return inner(field, value)
        except ConfigError:
            raise ConfigError(f"{field} must be one of {list(options)} or {inner.allowed}, got {value!r}") from None

    return Check(check, allowed)


def scales_or_choice(*options: str) -> Check:
    """One of ``options``, or a list of scales in [0, 1] with at least one above 0."""

    def check(field: str, value: Any) -> Any:
        if isinstance(value, str):
            return choice(*options)(field, value)
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{field} must be one of {list(options)} or a list of numbers in [0, 1], got {value!r}")
        out = [number(0.0, 1.0)(f"{field}[{k}]", v) for k, v in enumerate(value)]
        if max(out) <= 0:
            raise ConfigError(f"{field} must have a number above 0, got {value!r}")
        return out

    return Check(check, " or ".join(f'"{o}"' for o in options) + " or a list of numbers in [0, 1], one above 0")


SEED = number(0, 2**32 - 1, integer=True)
SEEDS = numbers(0, 2**32 - 1, integer=True)


_TOML_ESCAPES = {"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r", '"': '\\"', "\\": "\\\\"}


def _toml_char(c: str) -> str:
    """One character inside a TOML basic string: the short escapes, ``\\uXXXX`` for the other control characters
    (U+0000-U+001F, U+007F: TOML allows none of them raw), else itself."""
    if c in _TOML_ESCAPES:
        return _TOML_ESCAPES[c]
    return f"\\u{ord(c):04x}" if c < " " or c == "\x7f" else c


def _toml_key(key: str) -> str:
    """A key as TOML writes it: bare when it is one (letters, digits, ``_`` and ``-``), else quoted."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else toml_value(key)


def toml_value(value: Any) -> str:
    """A setting's value as TOML writes it, on one line (for tables a person reads: ``dmsnn config``,
    docs/settings.md; files are written by ``tomli_w``, :func:`dmsnn.config.dumps_toml`); None (a setting that is
    off) as ``false``, as a config file says it."""
    if value is None or isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(map(_toml_char, value)) + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{_toml_key(str(k))} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise ConfigError(f"cannot write {value!r} to TOML")
