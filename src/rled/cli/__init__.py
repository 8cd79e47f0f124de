"""The ``rled`` command: one small module per command (parse, call the library, print).

Bad input of any kind ends with one line on stderr and exit status 2; argument
parsing uses :mod:`argparse` (standard library), made to print that one line too.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from rled.cli import (
    check,
    compare,
    experiment,
    export,
    frontier,
    identify,
    montecarlo,
    run,
    scenario,
    tune,
)
from rled.cli.common import Parser, print_warning
from rled.core.errors import RLEDError
from rled.core.interrupts import interruptible

#: The commands, each a module with ``add(subparsers)`` and ``command(args) -> int``.
COMMANDS = {
    "run": run,
    "check": check,
    "tune": tune,
    "frontier": frontier,
    "compare": compare,
    "montecarlo": montecarlo,
    "scenario": scenario,
    "export": export,
    "experiment": experiment,
    "identify": identify,
}


def parser() -> argparse.ArgumentParser:
    """The ``rled`` argument parser."""
    top = Parser(
        prog="rled",
        description="Rigid-link electrically-driven robots: "
        "model, regulate (Proposition 1) and simulate.",
    )
    sub = top.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in COMMANDS.values():
        module.add(sub)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rled`` command; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).
    """
    try:
        args = parser().parse_args(argv)
    except SystemExit as stop:  # a usage error (2) or --help (0), printed by argparse
        return stop.code if isinstance(stop.code, int) else 2
    if sys.stdout is None:  # started with stdout closed (``>&-``): print would be lost
        return _fail(args.command, "standard output is closed; redirect it to a file")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with interruptible():
                status = int(COMMANDS[args.command].command(args))
            sys.stdout.flush()  # a full or closed stdout fails here, not at exit
        except RLEDError as exc:
            return _fail(args.command, str(exc))
        except KeyboardInterrupt:
            return _interrupted(args.command)
        except BrokenPipeError:
            _silence_stdout()
            return _fail(args.command, "the output pipe was closed before the end")
        except OSError as exc:
            if exc.filename is None and sys.stdout is not None:  # stdout itself failed
                _silence_stdout()
                return _fail(args.command, f"cannot write the output ({exc.strerror})")
            if _caused_by_interrupt(exc):
                return _interrupted(args.command)
            raise
        except Exception as exc:
            if _caused_by_interrupt(exc):  # Ctrl-C inside native code comes back wrapped
                return _interrupted(args.command)
            raise
    _print_warnings(caught)
    return status


def _caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is what a KeyboardInterrupt became inside native code (numba's
    dispatcher inside ODEPACK turns it into a SystemError whose cause it is)."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _interrupted(command: str) -> int:
    """One line, exit status 130 (the warnings of the work it stopped are dropped)."""
    print(f"rled {command}: interrupted; no file was left half-written", file=sys.stderr)
    return 130


def _fail(command: str, message: str) -> int:
    """One line on stderr, exit status 2: a refusal or a fault is its one line, without
    the warnings of the work it ended."""
    print(f"rled {command}: error: {message}", file=sys.stderr)
    return 2


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush cannot fail again."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    finally:
        os.close(devnull)


def _print_warnings(caught: list[warnings.WarningMessage]) -> None:
    for w in caught:
        print_warning(w.message)
