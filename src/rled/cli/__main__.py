"""``python -m rled.cli``: the ``rled`` command."""

import sys

from rled.cli import main

sys.exit(main())
