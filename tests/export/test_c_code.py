"""The exported C regulator, compiled with the machine's cc and checked against the Python
regulator it was generated from: output by output, and in the closed loop."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.cli import main
from rled.control.sampled import SampledProposition1
from rled.export.c_code import scenario_module
from rled.export.loader import CompiledRegulator, compile_library

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None, reason="these tests compile the exported C: they need `cc`"
)

#: Symbols the step must not need: libm, the heap.
FORBIDDEN = {"sin", "cos", "tan", "exp", "log", "pow", "sqrt", "fabs", "floor", "malloc",
             "calloc", "realloc", "free"}  # fmt: skip


def sampled(text: str, *, duration: float, extra: str = "") -> str:
    """The scenario text with a 1 ms sampled regulator (and ``extra`` controller keys)."""
    return text.replace(
        "epsilon = 0.27 ", f"epsilon = 0.27\nsample_time = 0.001\n{extra}\n#"
    ).replace("duration = 50.0", f"duration = {duration}")


def build(sc: rled.Scenario, folder: Path, precision: str = "double") -> Path:
    """Export ``sc``, write the files, compile them strictly; the library's path."""
    module = scenario_module(sc, prefix=f"reg_{precision}", precision=precision)
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in module.files().items():
        (folder / name).write_text(text)
    return compile_library(folder / f"reg_{precision}.c", folder / f"libreg_{precision}.so")


