"""What every command shares: the one-line argparse errors, the scenario and solver
arguments, loading the scenario, and the output folder."""

from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import replace
from pathlib import Path
from typing import NoReturn

from rled.core.errors import RLEDError
from rled.io.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from rled.sim.options import SOLVERS


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``message`` in one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def add_scenario(parser: argparse.ArgumentParser) -> None:
    """The positional SCENARIO argument."""
    parser.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help=f"TOML file or embedded scenario name (default: {DEFAULT_SCENARIO})",
    )


def add_solver(parser: argparse.ArgumentParser) -> None:
    """The --solver option."""
    parser.add_argument(
        "--solver",
        choices=SOLVERS,
        default=None,
        help="simulation path for Proposition 1's loop, continuous or sampled "
        "(default: the scenario's simulation.solver, itself 'compiled' by default)",
    )


def load(args: argparse.Namespace, *, summaries: bool = False) -> Scenario:
    """The scenario named on the command line, with ``--solver`` applied and the
    compiled kernels made ready (their compile or cache-load time reported apart);
    ``summaries``: those that reduce a batch to its metrics too (a Monte Carlo)."""
    sc = load_scenario(args.scenario)
    if getattr(args, "solver", None) is not None:
        sc = replace(sc, solver=replace(sc.solver, solver=args.solver))
    if sc.solver.path == "compiled":
        from rled.sim.compiled import compile_kernels

        with warnings.catch_warnings():  # a compile notice is worth most before the wait
            warnings.showwarning = print_warning
            ready = compile_kernels(sc.plant, sc.law(), sc.solver, summaries=summaries)
        print(f"compiled path ready in {ready:.2f} s (numba, cached on disk)")
    return sc


def print_warning(message: Warning | str, *_: object, **__: object) -> None:
    """Print a warning as the CLI does, in one line on stderr (also a
    ``warnings.showwarning``, to print one as it comes)."""
    print(f"rled: warning: {message}", file=sys.stderr, flush=True)


def output_folder(out: Path | None, default: Path) -> Path:
    """``out`` (or ``default``), created; an :class:`RLEDError` naming --out if it cannot be."""
    folder = out if out is not None else default
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RLEDError(f"--out {folder}: cannot create the folder ({exc.strerror})") from None
    return folder


def add_format(parser: argparse.ArgumentParser) -> None:
    """The --format option of commands that draw figures."""
    parser.add_argument(
        "--format",
        default="png",
        help="figure formats, comma-separated: png, svg (default png)",
    )
