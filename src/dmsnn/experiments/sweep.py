"""``dmsnn sweep``: every grid point x training seed, trained and servoed with the config's own protocol.

Each (point, seed) is one task of an :class:`~dmsnn.executor.Executor` (:func:`run`: a config
dict in, a plain row out). Planar configs run the servo protocol (``[servo]``, as ``dmsnn
servo``); UR3 configs the held-out protocol (:mod:`dmsnn.worlds.camera.heldout`: trained on a recorded babbling
run, servoed to the ``[visual_servo]`` targets with ground-truth marker positions). The seeds
are training seeds (``training.seed``); the servo seed stays the config's own.

The output directory holds:

- ``sweep.json``: the base config, the grid and the seeds; a sweep resumed into the directory must
  have the same config and grid (it may add seeds);
- ``results.csv``: one row per (point, seed): the grid keys, ``seed``, ``status`` (ok or error),
  ``error``, ``wall_s`` (s), ``worker`` (host:pid) and every field of the servo JSON (lists and
  tables as JSON text). It is rewritten atomically after each finished run, so an interrupted
  sweep keeps what finished, and a rerun skips the ok rows (error rows are run again);
- ``summary.md``: per point, mean ± sd over its ok seeds of every metric that varies;
- ``vs_KEY.png`` for each grid key: each such metric against the key.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import os
import re
import socket
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from ..config import SCHEMA, parse_override, set_value, validate
from ..errors import ConfigError, OutputPathError
from ..executor import Executor, SchedulerError
from ..outputs import locked_dir, write_json, write_text
from ..plotting import LINESTYLES, new_figure, save_figure
from ..worlds import make_world

FIXED = ("seed", "status", "error", "wall_s", "worker")
"""Columns of every row after the grid keys; the servo metrics follow."""
MAX_RUNS = 100_000  # runs of one sweep (grid points x seeds): each is a training run, so more is a typo
EXTRA_CELLS = "\0extra"  # DictReader's key for the cells of a row beyond the header

Key = tuple[str, ...]
"""A row's identity: the CSV cells of its grid values, then of its seed."""


def cell(value: Any) -> str:
    """A value as it is written to results.csv: text as it is, anything else as JSON, None as empty."""
    if isinstance(value, str):
        return value
    return "" if value is None else json.dumps(value)