@dataclass
class Recording:
    """A Python regulator that keeps every (q, dq) it was given and every u it returned."""

    inner: SampledProposition1
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)

    @property
    def n(self) -> int:
        return self.inner.n

    @property
    def sample_time(self) -> float:
        return self.inner.sample_time

    def reset(self) -> None:
        self.inner.reset()
        self.seen.clear()

    def step(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        u = self.inner.step(q, dq)
        self.seen.append((q.copy(), dq.copy(), u.copy()))
        return u

    def recorded_states(self) -> Mapping[str, np.ndarray]:
        return self.inner.recorded_states()


@pytest.fixture(scope="module")
def paper10() -> rled.Scenario:
    return rled.parse_scenario(sampled(rled.embedded_scenarios()["paper"], duration=10.0))


@pytest.fixture(scope="module")
def recorded(paper10: rled.Scenario) -> Recording:
    """The measurements of a 10 s Section 4 sampled run (Python regulator in the loop)."""
    rec = Recording(SampledProposition1(paper10.controller, 1e-3))
    paper10.simulate(rec)  # type: ignore[arg-type]
    assert len(rec.seen) == 10_001
    return rec


def outputs(library: CompiledRegulator, seen: list[tuple[np.ndarray, ...]]) -> np.ndarray:
    library.reset()
    return np.array([library.step(q, dq).copy() for q, dq, _ in seen])


@pytest.mark.parametrize("velocity", ["measured", "difference", "filter"])
def test_every_output_equals_the_python_step(
    paper10: rled.Scenario, recorded: Recording, velocity: str, tmp_path: Path
) -> None:
    """Driven with the same sampled measurements, C and Python agree to 1e-12 V."""
    from dataclasses import replace

    sc = replace(paper10, velocity=velocity)
    c = CompiledRegulator(build(sc, tmp_path))
    python = SampledProposition1(sc.controller, 1e-3, velocity=velocity)
    ref = np.array([python.step(q, dq).copy() for q, dq, _ in recorded.seen])
    assert np.abs(outputs(c, recorded.seen) - ref).max() < 1e-12 * max(1.0, np.abs(ref).max())


def test_software_in_the_loop_reproduces_the_python_run(
    paper10: rled.Scenario, tmp_path: Path
) -> None:
    ours = paper10.simulate(CompiledRegulator(build(paper10, tmp_path)))
    theirs = paper10.simulate()
    assert ours.stats.solver == theirs.stats.solver == "sampled"
    assert np.abs(ours.q - theirs.q).max() < 1e-10
    assert np.abs(ours.current - theirs.current).max() < 1e-8


def test_single_precision_converges(
    paper10: rled.Scenario, recorded: Recording, tmp_path: Path
) -> None:
    """float throughout: its outputs stay within 0.01 % of the peak |u| of the double
    ones over the run, and the loop with it still reaches q_d (30 s)."""
    double = outputs(CompiledRegulator(build(paper10, tmp_path / "d")), recorded.seen)
    single = CompiledRegulator(build(paper10, tmp_path / "s", "single"))
    assert single.precision == "single"
    worst = np.abs(outputs(single, recorded.seen) - double).max()
    assert 0.0 < worst < 1e-4 * np.abs(double).max()
    from dataclasses import replace

    long = replace(paper10, duration=30.0)
    m = rled.metrics(long.simulate(single), long.controller.q_desired)
    assert m.converged and m.final_error.max() < 1e-2


def test_six_joint_robot(tmp_path: Path) -> None:
    """The UR5 scenario, 0.5 s sampled (500 holds through the start's transient): outputs
    to 1e-12 V, and the loop with C in it."""
    text = rled.embedded_scenarios()["ur5"]
    text = text.replace("[controller]", "[controller]\nsample_time = 0.001", 1)
    text = text.replace("duration = ", "duration = 0.5 #", 1)
    from importlib import resources

    sc = rled.parse_scenario(text, base_dir=Path(str(resources.files("rled") / "scenarios")))
    rec = Recording(SampledProposition1(sc.controller, 1e-3))
    theirs = sc.simulate(rec)  # type: ignore[arg-type]
    c = CompiledRegulator(build(sc, tmp_path))
    assert c.n == 6
    ref = np.array([u for _, _, u in rec.seen])
    assert np.abs(outputs(c, rec.seen) - ref).max() < 1e-12 * np.abs(ref).max()
    ours = sc.simulate(c)
    assert np.abs(ours.q - theirs.q).max() < 1e-10


def test_encoder_counts_limits_and_anti_windup(tmp_path: Path) -> None:
    """Counts in, voltage clipped, integral held while saturated: the same run as Python."""
    text = sampled(rled.embedded_scenarios()["paper"], duration=3.0, extra="anti_windup = true")
    text = text.replace(
        "gear_ratio = [15.0, 15.0]",
        "gear_ratio = [15.0, 15.0]\nvoltage_limit = [60.0, 40.0]\ncurrent_limit = [20.0, 3.0]",
    )
    text += '\n[sensors]\ncounts_per_revolution = 4096\nencoder_side = "motor"\n'
    sc = rled.parse_scenario(text)
    assert sc.sensors is not None and sc.sensors.resolution is not None
    c = CompiledRegulator(build(sc, tmp_path), resolution=sc.sensors.resolution)
    ours, theirs = sc.simulate(c), sc.simulate()
    assert np.abs(theirs.voltage).max(axis=0) == pytest.approx([60.0, 40.0])  # it saturates
    assert np.abs(ours.voltage - theirs.voltage).max() < 1e-9
    assert np.abs(ours.q - theirs.q).max() < 1e-10
    header = (tmp_path / "reg_double.h").read_text()
    assert "const int64_t *counts" in header


def test_the_code_is_arithmetic_only(paper10: rled.Scenario, tmp_path: Path) -> None:
    """No libm, no heap: the library needs none of those symbols."""
    lib = build(paper10, tmp_path)
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("needs nm to list the library's undefined symbols")
    undefined = subprocess.run(
        [nm, "-u", "-D", str(lib)], capture_output=True, text=True, check=True
    ).stdout.split()
    assert not FORBIDDEN & {s.split("@")[0] for s in undefined}
    source = (tmp_path / "reg_double.c").read_text()
    assert "#include <math.h>" not in source and "static const double KP[2]" in source
    assert paper10.digest() in source  # names the scenario it came from


def test_cli_export_and_run_with_the_library(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], paper10: rled.Scenario
) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(sampled(rled.embedded_scenarios()["paper"], duration=2.0))
    out = tmp_path / "c"
    assert main(["export", str(scenario), "--out", str(out), "--prefix", "arm"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["README.txt", "arm.c", "arm.h", "manifest.json"]
    lib = compile_library(out / "arm.c", tmp_path / "libarm.so")
    capsys.readouterr()
    assert main(["run", str(scenario), "--controller-lib", str(lib), "--no-figure",
                 "--out", str(tmp_path / "r")]) == 0  # fmt: skip
    out_err = capsys.readouterr()
    assert "compiled regulator libarm.so" in out_err.out
    assert "another scenario" not in out_err.err  # the scenario it was exported from
    heavier = tmp_path / "s3.toml"  # the same code on another plant: run, but said so
    heavier.write_text(scenario.read_text().replace("resistance = [2.3, 1.2]",
                                                    "resistance = [2.4, 1.2]"))  # fmt: skip
    assert "resistance = [2.4, 1.2]" in heavier.read_text()
    assert main(["run", str(heavier), "--controller-lib", str(lib), "--no-figure",
                 "--out", str(tmp_path / "h")]) == 0  # fmt: skip
    assert "--controller-lib was exported from another scenario" in capsys.readouterr().err
    ran = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert ran["controller_lib_sha256"] == hashlib.sha256(lib.read_bytes()).hexdigest()
    other = tmp_path / "s2.toml"  # a library exported at 1 ms never runs a 2 ms scenario
    other.write_text(scenario.read_text().replace("sample_time = 0.001", "sample_time = 0.002"))
    assert main(["run", str(other), "--controller-lib", str(lib), "--no-figure"]) == 2
    assert "the scenario's controller.sample_time is 0.002 s" in capsys.readouterr().err
    assert main(["run", str(scenario), "--no-figure", "--out", str(tmp_path / "p")]) == 0
    c = np.loadtxt(tmp_path / "r" / "trajectory.csv", delimiter=",", skiprows=1)
    p = np.loadtxt(tmp_path / "p" / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.abs(c[:, 1:3] - p[:, 1:3]).max() < 1e-9


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["export", "paper"], "needs controller.sample_time"),
        (["export", "paper", "--precision", "half"], "invalid choice"),
    ],
)
def test_bad_export_input(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_export_refuses_a_baseline_and_an_unwritable_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = sampled(rled.embedded_scenarios()["paper"], duration=2.0)
    bad = tmp_path / "pid.toml"
    bad.write_text(text.replace("[controller]", '[controller]\nkind = "pid"', 1))
    assert main(["export", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "controller.kind" in capsys.readouterr().err
    good = tmp_path / "good.toml"
    good.write_text(text)
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["export", str(good), "--out", str(blocker / "sub")]) == 2
    assert "--out" in capsys.readouterr().err


#: A library of the generated interface whose metadata functions return what a test asks.
FAKE = """
#include <stddef.h>
#include <stdint.h>
typedef struct {{ double z[2]; }} fake_state;
void fake_init(void *s) {{ (void)s; }}
void fake_reset(void *s) {{ (void)s; }}
void fake_step(void *s, const void *q, const double *dq, double *u) {{
    (void)s; (void)q; (void)dq; u[0] = 0.0; u[1] = 0.0;
}}
size_t fake_state_size(void) {{ return {state_size}; }}
int fake_real_size(void) {{ return {real_size}; }}
int fake_uses_counts(void) {{ return 0; }}
double fake_sample_time(void) {{ return {sample_time}; }}
int fake_joints(void) {{ return {joints}; }}
"""
GOOD = {"state_size": "sizeof(fake_state)", "real_size": "8", "sample_time": "0.001",
        "joints": "2"}  # fmt: skip


@pytest.mark.parametrize(
    ("field_", "value", "message"),
    [
        ("real_size", "16", r"fake_real_size\(\) must be 4 \(float\) or 8 \(double\); got 16"),
        ("sample_time", "0.0", r"fake_sample_time\(\) must be a positive number .*; got 0\.0"),
        ("sample_time", "0.0 / 0.0", r"fake_sample_time\(\) must be .*; got nan"),
        ("state_size", "(size_t)-1", r"fake_state_size\(\) must be from 1 to 16,777,216 bytes"),
        ("joints", "-1", r"fake_joints\(\) must be from 1 to 64; got -1"),
    ],
)
def test_a_foreign_library_is_checked_field_by_field(
    tmp_path: Path, field_: str, value: str, message: str
) -> None:
    """Metadata that would allocate SIZE_MAX bytes, read doubles as 16-byte reals or run
    at T = 0 is refused by name before anything is called (the fuzzing issue)."""
    source = tmp_path / "fake.c"
    source.write_text(FAKE.format(**{**GOOD, field_: value}))
    library = tmp_path / "libfake.so"
    done = subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    with pytest.raises(rled.ParameterError, match=message):
        CompiledRegulator(library)
    source.write_text(FAKE.format(**GOOD))  # the same library, well formed, loads
    good = tmp_path / "good" / "libfake.so"  # a new path: dlopen keeps the first by name
    good.parent.mkdir()
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(good), str(source)], check=True)
    assert CompiledRegulator(good).n == 2


