"""``rled identify DATA.csv [--scenario BASE] --out FILE.toml``: the motors from a log."""

from __future__ import annotations

import argparse
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from rled.analysis.identify.arm import ArmFit, identify_arm
from rled.analysis.identify.motor import INTER_SAMPLE, MotorIdentification, identify_motors
from rled.cli.common import number, path
from rled.core.errors import ParameterError, RLEDError, RLEDWarning
from rled.io.files import json_file, text_file, write_set
from rled.io.logs import read_log
from rled.io.plots import figure_files, identification_figure
from rled.io.scenario import DEFAULT_SCENARIO, Scenario, load_scenario, scenario_toml

#: Residual lag-1 autocorrelation above which a fit is refused: white noise gives about
#: 0 (0.01-0.02 on rled experiment's logs); a wrong inter-sample assumption gave 0.9.
MISFIT_LAG1 = 0.5
#: Above this share of the residual variance, position noise biases the fit (warned).
POSITION_NOISE_WARNING = 0.2
#: Above this condition number of a motor fit, the excitation is called poor (warned).
POOR_EXCITATION = 1e4


def add(sub: Any) -> None:
    """Register the command's parser."""
    ident = sub.add_parser(
        "identify",
        help="estimate each motor's L, R and K_b from a log (eq. (1)) with confidence "
        "intervals, and write a scenario with that box",
    )
    ident.add_argument("data", type=path, help="CSV log: t, q1..qn, u1..un, i1..in")
    ident.add_argument("--scenario", default=DEFAULT_SCENARIO,
                       help="the robot, gear ratios, gains and limits the written scenario "
                       f"keeps (default: {DEFAULT_SCENARIO})")  # fmt: skip
    ident.add_argument("--confidence", type=number(below=1.0), default=0.99,
                       help="simultaneous confidence of the intervals (default 0.99)")  # fmt: skip
    ident.add_argument("--inter-sample", choices=("auto", *INTER_SAMPLE), default="auto",
                       help="what u does between logged samples: held (a zero-order "
                       "hold), linear, or auto: the better fit, per joint (default)")  # fmt: skip
    ident.add_argument("--out", type=path, required=True,
                       help="the scenario to write (.toml); its report and fit figure go "
                       "beside it")  # fmt: skip


