"""``rled export [SCENARIO] --out DIR``: the sampled regulator as a C99 module."""

from __future__ import annotations

import argparse
from typing import Any

from rled.cli.common import add_scenario, output_folder, path
from rled.export.c_code import PRECISIONS, scenario_module
from rled.io.files import text_file, write_set
from rled.io.scenario import load_scenario


def add(sub: Any) -> None:
    """Register the command's parser."""
    ex = sub.add_parser(
        "export", help="write the scenario's sampled regulator as C99 code for the board"
    )
    add_scenario(ex)
    ex.add_argument("--out", type=path, required=True, help="folder for NAME.h, NAME.c, README.txt")
    ex.add_argument(
        "--precision", choices=tuple(PRECISIONS), default="double",
        help="floating-point type throughout (default double; single: float)",
    )  # fmt: skip
    ex.add_argument(
        "--prefix", default="rled_controller",
        help="C prefix of every name (default rled_controller)",
    )  # fmt: skip


def command(args: argparse.Namespace) -> int:
    """Generate, then write the files as one set (:func:`rled.io.files.write_set`)."""
    sc = load_scenario(args.scenario)
    module = scenario_module(sc, prefix=args.prefix, precision=args.precision)
    out = output_folder(args.out, args.out)
    files = {name: text_file(text) for name, text in module.files().items()}
    about = {"scenario": sc.name, "scenario_sha256": sc.digest(), "prefix": args.prefix,
             "precision": args.precision}  # fmt: skip
    written = write_set(out, files, about, command="export")
    print(f"wrote {', '.join(map(str, written))}")
    return 0
