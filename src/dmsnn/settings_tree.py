"""A run's settings as a frozen tree of objects: :class:`Settings`, made once by :func:`load_settings`.

A config is a nested dict where it enters and leaves the program: TOML in (:mod:`dmsnn.config`), TOML out, a model
file's header. In between, a run's settings travel as this tree: ``settings.training.iterations``,
``settings.network.stdp.s``, ``settings.control.period_s`` (an SI view the declaring class defines). Each table is
its declaring class's object (:data:`dmsnn.settings.SECTIONS`), built once and validated; a sub-table is an
attribute beside the table's own settings. A variant is made one way, :meth:`Settings.replace`, which merges the
change into the settings as given (an ``"auto"`` is resolved again) and validates the result.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

from .config import merged_config, set_value, validate
from .model.from_config import coded_dim, differential_map_layout, layout_spec
from .model.layouts import Layout
from .model.network import NetworkSpec
from .params import params_of
from .settings import SECTIONS


class Table:
    """One config table, read as attributes: its settings (the declaring class's frozen object, with that class's
    properties such as SI views) and its sub-tables (``settings.network.stdp``). Read-only."""

    __slots__ = ("_name", "_values", "_tables")

    def __init__(self, name: str, values: Any, tables: Mapping[str, Table]) -> None:
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_values", values)
        object.__setattr__(self, "_tables", dict(tables))

    @property
    def values(self) -> Any:
        """The table's own settings as its declaring class's object (e.g. :class:`~dmsnn.model.StdpRule`)."""
        return self._values

    def __getattr__(self, key: str) -> Any:
        tables = object.__getattribute__(self, "_tables")
        if key in tables:
            return tables[key]
        values = object.__getattribute__(self, "_values")
        if not key.startswith("_") and hasattr(values, key):
            return getattr(values, key)
        name = object.__getattribute__(self, "_name")
        raise AttributeError(f"[{name}] has no setting or table {key!r}")

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"settings are read-only: make a variant with Settings.replace('{self._name}.{key}', ...)")

    def __reduce__(self) -> tuple[Any, ...]:  # pickled and copied by its parts (attributes cannot be set)
        return (Table, (self._name, self._values, self._tables))

    def __repr__(self) -> str:
        return f"Table[{self._name}]({self._values!r}, tables={sorted(self._tables)})"


class Record:
    """The settings of a table whose declaring class is more than its settings (``network.conjunctive``: the
    layout, which is built for a task by :func:`~dmsnn.model.layouts.make_layout`), as read-only attributes."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]) -> None:
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, key: str) -> Any:
        values = object.__getattribute__(self, "_values")
        if key in values:
            return values[key]
        raise AttributeError(key)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("settings are read-only: make a variant with Settings.replace")

    def __reduce__(self) -> tuple[Any, ...]:  # pickled and copied by its values (attributes cannot be set)
        return (Record, (self._values,))

    def __repr__(self) -> str:
        return f"Record({self._values!r})"


def _table(config: Mapping[str, Any], name: str) -> Table:
    """The table ``name`` (dotted) of a validated config, its sub-tables built first."""
    node: Any = config
    for part in name.split("."):
        node = node[part]
    cls = SECTIONS[name]
    own = {key: copy.deepcopy(node[key]) for key in params_of(cls)}
    settings_only = {f.name for f in fields(cls)} == set(own)
    values = cls(**own) if settings_only else Record(own)
    children = {sub.rsplit(".", 1)[1]: _table(config, sub) for sub in SECTIONS if sub.rpartition(".")[0] == name}
    return Table(name, values, children)


