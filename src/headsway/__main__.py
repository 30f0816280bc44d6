"""``python -m headsway``: the ``headsway`` command (:mod:`headsway.adapters.cli`)."""

import sys

from .adapters.cli import main

sys.exit(main())
