"""``python -m headsway``: the ``headsway`` command (:mod:`headsway.cli`)."""

import sys

from .cli import main

sys.exit(main())
