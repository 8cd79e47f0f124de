"""``rled check [SCENARIO]``: every condition of Proposition 1 over the uncertainty box."""

from __future__ import annotations

import argparse
import json
import warnings
from typing import Any

from rled.analysis.certify.check import CheckReport, check_scenario, report_dict
from rled.analysis.certify.uncertainty import Uncertainty
from rled.cli.common import add_scenario
from rled.core.errors import RLEDWarning
from rled.io.scenario import load_scenario

#: The derived matrices printed, in order.
DERIVED = ("Psi", "F1", "F2", "F3", "F4", "Kv", "KP_low", "KD_low", "KP_prime", "KD")


def add(sub: Any) -> None:
    """Register the command's parser."""
    chk = sub.add_parser(
        "check",
        help="check every stability condition of Proposition 1 "
        "(worst case over the scenario's uncertainty)",
    )
    add_scenario(chk)
    chk.add_argument("--json", action="store_true", help="print the report as JSON")


def command(args: argparse.Namespace) -> int:
    """Check, print; exit 0 when every condition holds, 1 otherwise."""
    sc = load_scenario(args.scenario)
    rep, notes = check_scenario(sc)
    for note in notes:
        warnings.warn(note, RLEDWarning, stacklevel=1)
    if args.json:
        print(json.dumps(report_dict(rep), indent=2))
        return 0 if rep.all_hold else 1
    print(sc.title)
    print_report(rep, sc.uncertainty)
    return 0 if rep.all_hold else 1


def print_report(rep: CheckReport, unc: Uncertainty) -> None:
    """The check table, derived matrices, certificate and verdict."""
    b = rep.bounds
    print(f"uncertainty: motors ±{100 * unc.motors:g} %, robot ±{100 * unc.robot:g} %")
    print(f"method: {rep.method}")
    print(
        f"robot bounds: k_g = {b.k_g:.5g}, k_c = {b.k_c:.5g}, d_m = {b.d_m:.5g}, d_M = {b.d_M:.5g}"
    )
    print(f"\n{'id':<7} {'condition':<66} {'lhs':>11} {'rhs':>11} {'margin':>8}  holds")
    for c in rep.conditions:
        margin = "" if c.margin is None else f"{c.margin:.3f}"
        print(
            f"{c.id:<7} {c.words:<66} {c.lhs:>11.5g} {c.rhs:>11.5g} {margin:>8}  "
            f"{'yes' if c.holds else 'NO'}"
        )
    print("\nderived (per joint, [lo, hi] over the box):")
    d = rep.derived
    for name in DERIVED:
        iv = getattr(d, name)
        cells = "  ".join(f"[{lo:.5g}, {hi:.5g}]" for lo, hi in zip(iv.lo, iv.hi, strict=True))
        print(f"  {name:<9} {cells}")
    ini = rep.initial
    print(f"\ncertified radius (30): {rep.radius:.5g} (design radius r = {rep.design_radius:g})")
    print(
        f"initial error state: |x(0)| = {ini.norm:.4g} (worst over the box {ini.norm_worst:.4g}; "
        f"with theta_bar instead of theta*: {ini.norm_effective:.4g}): "
        f"{'covered' if rep.covered else 'NOT covered'} by the certificate"
    )
    for v in rep.violations:
        print(f"error: {v}")
    failing = [c.id for c in rep.conditions if not c.holds]
    print(
        f"all conditions hold: {'yes' if rep.all_hold else 'no'}"
        + (f" (failing: {', '.join(failing)})" if failing else "")
    )
