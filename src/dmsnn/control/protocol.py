"""The one protocol runner: every controller over the same targets, in order, in any world.

A world's trials (:class:`Trials`) say how one trial happens: the kinematic world's servo a :class:`Kinematics`
model (:mod:`dmsnn.worlds.kinematic`), the camera world's an arm seen by a camera, simulated or real
(:mod:`dmsnn.worlds.camera.world`).
Every experiment (``dmsnn servo``, ``reproduce``, the adaptation cases, ``sweep``, the held-out benchmark) runs
its targets x controllers through :func:`run_targets`. Controllers run one after another, each over the tasks in
order (``repeats`` times), so an online-learning controller carries its weights from target to target.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

from ..progress import progress_bar
from .controllers import Controller


@runtime_checkable
class Trials(Protocol):
    """How a world runs its trials: ``trial`` runs controller ``name`` from a task's start to its target."""

    def trial(self, name: str, controller: Controller, task: Any, index: int) -> Any:
        """One trial of ``controller`` (called ``name``) on ``task``, the ``index``-th of the protocol's tasks."""
        ...


def run_targets(
    world: Trials,
    controllers: Mapping[str, Controller],
    tasks: Sequence[Any],
    repeats: int = 1,
    progress: bool = False,
    on_trial: Callable[[str, int, Any], None] | None = None,
) -> dict[str, list[Any]]:
    """Each controller over ``tasks`` in order, ``repeats`` times: ``{name: [trial, ...]}`` in the order run.

    ``progress``: a bar per controller on stderr; ``on_trial(name, index, trial)`` after each trial (a log line)."""
    out: dict[str, list[Any]] = {}
    runs = [(k, task) for _ in range(repeats) for k, task in enumerate(tasks)]
    for name, controller in controllers.items():
        trials = out.setdefault(name, [])
        for k, task in progress_bar(runs, show=progress, desc=f"servo {name}", unit="trial"):
            trial = world.trial(name, controller, task, k)
            trials.append(trial)
            if on_trial is not None:
                on_trial(name, k, trial)
    return out
