"""``rled check [SCENARIO]``: every condition of Proposition 1 over the uncertainty box."""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.analysis.certify.check import CheckReport, check_scenario, report_dict
from rled.cli.common import SEED, add_scenario, number, print_json
from rled.control.proposition1 import GAIN_NAMES
from rled.core.errors import ParameterError, RLEDWarning
from rled.io.scenario import Scenario, load_scenario
from rled.model.uncertainty import Uncertainty

if TYPE_CHECKING:
    from rled.analysis.certify.computed_record import ComputedCertificate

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
    chk.add_argument(
        "--certificate",
        choices=("paper", "computed"),
        default="paper",
        help="paper: Proposition 1's conditions with Remark 2 (default); computed: a "
        "Lyapunov function computed for the scenario's gains, verified in interval "
        "arithmetic over the motor box (rate, set, settling bound, voltage bound)",
    )
    chk.add_argument(
        "--max-epsilon",
        action="store_true",
        help="instead: the largest epsilon any gain set can certify over the box (the "
        "certificate alone, no simulation), the gains that attain it, the binding conditions",
    )
    chk.add_argument(
        "--umax",
        type=number(),
        default=None,
        help="with --max-epsilon: voltage limit [V] capping KP at t = 0 (default: "
        "motors.voltage_limit, else the peak |u| of the scenario's own gains); with "
        "--certificate computed: the supply the set's voltage bound is held against "
        "(each joint's: the lower of it and motors.voltage_limit)",
    )
    chk.add_argument(
        "--radius",
        type=number(),
        default=None,
        help="with --max-epsilon: radius r of condition (30) (default: design.radius)",
    )
    chk.add_argument(
        "--seed", type=SEED, default=None, help="with --max-epsilon: search seed (default 0)"
    )


def command(args: argparse.Namespace) -> int:
    """Check, print; exit 0 when every condition holds, 1 otherwise."""
    sc = load_scenario(args.scenario)
    if args.max_epsilon:
        if args.certificate != "paper":
            raise ParameterError("--max-epsilon is the paper's certificate; drop --certificate")
        return epsilon_command(sc, args)
    for key in ("radius", "seed"):
        if getattr(args, key) is not None:
            raise ParameterError(f"--{key} goes with --max-epsilon")
    if args.certificate == "computed":
        return computed_command(sc, args)
    if args.umax is not None:
        raise ParameterError("--umax goes with --max-epsilon or --certificate computed")
    rep, notes = check_scenario(sc)
    for note in notes:
        warnings.warn(note, RLEDWarning, stacklevel=1)
    if args.json:
        print_json(report_dict(rep))
        return 0 if rep.all_hold else 1
    print(sc.title)
    print_report(rep, sc.uncertainty)
    return 0 if rep.all_hold else 1


def computed_command(sc: Scenario, args: argparse.Namespace) -> int:
    """``--certificate computed``: the computed certificate, printed or as JSON; exit 0
    when it is certified (proved, and covering every limit and the sample time the
    scenario runs), 1 otherwise."""
    from tqdm import tqdm

    from rled.analysis.certify.computed import certify_scenario

    bars: list[Any] = []  # made once the scenario is accepted: a refusal is one line

    def announce() -> None:
        print(
            "computing the certificate: LMIs by cutting planes, then a branch and bound in "
            "interval arithmetic (about a minute on a ±10 % box)",
            file=sys.stderr,
            flush=True,
        )
        bars.append(tqdm(desc="certificate", unit="stage", file=sys.stderr, disable=None))

    def progress(stage: str) -> None:
        bars[0].set_postfix_str(stage, refresh=False)
        bars[0].update()

    try:
        cert = certify_scenario(sc, umax=args.umax, on_start=announce, progress=progress)
    finally:
        for bar in bars:
            bar.close()
    ok = cert.certified
    if args.json:
        print_json(cert.as_dict())
        return 0 if ok else 1
    print(sc.title)
    print(f"uncertainty: {sc.uncertainty.describe()}")
    print_certificate(cert)
    return 0 if ok else 1


