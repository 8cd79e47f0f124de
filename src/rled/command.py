"""The ``rled`` console script's entry point: :func:`rled.cli.main` imported inside a
guard, so that Ctrl-C while the command's modules load (about a second: numpy, scipy,
matplotlib) ends as every interrupt does, in one line and exit status 130, not in a
traceback."""

from __future__ import annotations

import sys


def main() -> int:
    """Run the ``rled`` command; its exit status (130 after Ctrl-C at any point)."""
    try:
        from rled.cli import main as command

        return command()
    except KeyboardInterrupt:
        print("rled: interrupted; no file was left half-written", file=sys.stderr)
        return 130
