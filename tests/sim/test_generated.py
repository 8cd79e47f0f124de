"""The generated closed-loop kernels (issue 16): the tracer differentiates a function
whose derivative is derived by hand, the generated right-hand side reproduces the
generic kernel, its Jacobian is the derivative of that kernel, and RODAS on them is the
path that ran, with the generic kernels' results."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import pytest

import rled
from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters
from rled.cli import main
from rled.control.registry import controller
from rled.control.sampled import SampledProposition1
from rled.sim import entries, generated, kernels, trace
from rled.sim.packing import CompiledModel, laws_of

DATA = Path(__file__).parent.parent / "data"
TIGHT = rled.SolverOptions(solver="reference", rtol=1e-11, atol=1e-12)


def _evaluate(v: object, y: np.ndarray) -> float:
    """A traced value at y, by walking its graph (independent of the code generator)."""
    if not isinstance(v, trace.Node):
        return float(v)  # type: ignore[arg-type]
    if v.op == "y":
        return float(y[v.args[0]])
    return float(trace.FOLD[v.op](*(_evaluate(a, y) for a in v.args)))


def test_the_trace_differentiates_a_known_function() -> None:
    """f = (sin y₀ · y₁ / √y₂, y₀ − 3) against its partial derivatives by hand."""
    y = trace.Graph().inputs("y", 3)
    m = trace._Math()
    f = [m.sin(y[0]) * y[1] / m.sqrt(y[2]), y[0] - 3.0]
    jac = trace.jacobian(f, 3)
    y0 = np.array([0.7, -1.3, 2.5])
    s, c, r = math.sin(0.7), math.cos(0.7), math.sqrt(2.5)
    expected = [[c * -1.3 / r, s / r, -0.5 * s * -1.3 / 2.5**1.5], [1.0, 0.0, 0.0]]
    got = [[_evaluate(v, y0) for v in row] for row in jac]
    np.testing.assert_allclose(got, expected, rtol=1e-14)
    assert jac[1][1] == 0.0 and jac[1][2] == 0.0  # structural zeros stay exact zeros


def test_a_branch_on_a_traced_value_is_refused() -> None:
    y = trace.Graph().inputs("y", 1)
    assert not (y[0] > math.inf) and y[0] < math.inf  # decided: nothing exceeds inf
    with pytest.raises(trace.UntraceableError):
        _ = y[0] > 1.0
    with pytest.raises(trace.UntraceableError):
        bool(y[0])


def _rows(sc: rled.Scenario) -> CompiledModel:
    return CompiledModel.pack([sc.plant], laws_of([sc.controller]))


@pytest.mark.parametrize("name", ["paper", "three"])
def test_generated_kernels_are_the_generic_kernel_and_its_derivative(
    name: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    """At random loop states: f equal to the generic kernel's to rounding; ∂f/∂y equal
    to central differences of the generic kernel; the applied voltage its own."""
    model = _rows(request.getfixturevalue(name))
    module = generated.loop_module(model.kernel, model.params, model.ints, model.width)
    assert module is not None
    n, w, p = model.n, model.width, model.params[0]
    args = (p, model.ints, np.empty(kernels.work_size(model.ints)), np.empty((n, n)))
    rhs, voltage = kernels.loop_kernels(model.kernel)  # the generic loop, run in Python

    def generic(y: np.ndarray) -> np.ndarray:
        out = np.empty(w)
        rhs(y, args, out)
        return out

    for _ in range(5):
        y = rng.normal(size=w) * np.r_[np.full(n, 5.0), np.ones(n), np.full(n, 2.0),
                                       np.full(w - 3 * n, 0.5)]  # fmt: skip
        f, jac, u = np.empty(w), np.empty((w, w)), np.empty(n)
        rhs_c, jac_c, voltage_c, _ = module.callbacks()
        entries.call(rhs_c, y, args, f)
        entries.call(jac_c, y, args, jac)
        entries.call(voltage_c, y, args, u)
        ref = generic(y)
        np.testing.assert_allclose(f, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
        h = 1e-6 * np.maximum(1.0, np.abs(y))
        central = np.column_stack([(generic(y + h[k] * e) - generic(y - h[k] * e)) / (2 * h[k])
                                   for k, e in enumerate(np.eye(w))])  # fmt: skip
        np.testing.assert_allclose(jac, central, atol=1e-6 * np.abs(central).max())
        u_ref = np.empty(n)
        voltage(y, args, u_ref)
        np.testing.assert_allclose(u, u_ref, rtol=1e-13)


def test_rodas_on_generated_kernels_is_the_path_that_ran(paper: rled.Scenario) -> None:
    """The Section 4 run: on the generated kernels (the default) and on the generic ones,
    each recorded as such, both within 1e-8 rad of a tight reference run."""
    kw = {"duration": 20.0, "output_interval": 0.01}
    ref = rled.simulate(paper.plant, paper.controller, paper.initial_state, solver=TIGHT, **kw)
    for kernel in ("generated", "generic"):
        opts = rled.SolverOptions(method="RODAS5P", kernel=kernel)
        traj = rled.simulate(paper.plant, paper.controller, paper.initial_state, solver=opts, **kw)
        assert (traj.stats.integrator, traj.stats.kernel) == ("RODAS5P", kernel)
        assert np.abs(traj.q - ref.q).max() < 1e-8
        # the generated kernels' structured LU factored W (elimination), the generic
        # ones' the dense LU
        structured = traj.stats.nlu_structured
        assert 0 < structured <= traj.stats.nlu if kernel == "generated" else structured == 0


def test_every_loop_runs_on_one_compiled_integrator(paper: rled.Scenario) -> None:
    """Proposition 1 on its generated kernels, on its generic ones, and PD + g, run and
    summarised (q_d writable and read-only): three kernel modules, and each shared RODAS entry
    point compiled for one signature only, so a new loop structure compiles its own
    kernels and not the integrator again."""
    pd = controller("pd_gravity", paper.plant, paper.controller)
    runs = [(paper.controller, "generated"), (paper.controller, "generic"), (pd, "generated")]
    for law, kernel in runs:
        opts = rled.SolverOptions(method="RODAS5P", kernel=kernel)
        traj = rled.simulate(paper.plant, law, paper.initial_state, duration=0.2, solver=opts)
        assert traj.stats.kernel == kernel
    frozen = paper.controller.q_desired.copy()
    frozen.flags.writeable = False  # as a frozen record holds it
    for q_d in (paper.controller.q_desired.copy(), frozen):
        rled.summarise_many([paper.plant] * 2, [pd] * 2, paper.initial_state, q_desired=q_d,
                            band=0.02, duration=0.2)  # fmt: skip
    shared = generated.shared_module()
    for entry in (shared.loops, shared.voltages, shared.summaries):
        assert len(entry.signatures) == 1


def test_a_callback_is_its_kernel_to_numba(paper: rled.Scenario, rng: np.random.Generator) -> None:
    """The kernels the shared entries are handed (entries.Callback, typed once) have
    their cfunc's numba type and C address, so one compiled entry serves both, and the
    applied voltages through either are the same to the bit."""
    model = _rows(paper)
    module = generated.loop_module(model.kernel, model.params, model.ints, model.width)
    assert module is not None
    wrapped = module.callbacks()
    assert module.callbacks() is wrapped  # made once
    lu = generated.linear_module(model.kernel, model.params, model.ints, model.width)
    raw = (*(c.cfunc for c in wrapped[:3]), wrapped[3], *(c.cfunc for c in lu.callbacks()))
    wrapped = (*wrapped, *lu.callbacks())
    for cfunc, callback in zip(raw[:3], wrapped[:3], strict=True):
        assert isinstance(callback, entries.Callback) and not isinstance(cfunc, entries.Callback)
        assert numba.typeof(callback) == numba.typeof(cfunc)
        assert callback.__wrapper_address__() == cfunc.address
    shared = generated.shared_module()
    Y = rng.normal(size=(1, 7, model.width))
    u_raw, u_wrapped = np.empty((1, 7, model.n)), np.empty((1, 7, model.n))
    shared.voltages(Y, model.params, model.ints, u_raw, *raw)
    shared.voltages(Y, model.params, model.ints, u_wrapped, *wrapped)
    assert np.array_equal(u_raw, u_wrapped) and np.isfinite(u_raw).all()
    assert len(shared.voltages.signatures) == 1


def test_a_loop_that_does_not_trace_keeps_the_generic_kernels(paper: rled.Scenario) -> None:
    """A finite supply limit is a branch on the state: the generic kernels run, and say so."""
    plant = replace(paper.plant, voltage_limit=np.array([120.0, 60.0]))
    model = CompiledModel.pack([plant], laws_of([paper.controller]))
    assert generated.loop_module(model.kernel, model.params, model.ints, model.width) is None
    opts = rled.SolverOptions(method="RODAS5P")
    traj = rled.simulate(plant, paper.controller, paper.initial_state, duration=1.0, solver=opts)
    assert (traj.stats.integrator, traj.stats.kernel) == ("RODAS5P", "generic")


def test_one_kernel_serves_a_box_of_plants(
    paper: rled.Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Plants of the ±10 % box in one batch share one generated kernel (their parameters
    are read from their rows) and each gets its own run's result."""
    params = uncertain_parameters(paper)
    plants = [sample_scenario(paper, params, v).plant for v in draw(params, 4, seed=3)]
    opts = rled.SolverOptions(method="RODAS5P")
    kw = {"duration": 5.0, "output_interval": 0.01, "solver": opts}
    batch = rled.simulate_many(plants, [paper.controller] * 4, paper.initial_state, **kw)
    for plant, run in zip(plants, batch.outcomes(), strict=True):
        one = rled.simulate(plant, paper.controller, paper.initial_state, **kw)
        assert isinstance(run, rled.Trajectory)
        np.testing.assert_array_equal(run.q, one.q)
    # generated once for the four: fresh tables, and source() counted
    monkeypatch.setattr(generated, "_traces", {})
    monkeypatch.setattr(generated, "_kernels", {})
    made = []
    real_source = generated.source
    monkeypatch.setattr(generated, "source", lambda *a: made.append(1) or real_source(*a))
    models = [CompiledModel.pack([p], laws_of([paper.controller])) for p in plants]
    assert all(
        generated.loop_module(m.kernel, m.params, m.ints, m.width) is not None for m in models
    )
    assert len(made) == 1


