"""Property test of the whole command line (the fuzzing issue): Hypothesis draws a command,
values for its flags (NaN, infinities, negative, zero, huge, wrong type, empty) and for a
few scenario keys, and output paths (fresh, a file, the scenario itself, a missing
folder), then checks what a user sees:

* the exit status is 0, 1 or 2, and nothing leaves ``main`` but its status (no traceback);
* exit 2 comes with exactly one error line on stderr (warnings printed before it aside);
* afterwards every output folder holds one whole set (its manifest true to each file) or
  no set, and no temporary file is left anywhere.

Derandomised (the same examples on every run); ``RLED_FUZZ_EXAMPLES=2000`` runs more by
hand.  ``frontier`` is left out (each valid draw is minutes of gain searches); its flags
are covered by ``test_cli.py::test_every_numeric_flag_is_checked_before_any_work``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import rled
from rled.cli import main

#: The paper's scenario, 0.2 s long: a valid draw runs in a second or two.
SHORT = (
    rled.embedded_scenarios()["paper"]
    .replace("duration = 50.0", "duration = 0.2")
    .replace("motors = 0.10", "motors = 0.05")
)
HOSTILE = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e300",
    "1_0",
    "abc",
    "",
    "0x10",
    "1e-300",
    "18446744073709551616",
    "2.5",
]
#: Where an output goes: placeholders resolved in the example's own folder.
OUTS = ["{tmp}/file", "{scenario}", "{tmp}/no/such/dir", "{tmp}", ""]
#: Scenario keys a draw may change, as TOML lines replacing the paper's.
KEYS = {
    "duration = 0.2": ["duration = {v}"],
    "inductance = [9.6e-3, 4.6e-3]": ["inductance = [{v}, 4.6e-3]"],
    "epsilon = 0.27": ["epsilon = {v}", "epsilon = 0.27\nsample_time = {v}"],
}
toml_values = st.sampled_from(["nan", "inf", "-1.0", "0.0", "1e300", '"x"', "[]", "1e-15", "0.1",
                               "0.001"])  # fmt: skip
#: Each command's flags: flag -> (values a user means, values a fuzzer adds), or None for a
#: switch.  The valid values are the cheap ones (a generation, two plants, half a second).
FLAGS: dict[str, dict[str, tuple[list[str], list[str]] | None]] = {
    "run": {"--solver": (["compiled", "reference"], ["x"]), "--out": (["{tmp}/out"], OUTS),
            "--format": (["png", "svg", "png,svg"], ["bmp", ""]), "--no-figure": None},
    "check": {"--max-epsilon": None, "--umax": (["160", "200"], HOSTILE),
              "--radius": (["1", "0.5"], HOSTILE), "--seed": (["0", "3"], HOSTILE),
              "--json": None},
    "tune": {"--generations": (["1", "2"], HOSTILE), "--umax": (["160"], HOSTILE),
             "--radius": (["1"], HOSTILE), "--seed": (["0", "1"], HOSTILE),
             "--out": (["{tmp}/o.toml"], [*OUTS, "{tmp}/no/x.toml", "{tmp}/out"])},
    "experiment": {"--duration": (["0.5", "1"], [*HOSTILE, "1e9"]),
                   "--sample-time": (["0.001", "0.002"], [*HOSTILE, "1e-9"]),
                   "--amplitude": (["5", "10"], HOSTILE), "--max-excursion": (["1"], HOSTILE),
                   "--seed": (["0"], HOSTILE), "--out": (["{tmp}/out"], OUTS)},
    "montecarlo": {"--samples": (["1", "2"], [*HOSTILE, "1e12"]), "--seed": (["0"], HOSTILE),
                   "--out": (["{tmp}/out"], OUTS), "--resume": None},
    "compare": {"--controllers": (["pd_gravity,pid", "pid"], ["lqr", ""]),
                "--samples": (["0"], HOSTILE), "--seed": (["0"], HOSTILE),
                "--out": (["{tmp}/out"], OUTS)},
    "export": {"--out": (["{tmp}/c"], OUTS), "--prefix": (["reg"], ["1bad", "", "a b"]),
               "--precision": (["double", "single"], ["half"])},
    "identify": {"--confidence": (["0.99", "0.9"], HOSTILE),
                 "--out": (["{tmp}/id.toml"], [*OUTS, "{tmp}/log.csv", "{tmp}/no/x.toml"])},
    "scenario": {},
}  # fmt: skip


@st.composite
def invocations(draw: st.DrawFn) -> tuple[str, list[str], dict[str, str]]:
    """A command, its arguments (placeholders unresolved) and scenario key changes."""
    command = draw(st.sampled_from(sorted(FLAGS)))
    args: list[str] = []
    for flag, values in FLAGS[command].items():
        if not draw(st.booleans()):
            continue
        if values is None:
            args.append(flag)
            continue
        valid, hostile = values
        args += [flag, draw(st.sampled_from(hostile if draw(st.integers(0, 3)) == 0 else valid))]
    changes = {}
    for old, templates in KEYS.items():
        if draw(st.integers(0, 15)) == 0:
            changes[old] = draw(st.sampled_from(templates)).format(v=draw(toml_values))
    return command, args, changes


def _sets_are_whole(root: Path) -> None:
    """No temporary file under ``root``; every manifest true to the files it names."""
    for path in root.rglob("*"):
        assert not path.name.endswith(".tmp"), f"a temporary file was left: {path}"
        if path.name == "manifest.json":
            listed = json.loads(path.read_text())["files"]
            for name, digest in listed.items():
                data = (path.parent / name).read_bytes()
                assert hashlib.sha256(data).hexdigest() == digest, f"{name} is not its set's"


def _invoke(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)  # anything raised here is a traceback a user would see
    return code, err.getvalue()


@settings(
    max_examples=int(os.environ.get("RLED_FUZZ_EXAMPLES", "40")),
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(invocations())
def test_every_command_exits_cleanly_and_leaves_whole_sets(
    case: tuple[str, list[str], dict[str, str]],
) -> None:
    command, args, changes = case
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        text = SHORT
        if command == "export":  # export needs a sampled regulator
            text = text.replace("epsilon = 0.27", "epsilon = 0.27\nsample_time = 0.001", 1)
        for old, new in changes.items():
            text = text.replace(old, new)
        scenario = tmp / "scenario.toml"
        scenario.write_text(text)
        (tmp / "file").write_text("not a folder\n")
        log = tmp / "log.csv"
        log.write_text(
            "t,q1,q2,u1,u2,i1,i2\n"
            + "".join(
                f"{0.001 * k:.3f},{0.001 * k},{0.002 * k},1,{k % 3},0.1,0.2\n" for k in range(300)
            )
        )
        resolved = [a.format(tmp=tmp, scenario=scenario) for a in args]
        head = [str(log), "--scenario", str(scenario)] if command == "identify" else [str(scenario)]
        if command == "identify" and "--out" not in resolved:
            resolved += ["--out", str(tmp / "id.toml")]
        if command == "export" and "--out" not in resolved:
            resolved += ["--out", str(tmp / "c")]
        if command == "montecarlo" and "--samples" not in resolved:
            resolved += ["--samples", "2"]
        if command == "montecarlo":
            resolved += ["--workers", "1"]
        if command == "scenario":  # its one argument: an embedded name
            head = ["paper"]
        code, err = _invoke([command, *head, *resolved])
        event(f"{command} exit {code}")  # --hypothesis-show-statistics tallies them
        assert code in (0, 1, 2), (code, err)
        assert "Traceback" not in err
        if code == 2:
            errors = [line for line in err.splitlines() if line and "warning:" not in line]
            assert len(errors) == 1, err
        _sets_are_whole(tmp)


def test_hostile_draws_through_the_real_entry_point_end_in_one_line(tmp_path: Path) -> None:
    """A few hostile invocations as a user types them, through ``python -m rled`` (the
    console script's entry) in a child process, so a traceback anywhere, imports
    included, reaches stderr where it can be seen (issue 48: in-process draws could not
    show one)."""
    import subprocess
    import sys

    scenario = tmp_path / "scenario.toml"
    scenario.write_text(SHORT)
    cases = [
        ["run", str(scenario), "--out", str(scenario)],
        ["check", str(scenario), "--certificate", "computed", "--umax", "nan"],
        ["compare", str(scenario), "--controllers", "pd,,pid"],
        ["montecarlo", str(scenario), "--samples", "0"],
        ["export", str(scenario), "--out", str(tmp_path / "c")],
        ["identify", str(scenario), "--out", str(tmp_path / "x.toml")],
        ["tune", str(scenario), "--generations", "1e300"],
    ]
    for args in cases:
        done = subprocess.run([sys.executable, "-m", "rled", *args], capture_output=True,
                              text=True, timeout=300, cwd=tmp_path)  # fmt: skip
        assert done.returncode == 2, (args, done.stderr)
        lines = [line for line in done.stderr.splitlines() if line]
        assert len(lines) == 1 and lines[0].startswith("rled"), (args, done.stderr)