def split_values(text: str) -> list[str]:
    """``V1,V2,...`` split at the commas outside brackets, braces and quotes (``[0, 90],[10, 80]``: two values)."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return [p.strip() for p in [*parts, text[start:]]]


def parse_grid(specs: Sequence[str]) -> dict[str, list[Any]]:
    """``--grid section.key=V1,V2,...`` options → {key: values}, each value read as ``--set`` reads one.

    Checked here: the form, a dotted key, no key twice, no empty or repeated value, and no
    ``training.seed`` (the seeds are ``--seeds``). The values are checked by the schema in
    :meth:`Sweep.plan`.
    """
    grid: dict[str, list[Any]] = {}
    for spec in specs:
        key, sep, raw = (part.strip() for part in spec.partition("="))
        keys = key.split(".")
        if not sep or not raw or len(keys) < 2 or not all(keys):
            raise ConfigError(
                f"--grid {spec!r} must look like section.key=V1,V2,... (e.g. network.output_neuron.b=0.1,0.2)"
            )
        if key in grid:
            raise ConfigError(f"--grid {key} is given twice; give all its values in one --grid")
        if key == "training.seed":
            raise ConfigError("--grid training.seed: the training seeds of a sweep are --seeds")
        texts = split_values(raw)
        if "" in texts:
            raise ConfigError(f"--grid {spec!r} has an empty value")
        values = [parse_override(f"{key}={text}")[1] for text in texts]
        if len({cell(v) for v in values}) < len(values):
            raise ConfigError(f"--grid {spec!r} repeats a value")
        grid[key] = values
    return grid


def _decimal(text: str) -> int | None:
    """``text`` as an integer when it is written in decimal digits (an optional minus sign), else None: int()
    would read "1_0" as 10 and "٣" as 3."""
    return int(text) if re.fullmatch(r"-?[0-9]+", text) else None


def parse_seeds(text: str) -> list[int]:
    """``--seeds 0,1,2`` → training seeds, each checked as ``training.seed``; none repeated."""
    seeds = [_decimal(s.strip()) for s in text.split(",")]
    if None in seeds:
        raise ConfigError(f"--seeds must be comma-separated integers, e.g. 0,1,2, got {text!r}")
    seeds = [SCHEMA["training"]["seed"]("--seeds", s) for s in seeds]
    if len(set(seeds)) < len(seeds):
        raise ConfigError(f"--seeds {text} repeats a seed")
    return seeds


def run(cfg: Mapping[str, Any], data: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
    """Train ``cfg`` and run its protocol: a row with ``status``, ``error``, ``wall_s``, ``worker`` and the metrics.

    A task of the executor: a validated config (and, for UR3, the babbling arrays) in, plain data
    out. A run that raises gives ``status = "error"`` and the error's text; it never raises.
    """
    t0 = time.perf_counter()
    try:
        metrics = {"status": "ok", "error": "", **make_world(cfg).sweep_run(data)}
    except Exception as exc:  # recorded in the row: one failing point does not stop the sweep
        metrics = {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
    return {**metrics, "wall_s": time.perf_counter() - t0, "worker": f"{socket.gethostname()}:{os.getpid()}"}


@dataclass
class Sweep:
    """A planned sweep: the base config, the grid, the seeds and the validated config of every run."""

    config: dict[str, Any]
    grid: dict[str, list[Any]]
    seeds: list[int]
    runs: dict[Key, dict[str, Any]] = field(default_factory=dict)  # in grid order, seeds innermost
    data: dict[Key, dict[str, np.ndarray] | None] = field(default_factory=dict)

    @classmethod
    def plan(
        cls, config: Mapping[str, Any], grid: Mapping[str, list[Any]], seeds: Sequence[int], dataset: str | None = None
    ) -> Sweep:
        """Validate every run before any work: each grid value on its own (the error names the key and value),
        then every point; UR3 configs load ``dataset`` (a recorded babbling run) for their protocol."""
        sweep = cls(dict(config), {k: list(v) for k, v in grid.items()}, list(seeds))
        n_runs = math.prod(len(v) for v in sweep.grid.values()) * len(sweep.seeds)
        if n_runs > MAX_RUNS:
            raise ConfigError(
                f"the sweep has {n_runs} runs (grid points x seeds), more than {MAX_RUNS}: split it into smaller sweeps"
            )
        for key, values in sweep.grid.items():
            for value in values:
                sweep._config({key: value}, seeds[0], f"--grid {key}={cell(value)}")
        datasets: dict[str, dict[str, np.ndarray]] = {}
        for point in sweep.points():
            for seed in sweep.seeds:
                where = "--grid " + ", ".join(f"{k}={cell(v)}" for k, v in point.items())
                cfg = sweep._config(point, seed, where)
                key = sweep.key(point, seed)
                sweep.runs[key] = cfg
                sweep.data[key] = make_world(cfg).sweep_data(dataset, datasets, where)
        return sweep

    def _config(self, point: Mapping[str, Any], seed: int, where: str) -> dict[str, Any]:
        cfg = copy.deepcopy(self.config)
        for key, value in point.items():
            set_value(cfg, key.split("."), value, where)
        cfg["training"]["seed"] = seed
        try:
            return validate(cfg)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from exc

    def points(self) -> list[dict[str, Any]]:
        """Every combination of the grid values, the first key outermost."""
        return [dict(zip(self.grid, combo)) for combo in itertools.product(*self.grid.values())]

    def key(self, point: Mapping[str, Any], seed: int) -> Key:
        return (*(cell(point[k]) for k in self.grid), cell(seed))

    def row_key(self, row: Mapping[str, str]) -> Key:
        return (*(row.get(k, "") for k in self.grid), row.get("seed", ""))

    def identity(self) -> dict[str, Any]:
        """What a resumed sweep must share with the directory's (as JSON reads it back)."""
        return json.loads(json.dumps({"config": self.config, "grid": self.grid}))


# ---------------------------------------------------------------- the output directory


def _read_rows(path: Path, sweep: Sweep) -> list[dict[str, str]]:
    """The rows of a results.csv that are whole: a row with fewer or more cells than the header (a write cut
    short, a hand edit) is left out, so its run is done again rather than kept as it stands. A header without the
    sweep's columns, or a whole row whose seed is not a seed, is refused (OutputPathError naming the file, line
    and value) before any run: such a file was edited by hand, and guessing what it meant could lose rows."""
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh, restkey=EXTRA_CELLS)
            rows = [(reader.line_num, r) for r in reader]
            header = reader.fieldnames or []
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise OutputPathError(f"{path} cannot be read as a sweep's results.csv: {exc}") from exc
    missing = [c for c in (*sweep.grid, *FIXED) if c not in header]
    if rows and missing:
        raise OutputPathError(
            f"{path} lacks the column(s) {', '.join(missing)} of this sweep: fix its header or give a new --out"
        )
    whole = [(line, r) for line, r in rows if EXTRA_CELLS not in r and None not in r.values()]
    for line, r in whole:
        seed = _decimal(r["seed"])
        if seed is None:
            raise OutputPathError(f"{path} line {line}: seed {r['seed']!r} is not an integer; fix or delete the row")
        try:
            SCHEMA["training"]["seed"](f"{path} line {line}: seed", seed)
        except ConfigError as exc:
            raise OutputPathError(f"{exc}; fix or delete the row") from None
    return [r for _, r in whole]