def test_the_sampled_loop_holds_the_plant_on_generated_kernels(paper: rled.Scenario) -> None:
    """The plant between samples (its law's rows zero) is generated too, with the generic
    kernels' result."""
    runs = {}
    for kernel in ("generated", "generic"):
        opts = rled.SolverOptions(method="RODAS5P", kernel=kernel)
        law = SampledProposition1(paper.controller, 1e-3)
        runs[kernel] = rled.simulate(paper.plant, law, paper.initial_state, duration=0.5,
                                     output_interval=0.01, solver=opts)  # fmt: skip
        ran = runs[kernel].stats
        assert (ran.solver, ran.integrator, ran.kernel) == ("sampled", "RODAS5P", kernel)
    assert np.abs(runs["generated"].q - runs["generic"].q).max() < 1e-9


def test_by_default_a_loop_too_large_to_generate_runs_lsoda(paper: rled.Scenario) -> None:
    """The default picks RODAS on generated kernels where they apply (the paper's arm) and
    LSODA where the trace is too large to compile quickly (the UR5: its Jacobian alone
    is over 20,000 nodes); a named method is honoured either way."""
    ur5 = rled.load_scenario("ur5")
    for sc, expected in ((paper, "RODAS5P"), (ur5, "LSODA")):
        traj = rled.simulate(sc.plant, sc.controller, sc.initial_state, duration=0.05,
                             solver=rled.SolverOptions())  # fmt: skip
        assert traj.stats.integrator == expected
    named = rled.SolverOptions(method="RODAS5P")
    traj = rled.simulate(ur5.plant, ur5.controller, ur5.initial_state, duration=0.05,
                         solver=named)  # fmt: skip
    assert (traj.stats.integrator, traj.stats.kernel) == ("RODAS5P", "generic")