def test_a_step_that_crashes_is_reported_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A step that writes through a null pointer would kill rled by SIGSEGV (exit 139,
    no word): its first call runs in a child process, and the crash is named."""
    source = tmp_path / "fake.c"
    crash = "(void)s; (void)q; (void)dq; (void)u; volatile int *p = 0; *p = 1;"
    text = FAKE.format(**GOOD)
    body = "(void)s; (void)q; (void)dq; u[0] = 0.0; u[1] = 0.0;"
    assert body in text
    source.write_text(text.replace(body, crash))
    library = tmp_path / "libfake.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    with pytest.raises(rled.ParameterError, match=r"fake_step crashed \(SIGSEGV\) on its first"):
        CompiledRegulator(library)
    # one that crashes on its second call (issue 48: it killed rled, exit 139, no word)
    second = (
        "(void)s; (void)q; (void)dq; u[0] = 0.0; u[1] = 0.0; static int k = 0; "
        "if (k++) { volatile int *p = 0; *p = 1; }"
    )
    source.write_text(text.replace(body, second))
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    with pytest.raises(rled.ParameterError, match=r"crashed \(SIGSEGV\) on its call 2 of a trial"):
        CompiledRegulator(library)


def test_a_non_finite_voltage_is_the_library_s_not_the_plant_s(
    tmp_path: Path, paper: rled.Scenario
) -> None:
    """A step returning NaN was reported as the integrator's "step size underflow"."""
    source = tmp_path / "fake.c"
    text = FAKE.format(**GOOD).replace("u[0] = 0.0;", "u[0] = 0.0 / 0.0;")
    source.write_text(text)
    library = tmp_path / "libfake.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    law = CompiledRegulator(library)
    with pytest.raises(rled.SimulationError, match=r"fake_step returned a non-finite voltage"):
        rled.simulate(paper.plant, law, paper.initial_state, duration=0.01, output_interval=0.001)


