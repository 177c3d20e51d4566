"""The backends' own settings, the ``[engine.numba]`` and ``[engine.brian2]`` tables, declared once: the config lists
them (:data:`dmsnn.settings.SECTIONS`), and each backend checks its constructor's arguments against the same
declarations (:func:`checked`), so a range is written in one place. Nothing here imports a backend's package."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..params import BOOLEAN, choice, number, param, params_of


@dataclass(frozen=True)
class NumbaEngine:
    """The Numba engine (the default)."""

    skip_settled: bool = param(
        True, BOOLEAN, "", "inputs at rest are not integrated (exact, docs/engine.md); false: the dense loop"
    )
    threads: int = param(
        1,
        number(1, 256, integer=True),
        "",
        "threads for the layers' and STDP's parts (exact whatever the count; docs/engine.md)",
    )


@dataclass(frozen=True)
class Brian2Engine:
    """The Brian2 engine (the reference simulator, the ``reference`` extra)."""

    target: str = param("numpy", choice("numpy", "cython"), "", 'code generation: "numpy" (no compiler) or "cython"')


# each class's config table, in the order `dmsnn config` prints them (dmsnn.settings.SECTIONS lists them from here)
TABLES: dict[type, str] = {NumbaEngine: "engine.numba", Brian2Engine: "engine.brian2"}


def checked(options: type, name: str, value: Any) -> Any:
    """``value`` for the setting ``name`` of ``options`` (a class of :data:`TABLES`), through its declared check:
    as the backend takes it, or ConfigError naming the key (e.g. ``engine.numba.threads``) and its range."""
    return params_of(options)[name].check(f"{TABLES[options]}.{name}", value)