class Settings:
    """A validated config as a frozen tree (module docstring). Made by :func:`load_settings`, varied by
    :meth:`replace`, written back to a dict at the edges by :meth:`to_dict`.

    :attr:`robot` is the ``[robot]`` table, whose keys depend on its kind: the robot factory
    (:func:`dmsnn.robots.make_robot`) checks and builds it. ``experiment`` is the optional ``[experiment]`` name.
    """

    __slots__ = ("_given", "_config", "_tables", "_layouts", "experiment")

    def __init__(self, given: Mapping[str, Any], config: Mapping[str, Any]) -> None:
        """``given``: the merged config before validation (``"auto"`` unresolved); ``config``: ``validate(given)``.
        Use :func:`load_settings`, which makes both."""
        object.__setattr__(self, "_given", copy.deepcopy(dict(given)))
        object.__setattr__(self, "_config", copy.deepcopy(dict(config)))
        tops = {name: _table(config, name) for name in SECTIONS if "." not in name}
        object.__setattr__(self, "_tables", tops)
        object.__setattr__(self, "_layouts", {})
        experiment = config.get("experiment")
        object.__setattr__(self, "experiment", None if experiment is None else experiment["name"])

    @property
    def robot(self) -> dict[str, Any]:
        """The ``[robot]`` table, as a new dict (what :func:`dmsnn.robots.make_robot` takes)."""
        return copy.deepcopy(self._config["robot"])

    def __getattr__(self, key: str) -> Table:
        tables = object.__getattribute__(self, "_tables")
        if key in tables:
            return tables[key]
        raise AttributeError(f"no config table [{key}]; tables: {sorted(tables)} and robot, experiment")

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"settings are read-only: make a variant with Settings.replace('{key}...', value)")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Settings) and self._config == other._config

    __hash__ = None  # type: ignore[assignment]  # equal settings compare equal; they are not dict keys

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled (to another process: a Dask worker) and copied as the two dicts it is made of."""
        return (Settings, (self._given, self._config))

    def __repr__(self) -> str:
        return f"Settings(robot={self._config['robot'].get('kind')!r}, layout={self._config['network']['layout']!r})"

    def get(self, key: str) -> Any:
        """The value at dotted ``key`` (``"training.iterations"``, ``"robot"``, ``"network.stdp"`` for a table as
        a dict); KeyError naming the key if there is none."""
        node: Any = self._config
        for part in key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                raise KeyError(f"no setting {key!r}")
            node = node[part]
        return copy.deepcopy(node)

    def layout_for(self, n_joints: int, task_dim: int) -> Layout:
        """The configured input layout for the inverse differential map of an arm of ``n_joints`` and a task of
        ``task_dim`` (its velocity bundles code :meth:`coded_dim` of them); built once per shape."""
        key = (int(n_joints), int(task_dim))
        if key not in self._layouts:
            self._layouts[key] = differential_map_layout(self._config, *key)
        return self._layouts[key]

    def spec_for(self, ranges: Mapping[str, list[float]], n_joints: int, task_dim: int) -> NetworkSpec:
        """The differential-map network over the bundle ``ranges``, on the layout :meth:`layout_for` built."""
        return layout_spec(self._config, self.layout_for(n_joints, task_dim), ranges)

    def coded_dim(self, n_joints: int, task_dim: int) -> int:
        """How many task-velocity coordinates the velocity bundles code (``network.xdot_subspace``)."""
        return coded_dim(self._config, n_joints, task_dim)

    def replace(self, *pairs: Any) -> Settings:
        """A variant: ``replace("training.iterations", 600, "servo.seed", 200)`` sets each dotted key to its value
        (``"robot"`` replaces the robot table whole) in the settings as given, and validates the result
        (ConfigError naming a bad field). Settings left ``"auto"`` are resolved again for the variant."""
        if len(pairs) % 2:
            raise TypeError("Settings.replace takes key, value pairs")
        given = copy.deepcopy(self._given)
        for key, value in zip(pairs[::2], pairs[1::2], strict=True):
            if not isinstance(key, str) or not key:
                raise TypeError(f"Settings.replace: a key is a dotted name such as 'training.iterations', got {key!r}")
            if key == "robot":
                given["robot"] = copy.deepcopy(dict(value))
                continue
            set_value(given, key.split("."), copy.deepcopy(value), f"Settings.replace({key!r})")
        return Settings(given, validate(given))

    def to_dict(self) -> dict[str, Any]:
        """The validated config as a new nested dict (what a TOML file or a model file's header writes)."""
        return copy.deepcopy(self._config)


def load_settings(
    source: str | Path | Mapping[str, Any] | Settings | None = None, overrides: Iterable[str] = ()
) -> Settings:
    """Defaults ← a file, a preset name or a config dict ← ``--set`` overrides (``"section.key=value"``),
    validated into :class:`Settings` (ConfigError naming a bad field). A :class:`Settings` is returned as it is
    when there are no overrides, else varied by them."""
    if isinstance(source, Settings):
        if not overrides:
            return source
        source = source._given
    given = merged_config(source, overrides)
    return Settings(given, validate(given))