def test_generated_asked_for_generates_a_loop_of_any_size(
    paper: rled.Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the size limit below the paper's trace (406 nodes), "auto" treats its loop as
    large (LSODA by default, the UR5's case), while "generated" still generates it and
    the run is the one "auto" gives under the real limit; "generic" stays generic."""
    small = rled.simulate(paper.plant, paper.controller, paper.initial_state, duration=0.5,
                          solver=rled.SolverOptions())  # fmt: skip
    monkeypatch.setattr(generated, "MAX_NODES", 100)
    runs = {
        kernel: rled.simulate(paper.plant, paper.controller, paper.initial_state,
                              duration=0.5, solver=rled.SolverOptions(kernel=kernel))
        for kernel in ("auto", "generated", "generic")
    }  # fmt: skip
    assert runs["auto"].stats.integrator == "LSODA"
    assert (runs["generated"].stats.integrator, runs["generated"].stats.kernel) == (
        "RODAS5P",
        "generated",
    )
    generic = runs["generic"].stats
    assert (generic.integrator, generic.kernel) == ("RODAS5P", "generic")
    np.testing.assert_array_equal(runs["generated"].q, small.q)
    refused = "kernel must be one of auto, generated, generic; got 'fast'"
    with pytest.raises(rled.ParameterError, match=refused):
        rled.SolverOptions(kernel="fast")


def test_a_large_loop_says_once_that_it_compiles(
    paper: rled.Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Generating a loop over the size limit that is not in the cache yet warns that it
    compiles once (about a minute for the UR5); once its module is cached, no word.
    (The compile itself is stubbed out: this is about the notice.)"""
    monkeypatch.setenv("RLED_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(generated, "MAX_NODES", 100)
    written: list[str] = []
    monkeypatch.setattr(generated, "_cached", lambda text: written.append(text))
    model = CompiledModel.pack([paper.plant], laws_of([paper.controller]))
    args = (model.kernel, model.params, model.ints, model.width)
    monkeypatch.setattr(generated, "_kernels", {})
    with pytest.warns(rled.RLEDWarning, match=r"406 trace nodes.*compiles them once"):
        generated.loop_module(*args, any_size=True)
    path = generated._module_path(written[0])
    path.parent.mkdir(parents=True)
    path.write_text(written[0])
    monkeypatch.setattr(generated, "_kernels", {})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        generated.loop_module(*args, any_size=True)
        assert generated.loop_module(*args) is None  # "auto": over the limit


def test_the_cli_says_it_before_the_wait(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``rled run`` prints the compile notice as it comes, before "compiled path ready",
    and once (not again with the command's other warnings at the end)."""
    monkeypatch.setenv("RLED_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(generated, "MAX_NODES", 100)
    monkeypatch.setattr(generated, "_kernels", {})
    printed: list[tuple[str, str]] = []

    def stub(text: str) -> None:  # no compile; note what was printed by that moment
        printed.append(capsys.readouterr())

    monkeypatch.setattr(generated, "_cached", stub)
    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 1.0")
    scenario = tmp_path / "large.toml"
    scenario.write_text(text.replace("[simulation]", '[simulation]\nkernel = "generated"'))
    assert main(["run", str(scenario), "--no-figure", "--out", str(tmp_path / "out")]) == 0
    (out, err), later = printed[0], capsys.readouterr().err
    assert "compiles them once" in err and "compiled path ready" not in out
    assert "compiles them once" not in later


def test_an_unwritable_cache_compiles_into_a_temporary_folder(
    paper: rled.Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A cache folder that cannot be made: one warning naming it and the variable to set,
    and the run goes on, its kernels written to a temporary folder (not the cache)."""
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("RLED_CACHE_DIR", str(blocker / "rled"))
    monkeypatch.setattr(generated, "_kernels", {})
    monkeypatch.setattr(generated, "_loaded", {})
    monkeypatch.setattr(generated, "_FALLBACK", [])
    kw = {"duration": 0.1, "output_interval": 0.01}
    with pytest.warns(rled.RLEDWarning, match="cannot write the compiled kernels.*RLED_CACHE_DIR"):
        traj = rled.simulate(paper.plant, paper.controller, paper.initial_state, **kw)
    assert (traj.stats.integrator, traj.stats.kernel) == ("RODAS5P", "generated")
    (folder,) = generated._FALLBACK
    assert list(folder.glob("loop_*.py")) and not blocker.with_name("rled").exists()


def test_generated_kernels_asked_for_where_they_cannot_run_are_refused(
    paper: rled.Scenario,
) -> None:
    """kernel = "generated" with LSODA, on the reference path, or on a loop with a supply
    limit (a branch on the state) was ignored (the fuzzing issue): now one line each."""
    for kwargs, message in (
        ({"method": "LSODA"}, "which LSODA does not run"),
        ({"solver": "reference"}, "which the reference path does not run"),
    ):
        with pytest.raises(rled.ParameterError, match=rf"kernel = 'generated'.*{message}"):
            rled.SolverOptions(kernel="generated", **kwargs)  # type: ignore[arg-type]
    # nor the generic kernels on the reference path (issue 47: accepted and ignored)
    with pytest.raises(rled.ParameterError, match=r"kernel = 'generic' names the compiled"):
        rled.SolverOptions(solver="reference", kernel="generic")
    limited = replace(paper.plant, voltage_limit=np.array([120.0, 60.0]))
    with pytest.raises(rled.ParameterError, match=r"this loop cannot be generated"):
        rled.simulate(limited, paper.controller, paper.initial_state, duration=0.1,
                      solver=rled.SolverOptions(kernel="generated"))  # fmt: skip