def _write_rows(path: Path, sweep: Sweep, rows: Mapping[Key, Mapping[str, Any]]) -> None:
    """All rows, in grid order (rows of seeds no longer asked for last), as one atomic write."""
    order = {key: i for i, key in enumerate(sweep.runs)}
    ordered = sorted(rows.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0]))
    columns = [*sweep.grid, *FIXED]
    for _, row in ordered:
        columns += [c for c in row if c not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows({c: cell(row.get(c)) for c in columns} for _, row in ordered)
    write_text(path, buf.getvalue())


def _first_difference(here: Any, there: Any, prefix: str = "") -> str:
    """The first dotted key at which two JSON values differ."""
    if isinstance(here, dict) and isinstance(there, dict):
        for k in [*here, *(k for k in there if k not in here)]:
            if here.get(k) != there.get(k):
                return _first_difference(here.get(k), there.get(k), f"{prefix}{k}.")
    return f"{prefix.rstrip('.')} ({json.dumps(there)} there, {json.dumps(here)} here)"


def open_results(out: Path, sweep: Sweep) -> tuple[dict[Key, dict[str, str]], list[int]]:
    """The rows already in ``out`` and the seeds of both sweeps (a new directory: no rows, the sweep's seeds).

    Refuses a directory that holds another sweep (another config or grid) or is no sweep's.
    """
    meta_path, csv_path = out / "sweep.json", out / "results.csv"
    if not meta_path.exists():
        if csv_path.exists():
            raise OutputPathError(f"--out {out} holds a results.csv but no sweep.json: not a dmsnn sweep directory")
        return {}, list(sweep.seeds)
    try:
        meta = json.loads(meta_path.read_text())
        there, seeds = {"config": meta["config"], "grid": meta["grid"]}, list(meta["seeds"])
        seeds = [SCHEMA["training"]["seed"](f"{meta_path} seeds", s) for s in seeds]
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
        raise OutputPathError(f"{meta_path} is not a dmsnn sweep file ({type(exc).__name__}: {exc})") from exc
    here = sweep.identity()
    if here != there:
        raise ConfigError(
            f"--out {out} holds another sweep: it differs at {_first_difference(here, there)}; resume with the "
            "same CONFIG, --set and --grid (--seeds may add seeds), or give a new --out"
        )
    rows = {sweep.row_key(r): r for r in _read_rows(csv_path, sweep)} if csv_path.exists() else {}
    return rows, [*sweep.seeds, *(s for s in seeds if s not in sweep.seeds)]


def run_sweep(sweep: Sweep, out_dir: str | Path, executor: Executor, progress: bool = True) -> list[dict[str, Any]]:
    """Run every (point, seed) of ``sweep`` not already ok in ``out_dir``; write results.csv after each, then
    summary.md and the figures. Returns the rows of the directory, in grid order."""
    out = Path(out_dir)
    with locked_dir(out, "--out"):
        return _run_locked(sweep, out, executor, progress)


def _run_locked(sweep: Sweep, out: Path, executor: Executor, progress: bool) -> list[dict[str, Any]]:
    found, seeds = open_results(out, sweep)
    rows: dict[Key, dict[str, Any]] = dict(found)
    todo = [key for key in sweep.runs if rows.get(key, {}).get("status") != "ok"]
    where = f"; running {len(todo)} on the {executor.describe()}" if todo else ""  # connects: refused before writing
    if progress:
        print(
            f"sweep: {len(sweep.points())} points x {len(sweep.seeds)} seeds = {len(sweep.runs)} runs, "
            f"{len(sweep.runs) - len(todo)} already done in {out}{where}"
        )
    write_json(out / "sweep.json", {**sweep.identity(), "seeds": seeds})
    if todo:
        futures = {executor.submit(run, sweep.runs[key], sweep.data[key]): key for key in todo}
        for n, future in enumerate(executor.as_completed(futures), 1):
            key = futures[future]
            try:
                result = future.result()
            except Exception as exc:  # the task never returned (e.g. its workers kept dying): an error row
                if executor.lost_scheduler(exc):
                    kept = f"the {n - 1} finished are in {out / 'results.csv'}" if n > 1 else "none had finished"
                    raise SchedulerError(
                        f"lost the Dask scheduler {executor.scheduler} after {n - 1} of {len(todo)} runs ({kept}): run "
                        "the same command again to resume"
                    ) from None
                result = {"status": "error", "error": f"{type(exc).__name__}: {exc}", "wall_s": None, "worker": ""}
            rows[key] = {**dict(zip([*sweep.grid, "seed"], key)), **result}
            _write_rows(out / "results.csv", sweep, rows)
            if progress:
                print(f"  [{n}/{len(todo)}] {_describe_run(sweep, key, result)}", flush=True)
    ordered = [rows[k] for k in sweep.runs if k in rows] + [r for k, r in rows.items() if k not in sweep.runs]
    text_rows = [{c: cell(v) for c, v in r.items()} for r in ordered]
    write_text(out / "summary.md", summary_markdown(sweep, text_rows))
    write_figures(sweep, text_rows, out)
    return ordered


def _where(sweep: Sweep, key: Key) -> str:
    """A run as text: ``key=value, ..., seed S``."""
    return ", ".join(f"{k}={v}" for k, v in zip(sweep.grid, key)) + f", seed {key[-1]}"


def _describe_run(sweep: Sweep, key: Key, result: Mapping[str, Any]) -> str:
    if result["status"] != "ok":
        return f"{_where(sweep, key)}: ERROR {result['error']}"
    return (
        f"{_where(sweep, key)}: success {result['success_rate']:.0%} in {result['wall_s']:.1f} s on {result['worker']}"
    )


# ---------------------------------------------------------------- summary.md and figures


def _numbers(rows: Sequence[Mapping[str, str]], column: str) -> np.ndarray | None:
    """The column as floats (empty: NaN), or None when it is not numeric."""
    try:
        return np.array([float(r.get(column) or "nan") for r in rows])
    except ValueError:
        return None


def metric_columns(sweep: Sweep, rows: Sequence[Mapping[str, str]]) -> tuple[list[str], dict[str, str]]:
    """The numeric metrics that vary over the ok rows, and the metrics that are the same in all of them."""
    ok = [r for r in rows if r.get("status") == "ok"]
    columns = [c for r in ok for c in r]
    skip = {*sweep.grid, "seed", "status", "error", "worker"}
    columns = [c for i, c in enumerate(columns) if c not in columns[:i] and c not in skip]
    varying, constant = [], {}
    for c in sorted(columns, key=lambda c: c == "wall_s"):  # the servo metrics first, as they came
        values = [r.get(c, "") for r in ok]
        if len(set(values)) == 1:
            constant[c] = values[0]
        elif _numbers(ok, c) is not None:
            varying.append(c)
    return varying, constant


def _stats(rows: Sequence[Mapping[str, str]], column: str) -> tuple[float, float]:
    """Mean and sample sd (0 for one value; NaN for none) of a numeric column over ``rows``."""
    x = _numbers(rows, column)
    x = x[np.isfinite(x)] if x is not None else np.array([])
    if len(x) == 0:
        return float("nan"), float("nan")
    return float(x.mean()), float(x.std(ddof=1)) if len(x) > 1 else 0.0


def _ok_by_point(sweep: Sweep, rows: Sequence[Mapping[str, str]]) -> dict[Key, list[Mapping[str, str]]]:
    """The ok rows of each grid point (its values as text, in grid order); every point present."""
    groups: dict[Key, list[Mapping[str, str]]] = {
        tuple(cell(v) for v in combo): [] for combo in itertools.product(*sweep.grid.values())
    }
    for r in rows:
        point = sweep.row_key(r)[:-1]
        if r.get("status") == "ok" and point in groups:
            groups[point].append(r)
    return groups


def summary_markdown(sweep: Sweep, rows: Sequence[Mapping[str, str]]) -> str:
    """Per point: ok / all runs and mean ± sd over its ok seeds of each varying metric; the constants; the errors."""
    varying, constant = metric_columns(sweep, rows)
    name = sweep.config.get("experiment", {}).get("name", "config")
    grid_text = "; ".join(f"{k} = {', '.join(cell(v) for v in vs)}" for k, vs in sweep.grid.items())
    seeds = sorted({int(r["seed"]) for r in rows})  # a resumed directory may hold more seeds than this run asked
    lines = [
        f"# Sweep of {name}: {len(sweep.points())} points x {len(seeds)} training seeds",
        "",
        f"Grid: {grid_text}. Training seeds: {', '.join(map(str, seeds))}. Each cell: mean ± sd over the "
        "point's ok runs (results.csv has every run).",
        "",
        "| " + " | ".join([*sweep.grid, "ok", *varying]) + " |",
        "|" + "---|" * (len(sweep.grid) + 1 + len(varying)),
    ]
    runs = Counter(sweep.row_key(r)[:-1] for r in rows)
    for point, ok in _ok_by_point(sweep, rows).items():
        shown = []
        for mean, sd in (_stats(ok, c) for c in varying):
            shown.append("–" if not np.isfinite(mean) else f"{mean:.4g}" + (f" ± {sd:.2g}" if len(ok) > 1 else ""))
        lines.append("| " + " | ".join([*point, f"{len(ok)}/{runs[point]}", *shown]) + " |")
    if constant:
        lines += ["", "The same in every ok run: " + ", ".join(f"{k} = {v}" for k, v in constant.items()) + "."]
    errors = [r for r in rows if r.get("status") != "ok"]
    if errors:
        lines += ["", "Failed runs:", ""]
        lines += [f"- {_where(sweep, sweep.row_key(r))}: {r.get('error')}" for r in errors]
    return "\n".join(lines) + "\n"


def write_figures(sweep: Sweep, rows: Sequence[Mapping[str, str]], out: Path) -> list[Path]:
    """``out/vs_KEY.png`` for each grid key: every varying metric against the key (mean ± sd over seeds), a line
    per combination of the other keys' values."""
    varying, _ = metric_columns(sweep, rows)
    if not varying:
        return []
    groups = _ok_by_point(sweep, rows)
    texts = [[cell(v) for v in values] for values in sweep.grid.values()]
    paths = []
    for i, key in enumerate(sweep.grid):
        others = list(itertools.product(*(t for j, t in enumerate(texts) if j != i)))
        panels = []
        for metric in varying:
            series = {}
            for other in others:
                stats = np.array([_stats(groups[(*other[:i], x, *other[i:])], metric) for x in texts[i]])
                label = ", ".join(f"{k}={v}" for k, v in zip((k for k in sweep.grid if k != key), other))
                series[label] = (stats[:, 0], stats[:, 1])
            panels.append((metric, series))
        paths.append(plot_sweep(key, texts[i], panels, out / f"vs_{key}.png"))
    return paths


def plot_sweep(
    key: str,
    values: Sequence[str],
    panels: Sequence[tuple[str, Mapping[str, tuple[np.ndarray, np.ndarray]]]],
    out: Path,
) -> Path:
    """Each metric against grid ``key``: one small panel per metric, mean ± sd over seeds.

    ``values``: the key's grid values as text, in grid order (numbers give a numeric axis, anything
    else a categorical one). ``panels``: (metric name, {series label: (means, sds)}) with arrays
    aligned with ``values``; a series is one combination of the other grid keys ("" when there
    are none). NaN means are left out.
    """
    try:
        x = np.array([float(v) for v in values])
        ticks = None
    except ValueError:
        x, ticks = np.arange(len(values), dtype=float), list(values)
    cols = min(3, max(1, len(panels)))
    rows = max(1, math.ceil(len(panels) / cols))
    fig = new_figure(3.2 * cols, 2.5 * rows)
    for i, (metric, series) in enumerate(panels):
        ax: Axes = fig.add_subplot(rows, cols, i + 1)
        for k, (label, (mean, sd)) in enumerate(series.items()):
            mean, sd = np.asarray(mean, dtype=float), np.asarray(sd, dtype=float)
            ok = np.isfinite(mean)
            ax.errorbar(
                x[ok],
                mean[ok],
                yerr=np.nan_to_num(sd[ok]),
                marker="o",
                markersize=3,
                capsize=3,
                linestyle=LINESTYLES[k % len(LINESTYLES)],
                label=label or None,
            )
        ax.set_title(metric, fontsize="small")
        ax.set_xlabel(key, fontsize="small")
        ax.tick_params(labelsize="x-small")
        if ticks is not None:
            ax.set_xticks(x, ticks)
        ax.grid(True, alpha=0.3)
        if i == 0 and any(series):
            ax.legend(fontsize="x-small")
    fig.suptitle(f"mean ± sd over seeds against {key}", fontsize="small")
    fig.tight_layout()
    return save_figure(fig, out)

