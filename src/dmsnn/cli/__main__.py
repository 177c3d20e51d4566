"""``python -m dmsnn.cli``: the command line, as the ``dmsnn`` script runs it."""

import sys

from . import main

sys.exit(main())
