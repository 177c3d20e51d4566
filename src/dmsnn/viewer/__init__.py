"""Watching a run: a Rerun recording of what the servo loop and the training do, live in the Rerun viewer
(``--view``) and saved for replay (``--record FILE.rrd``). The Rerun SDK is the optional extra ``viewer``
(``pip install -e ".[viewer]"``); nothing else in dmsnn imports it (an import-linter contract holds that).

- :mod:`.recording`: opening the recording (viewer, file or both) and writing the file atomically;
- :mod:`.servo_log`: the servo loops' observer (:class:`~dmsnn.control.observer.ServoObserver`) that logs each
  control period;
- :mod:`.training_log`: the weights at the training checkpoints.

docs/viewer.md lists every entity logged and its units.
"""

from .recording import INSTALL_HINT, Recording, import_rerun
from .servo_log import ServoLog
from .training_log import TrainingLog

__all__ = ["INSTALL_HINT", "Recording", "ServoLog", "TrainingLog", "import_rerun"]