def _joints(values: Any, unit: str) -> str:
    """Per-joint values with their unit, ``none`` where infinite (once where all are)."""
    if not np.isfinite(values).any():
        return "none"
    return ", ".join(f"{v:.4g}" if np.isfinite(v) else "none" for v in values) + f" {unit}"


def print_certificate(cert: ComputedCertificate) -> None:
    """The computed certificate's rate, set, bounds, scope and verdict."""
    print("certificate: computed (quadratic V from LMIs, verified in interval arithmetic)")
    print(
        f"rate: alpha = {cert.alpha:.4g} 1/s (the LMIs reached {cert.design_alpha:.4g}); "
        f"{cert.cells} boxes of q tested"
    )
    if np.isfinite(cert.level):
        ranges = ", ".join(
            f"q{j + 1} in [{lo:.4g}, {hi:.4g}]" for j, (lo, hi) in enumerate(cert.q_range)
        )
        print(f"set: V <= {cert.level:.5g}, holding every plant's initial state; {ranges} rad")
    if cert.holds:
        print(
            f"certified settling bound: {cert.settling_bound:.4g} s "
            f"(bands {', '.join(f'{b:.4g}' for b in cert.band)} rad)"
        )
        print(
            f"sample time: the voltage sampled and held at any T < "
            f"{cert.sample_time_bound:.3g} s keeps it (emulation bound of Nesic, Teel & "
            "Carnevale 2009, with the law's states integrated exactly; the Tustin "
            "recursion of a sampled scenario is not covered)"
        )
        print(
            f"on the set: |u| <= {_joints(cert.voltage_bound, 'V')} (supply "
            f"{_joints(cert.supply, 'V')}); |i| <= {_joints(cert.current_bound, 'A')} "
            f"(current limit {_joints(cert.current_limit, 'A')})"
        )
        if cert.within_limits:
            print("limits: the set keeps every plant within them: no limiter acts")
    else:
        print(f"error: not proved: {cert.failure}")
    for line in cert.scope:
        print(f"error: not covered: {line}")
    print(f"certified: {'yes' if cert.certified else 'no'}")


def epsilon_command(sc: Scenario, args: argparse.Namespace) -> int:
    """``--max-epsilon``: the ε cap over the scenario's box, printed or as JSON."""
    from rled.analysis.epsilon_cap import scenario_max_epsilon

    seed = 0 if args.seed is None else args.seed
    cap = scenario_max_epsilon(sc, umax=args.umax, radius=args.radius, seed=seed)
    c = cap.controller
    gains = {k: np.atleast_1d(getattr(c, k)).tolist() for k in GAIN_NAMES}
    if args.json:
        out = {
            "max_epsilon": cap.max_epsilon,
            "gains": gains,
            "binding": list(cap.binding),
            "umax": cap.umax,
            "radius": cap.radius,
            "candidates": cap.candidates,
            "uncertainty": sc.uncertainty.as_dict(),
        }
        print_json(out)
        return 0
    print(sc.title)
    print(f"uncertainty: {sc.uncertainty.describe()}")
    print(
        f"largest certifiable epsilon: {cap.max_epsilon:.4g} 1/s (umax {cap.umax:g} V, "
        f"radius {cap.radius:g}; {cap.candidates} gain sets checked)"
    )
    print(f"binding conditions: {', '.join(cap.binding) or 'none'}")
    for k, v in gains.items():
        print(f"  {k:<8} {', '.join(f'{x:.5g}' for x in v)}")
    return 0


def print_report(rep: CheckReport, unc: Uncertainty) -> None:
    """The check table, derived matrices, certificate and verdict."""
    b = rep.bounds
    print(f"uncertainty: {unc.describe()}")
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
