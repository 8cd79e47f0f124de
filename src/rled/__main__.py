"""``python -m rled``: the ``rled`` command (:mod:`rled.command`)."""

import sys

from rled.command import main

sys.exit(main())
