"""Paper §IV on an arm seen by an RGB-D camera (the paper's UR3, or any arm of a model file), reproduced in MuJoCo:
:mod:`.pipeline` (the experiment) and :mod:`.report` (its figures and report). The world it runs in, with the
commands that babble, train and servo on the real UR3 + RealSense too, is :mod:`dmsnn.worlds.camera`.
"""

from .pipeline import quick_config, reproduce
from .report import report_markdown

__all__ = ["quick_config", "report_markdown", "reproduce"]
