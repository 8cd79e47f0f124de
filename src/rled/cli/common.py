"""What every command shares: the one-line argparse errors, the scenario and solver
arguments, loading the scenario, and the output folder."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

from rled.core.errors import ParameterError, RLEDError, RLEDWarning
from rled.core.validation import SIGN_WORDS, parse_number, scalar
from rled.io.files import json_ready
from rled.io.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from rled.sim.options import SOLVERS


def print_json(doc: Any) -> None:
    """``doc`` on stdout as JSON (indented): inf and NaN as null, since JSON has neither
    (a parser would refuse the ``NaN`` Python writes by default)."""
    print(json.dumps(json_ready(doc), indent=2, allow_nan=False))


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``message`` in one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def number(sign: str = "positive", *, below: float | None = None) -> Callable[[str], float]:
    """An argparse ``type`` for a numeric flag: a decimal number (no nan, inf or ``1_0``)
    of the given sign, checked by the library's own validator
    (:func:`rled.core.validation.scalar`), and under ``below`` where given.

    Parameters
    ----------
    sign : {"positive", "nonnegative", "finite"}
        The sign the value must have.
    below : float, optional
        An exclusive upper bound (a confidence below 1).
    """

    def convert(text: str) -> float:
        expected = f"{SIGN_WORDS[sign]} number" + (f" below {below:g}" if below is not None else "")
        try:
            value = scalar("flag", parse_number(text), sign=sign)
        except (ValueError, ParameterError):
            raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
        if below is not None and not value < below:
            raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}")
        return value

    convert.__name__ = "number"
    return convert


def whole(low: int, high: int) -> Callable[[str], int]:
    """An argparse ``type`` for an integer flag from ``low`` to ``high`` (a seed, a count):
    digits only, so that ``1e20``, ``-1`` below a low of 0 and ``2.5`` are refused."""

    def convert(text: str) -> int:
        stripped = text.strip()
        digits = stripped.lstrip("+-")
        if not digits.isdigit() or len(digits) > 19 or not low <= int(stripped) <= high:
            raise argparse.ArgumentTypeError(
                f"expected an integer from {low:,} to {high:,}; got {text!r}"
            )
        return int(stripped)

    convert.__name__ = "integer"
    return convert


def path(text: str) -> Path:
    """An argparse ``type`` for a file or folder flag: a non-empty path (``Path("")`` is
    the current folder, so ``--out ''`` would write there)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path; got {text!r}")
    return Path(text)


#: A random seed: numpy takes any non-negative integer; 64 bits is what anyone types.
SEED = whole(0, 2**63 - 1)
#: The most plants one Monte Carlo or robustness run draws (an hour at 3,000 runs/s is
#: 10⁷; beyond, the draws alone outgrow this machine's memory).
MAX_PLANTS = 10**7
#: The most worker processes.
MAX_WORKERS = 1024
#: The most generations of a gain search (300 by default; 10⁵ is days).
MAX_GENERATIONS = 100_000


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


def load(
    args: argparse.Namespace,
    *,
    summaries: bool = False,
    by_cost: bool = False,
    check: Callable[[Scenario, argparse.Namespace], None] | None = None,
) -> Scenario:
    """The scenario named on the command line, with ``--solver`` applied and the
    compiled kernels made ready (their compile or cache-load time reported apart);
    ``summaries``: those that reduce a batch to its metrics too (a Monte Carlo);
    ``by_cost``: one continuous run, which takes the reference path where the compiled
    one would first have to build its shared entries (:func:`cheapest`); ``check``:
    the command's own refusals, made before anything is compiled or printed."""
    sc = load_scenario(args.scenario)
    if check is not None:
        check(sc, args)
    if getattr(args, "solver", None) is not None:
        sc = replace(sc, solver=replace(sc.solver, solver=args.solver))
    elif by_cost:
        sc = cheapest(sc)
    if sc.solver.path == "compiled":
        from rled.sim.plan import plan

        with warnings.catch_warnings():  # a compile notice is worth most before the wait
            warnings.showwarning = print_warning
            path = plan([sc.plant], [sc.law()], sc.solver, sensors=sc.sensors)
            ready = path.warm(summaries=summaries)
        if path.kind != "reference":
            print(f"compiled path ready in {ready:.2f} s (numba, cached on disk)")
    return sc


def cheapest(sc: Scenario) -> Scenario:
    """``sc`` on the path that finishes one run first: the reference path where the
    scenario leaves the path to rled (no ``simulation.solver``, ``method`` or ``kernel``),
    runs in continuous time
    and the compiled path's shared entries are not built on this machine yet (a fresh
    install: 30-73 s of compiling for a run the reference path does in about a second,
    with the same printed digits); the compiled path otherwise.  Says which, in a
    warning."""
    named = {"solver", "method", "kernel"} & set(sc.document.get("simulation", {}))
    if named or sc.sample_time is not None or sc.solver.path != "compiled":
        return sc
    from rled.sim.generated import shared_compiled

    if shared_compiled():
        return sc
    warnings.warn(
        "the compiled path is not built on this machine yet (about a minute, once), so "
        "this run took the reference path, which finishes first (--solver compiled builds "
        "it; rled montecarlo, tune and compare build it too)",
        RLEDWarning,
        stacklevel=2,
    )
    return replace(sc, solver=replace(sc.solver, solver="reference"))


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