def command(args: argparse.Namespace) -> int:
    """Identify, write the scenario, the report and the figure, print the estimates."""
    out: Path = args.out
    if out.is_dir():
        raise RLEDError(f"--out {out} is a folder; give the path of the .toml file to write")
    folder = out.parent
    if not folder.is_dir():
        raise RLEDError(f"--out {out}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise RLEDError(f"--out {out}: cannot write into {folder} (permission denied)")
    names = (out.name, f"{out.stem}-report.json", f"{out.stem}-fit.png")
    for name in names:
        if (folder / name).exists() and (folder / name).samefile(args.data):
            raise RLEDError(f"--out {out}: would overwrite the log it reads ({args.data})")
    sc = load_scenario(args.scenario)
    log = read_log(args.data)
    if log.n != sc.plant.n:
        raise ParameterError(
            f"{args.data}: the log has {log.n} joints; the scenario {sc.name!r} has {sc.plant.n}"
        )
    ident = identify_motors(log, args.confidence, inter_sample=args.inter_sample)
    _refuse_a_misfit(ident, log.source)
    arm = identify_arm(log, sc.plant, ident, confidence=args.confidence)
    text = scenario_toml(
        sc, title=f"{sc.title}, motors identified from {args.data.name}",
        motors=identified_motors(ident, sc), uncertainty=identified_box(ident, sc),
    )  # fmt: skip
    report = report_dict(ident, log.source, sc) | {"arm": arm_dict(arm, sc)}
    assert log.i is not None  # identify_motors refuses a log without currents
    predicted = np.column_stack([f.predicted for f in ident.joints])
    fig = identification_figure(
        log.t, log.i, predicted, torque=(arm.t, arm.measured, arm.predicted),
        title=f"{args.data.name}: eq. (1) and eq. (2) fits",
    )  # fmt: skip
    # the three together or none (an old figure never stands beside a new scenario)
    files = {names[0]: text_file(text), names[1]: json_file(report),
             **figure_files(fig, f"{out.stem}-fit")}  # fmt: skip
    written = write_set(folder, files, None, command="identify")
    print(f"{log.source}: {ident.samples} samples every {log.sample_time:g} s; intervals at "
          f"{100 * ident.confidence:g} % simultaneous confidence")  # fmt: skip
    names = ("L [H]", "R [ohm]", "K_b [V s/rad]")
    for j, fit in enumerate(ident.joints):
        est = (fit.inductance, fit.resistance, fit.back_emf)
        for k, name in enumerate(names):
            print(f"  joint {j + 1} {name:<14} {est[k]:.6g}  [{fit.lo[k]:.6g}, {fit.hi[k]:.6g}]")
        print(f"  joint {j + 1} residual rms {fit.residual_rms:.3g} A, lag-1 autocorrelation "
              f"{fit.residual_lag1:.2f}, Ljung-Box p {fit.whiteness_p:.2g}; u {fit.inter_sample} "
              f"between samples, {fit.covariance} covariance")  # fmt: skip
        if np.any(fit.systematic > 0):
            parts = ", ".join(f"{x:.3g}" for x in fit.systematic)
            print(f"  joint {j + 1} of each half-width, systematic (the inter-sample model and "
                  f"the SIMEX correction): {parts}")  # fmt: skip
        if np.any(fit.simex != 0):
            parts = ", ".join(f"{x:+.3g}" for x in fit.simex)
            print(f"  joint {j + 1} SIMEX correction for the position error (L, R, K_b): "
                  f"{parts}")  # fmt: skip
        if fit.condition > POOR_EXCITATION:
            warnings.warn(
                f"joint {j + 1}: the motor fit is poorly conditioned ({fit.condition:.3g}): "
                "the excitation barely separates L, R and K_b (rled experiment)",
                RLEDWarning,
                stacklevel=1,
            )
        if fit.position_noise_share > POSITION_NOISE_WARNING:
            warnings.warn(
                f"joint {j + 1}: the error in the logged positions (noise or quantization) "
                f"explains {100 * fit.position_noise_share:.0f} % of the residual variance; "
                "it biases the fit, which SIMEX corrects and counts in the interval for an "
                "error white from sample to sample (an encoder's steps on slow motion are "
                "not: use a finer encoder, log the motor-side encoder, or log at a lower "
                "rate)",
                RLEDWarning,
                stacklevel=1,
            )
    _print_arm(arm, sc)
    print(f"wrote {', '.join(map(str, written))}")
    return 0


def _print_arm(arm: ArmFit, sc: Scenario) -> None:
    """π, θ*, what the data leave unidentified, and whether the scenario's robot fits."""
    pi0 = sc.plant.robot.gravity_parameters
    print(f"arm side (eq. (2), Savitzky-Golay window {arm.window:g} s; rank {arm.rank} of "
          f"{arm.columns} columns, condition {arm.condition:.3g}):")  # fmt: skip
    for k in range(pi0.size):
        if not np.isfinite(arm.gravity[k]):
            print(f"  gravity parameter {k + 1}: not identified by these data")
            continue
        print(f"  gravity parameter {k + 1} [N m] {arm.gravity[k]:.5g}  "
              f"[{arm.lo[k]:.5g}, {arm.hi[k]:.5g}] (scenario's robot: {pi0[k]:.5g})")  # fmt: skip
        if not arm.lo[k] <= pi0[k] <= arm.hi[k]:
            warnings.warn(
                f"gravity parameter {k + 1} of the scenario's robot, {pi0[k]:.5g} N m, lies "
                f"outside the identified [{arm.lo[k]:.5g}, {arm.hi[k]:.5g}]: its masses or "
                "centres of mass do not match the logged robot",
                RLEDWarning,
                stacklevel=2,
            )
    cells = ", ".join(
        f"[{a:.4g}, {b:.4g}]" for a, b in zip(arm.theta_lo, arm.theta_hi, strict=True)
    )
    print(f"  theta* of (7) [V]: {cells}")
    if arm.covariance == "hac":
        warnings.warn(
            "the arm side's residuals are not white (Ljung-Box p = "
            f"{', '.join(f'{p:.2g}' for p in arm.whiteness_p)}); its intervals use a "
            "Newey-West covariance",
            RLEDWarning,
            stacklevel=2,
        )
    if arm.unidentified:
        print(f"  not separated by these data (absorbed): {', '.join(arm.unidentified)}")
    for group in arm.groups:
        estimate, std = arm.others[group]
        print(f"  identified only as a combination: {group} = {estimate:.5g} (std {std:.2g})")


def arm_dict(arm: ArmFit, sc: Scenario) -> dict[str, Any]:
    """The arm side for the report."""
    from rled.analysis.identify import arm as module

    return {
        "method": (module.__doc__ or "").strip(), "gravity": arm.gravity,
        "lo": arm.lo, "hi": arm.hi,
        "scenario_gravity": sc.plant.robot.gravity_parameters.tolist(),
        "theta_star_lo": arm.theta_lo, "theta_star_hi": arm.theta_hi,
        "unidentified": list(arm.unidentified), "groups": list(arm.groups),
        "whiteness_p": list(arm.whiteness_p), "covariance": arm.covariance,
        "others": {k: {"estimate": e, "std": sd} for k, (e, sd) in arm.others.items()},
        "rank": arm.rank, "columns": arm.columns,
        "condition": arm.condition, "window": arm.window,
    }  # fmt: skip


def identified_motors(ident: MotorIdentification, sc: Scenario) -> dict[str, Any]:
    """``[motors]`` values: L, R and K_a = K_e = K_b/N (SI power conservation)."""
    n_gear = sc.plant.drives.gear_ratio
    kb = np.array([f.back_emf for f in ident.joints])
    return {
        "inductance": [f.inductance for f in ident.joints],
        "resistance": [f.resistance for f in ident.joints],
        "torque_constant": (kb / n_gear).tolist(),
        "back_emf_constant": None,
    }


def identified_box(ident: MotorIdentification, sc: Scenario) -> dict[str, Any]:
    """``[uncertainty]``: absolute intervals of L, R, K_a; the base's robot widths kept."""
    n_gear = sc.plant.drives.gear_ratio
    table: dict[str, Any] = {
        k: v
        for k, v in dict(sc.document.get("uncertainty", {})).items()
        if k not in ("motors", "torque_constant", "resistance", "inductance", "back_emf_constant")
    }
    table["inductance"] = [[float(f.lo[0]), float(f.hi[0])] for f in ident.joints]
    table["resistance"] = [[float(f.lo[1]), float(f.hi[1])] for f in ident.joints]
    table["torque_constant"] = [
        [float(f.lo[2] / g), float(f.hi[2] / g)] for f, g in zip(ident.joints, n_gear, strict=True)
    ]
    return table


def _refuse_a_misfit(ident: MotorIdentification, source: str) -> None:
    """The rule for a box rled cannot stand behind (docs/explanation/identification.md):
    residuals that fail the whiteness test get Newey-West intervals and a warning; a
    lag-1 autocorrelation above :data:`MISFIT_LAG1` means eq. (1) under the inter-sample
    assumption does not explain the log, and no box is written."""
    for j, f in enumerate(ident.joints):
        if abs(f.residual_lag1) > MISFIT_LAG1:
            raise RLEDError(
                f"{source}: joint {j + 1}: eq. (1) does not explain the log (residual lag-1 "
                f"autocorrelation {f.residual_lag1:.2f} with u {f.inter_sample} between "
                "samples); no box was written. Log u as the driver applied it, at a higher "
                "rate, or run an excitation experiment (rled experiment)"
            )
        if f.covariance == "hac":
            warnings.warn(
                f"joint {j + 1}: the residuals are not white (Ljung-Box p = "
                f"{f.whiteness_p:.2g}, lag-1 {f.residual_lag1:.2f}); the intervals use a "
                "Newey-West covariance, which widens them for correlated noise but does "
                "not remove a bias",
                RLEDWarning,
                stacklevel=2,
            )


def report_dict(ident: MotorIdentification, source: str, sc: Scenario) -> dict[str, Any]:
    """The report: method, assumptions, per-joint estimates, intervals and residuals."""
    from rled.analysis.identify import motor

    return {
        "data": source, "base_scenario": sc.name, "samples": ident.samples,
        "confidence": ident.confidence,
        "method": (motor.__doc__ or "").strip(),
        "joints": [
            {
                "inductance": f.inductance, "resistance": f.resistance, "back_emf": f.back_emf,
                "std": f.std.tolist(), "lo": f.lo.tolist(), "hi": f.hi.tolist(),
                "initial_current": f.initial_current, "residual_rms": f.residual_rms,
                "residual_lag1": f.residual_lag1, "condition": f.condition,
                "position_noise_share": f.position_noise_share,
                "whiteness_p": f.whiteness_p, "inter_sample": f.inter_sample,
                "covariance": f.covariance, "systematic": f.systematic.tolist(),
                "simex": f.simex.tolist(),
            }
            for f in ident.joints
        ],
    }  # fmt: skip