def test_the_header_links_from_cpp(paper10: rled.Scenario, tmp_path: Path) -> None:
    """A C++ controller board includes the header and links the C object (issue 48: no
    ``extern "C"`` guards, so C++'s mangled names found no symbol)."""
    cxx = shutil.which("c++")
    if cxx is None:
        pytest.skip("needs a C++ compiler (c++)")
    module = scenario_module(paper10, prefix="reg", precision="double")
    for name, text in module.files().items():
        (tmp_path / name).write_text(text)
    (tmp_path / "main.cpp").write_text(
        '#include "reg.h"\n'
        "int main() {\n"
        "    reg_state s; reg_init(&s);\n"
        "    double q[REG_JOINTS] = {0.0}, dq[REG_JOINTS] = {0.0}, u[REG_JOINTS];\n"
        "    reg_step(&s, q, dq, u);\n"
        "    return reg_joints() == REG_JOINTS ? 0 : 1;\n"
        "}\n"
    )
    subprocess.run(["cc", "-std=c99", "-c", "reg.c", "-o", "reg.o"], cwd=tmp_path, check=True)
    subprocess.run([cxx, "-Wall", "-Werror", "main.cpp", "reg.o", "-o", "board"], cwd=tmp_path,
                   check=True)  # fmt: skip
    assert subprocess.run([str(tmp_path / "board")]).returncode == 0
