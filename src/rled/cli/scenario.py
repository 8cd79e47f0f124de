"""``rled scenario [NAME]``: list the embedded scenarios, or print one as TOML that runs
from any folder (its URDF path absolute)."""

from __future__ import annotations

import argparse
import sys
import tomllib
from typing import Any

from rled.core.errors import RLEDError
from rled.io.scenario import copyable_scenario, embedded_scenarios


def add(sub: Any) -> None:
    """Register the command's parser."""
    show = sub.add_parser("scenario", help="list embedded scenarios, or print one as TOML")
    show.add_argument("name", nargs="?", help="embedded scenario to print")


def command(args: argparse.Namespace) -> int:
    """List or print."""
    embedded = embedded_scenarios()
    if args.name is None:
        for name, text in embedded.items():
            print(f"{name:<12} {tomllib.loads(text)['title']}")
        return 0
    if args.name not in embedded:
        raise RLEDError(f"no embedded scenario {args.name!r}; embedded: {', '.join(embedded)}")
    sys.stdout.write(copyable_scenario(args.name))  # its URDF path absolute: runs anywhere
    return 0
