"""The figures, rendered from real runs and checked for what needs no eyes: labels,
legends, nothing outside the figure, and the marked peaks equal to the summary's."""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.compare import compare, legend_labels
from rled.cli import main
from rled.io.plots import START, comparison_figure, response_figure


def inside(fig: object) -> None:
    """Every axes, legend and text lies within the figure (1 px of slack)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # type: ignore[arg-type]
    canvas.draw()
    renderer = canvas.get_renderer()
    box = fig.bbox  # type: ignore[attr-defined]
    artists = [*fig.axes, *fig.legends, *fig.texts]  # type: ignore[attr-defined]
    artists += [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]  # type: ignore[attr-defined]
    for artist in artists:
        ext = artist.get_window_extent(renderer)
        assert ext.x0 >= box.x0 - 1 and ext.y0 >= box.y0 - 1, artist
        assert ext.x1 <= box.x1 + 1 and ext.y1 <= box.y1 + 1, artist


def labelled(fig: object) -> None:
    """Every axes with data has a y label, and an x label of its own or on an axes that
    shares its x axis (the bottom panel of a column)."""
    for ax in fig.axes:  # type: ignore[attr-defined]
        if ax.get_visible() and ax.has_data():
            assert ax.get_ylabel(), ax
            shared = ax.get_shared_x_axes().get_siblings(ax)
            assert any(other.get_xlabel() for other in shared), ax


def test_response_figure_marks_the_summary_s_peaks(
    paper: rled.Scenario, paper_run: rled.Trajectory
) -> None:
    start = replace(paper, duration=START, output_interval=START / 500).simulate()
    fig = response_figure(paper_run, paper.controller.q_desired, title=paper.title, start=start)
    labelled(fig)
    inside(fig)
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 4
    m = rled.metrics(paper_run, paper.controller.q_desired)
    texts = [t.get_text() for leg in legends for t in leg.get_texts() if "peak" in t.get_text()]
    marked = {float(v) for t in texts for v in re.findall(r"peak ([0-9.]+) [AV]", t)}
    assert {round(float(v), 1) for v in (*m.peak_voltage, *m.peak_current)} == marked
    assert any(ax.get_yscale() == "log" for ax in fig.axes)  # |q~| on a log axis
    assert paper.title in fig._suptitle.get_text()  # type: ignore[attr-defined]


def test_comparison_figure_draws_a_diverged_law_up_to_its_failure(paper: rled.Scenario) -> None:
    sc = replace(paper, duration=2.0)
    runs = compare(sc, ["proposition1", "pi2d", "pid"])
    failed = [r for r in runs if r.error is not None]
    assert [r.kind for r in failed] == ["pi2d"] and failed[0].trajectory is not None
    assert failed[0].trajectory.t[-1] <= failed[0].error.t  # type: ignore[union-attr]
    labels = legend_labels(runs)
    stop = failed[0].error.t  # type: ignore[union-attr]
    assert 0.0 < stop < sc.duration and f"diverged at t = {stop:.3g} s" in labels["pi2d"]
    drawn = {r.kind: r.trajectory for r in runs if r.trajectory is not None}
    fig = comparison_figure(drawn, sc.controller.q_desired, title=sc.title, labels=labels,
                            failed=["pi2d"])  # fmt: skip
    labelled(fig)
    inside(fig)
    names = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels["pi2d"] in names and labels["proposition1"] in names
    ylabels = {ax.get_ylabel() for ax in fig.axes}
    assert {"$q_1$ [rad]", "$u_1$ [V]", "$i_1$ [A]"} <= ylabels


def test_comparison_figure_draws_the_start_from_the_fine_run(paper: rled.Scenario) -> None:
    """With the first 50 ms re-run 500 times finer, the drawn current over them is that
    run's (it reaches the true peak, at its time, within the fine grid's 0.1 ms); the
    rest of the line is the run itself."""
    sc = replace(paper, duration=0.5)
    (run,) = compare(sc, ["pd_gravity"], start=START)
    assert run.start is not None and run.trajectory is not None and run.metrics is not None
    assert np.allclose(np.diff(run.start.t), START / 500)
    fig = comparison_figure({"pd_gravity": run.trajectory}, sc.controller.q_desired,
                            starts={"pd_gravity": run.start})  # fmt: skip
    line = next(ax for ax in fig.axes if ax.get_ylabel() == "$i_1$ [A]").get_lines()[0]
    t, i = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    peak, at = run.metrics.peak_current[0], run.trajectory.peaks.current_time[0]  # type: ignore[union-attr]
    assert np.abs(i).max() == pytest.approx(peak, rel=1e-3)
    assert abs(t[np.argmax(np.abs(i))] - at) <= START / 500
    np.testing.assert_array_equal(t[t <= START], run.start.t[run.start.t <= START])
    np.testing.assert_array_equal(i[t > START], run.trajectory.current[run.trajectory.t > START, 0])


def test_histograms_and_svg(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 20.0")
    )
    out = tmp_path / "mc"
    args = ["montecarlo", str(scenario), "--samples", "20", "--out", str(out), "--workers", "1",
            "--format", "png,svg"]  # fmt: skip
    assert main(args) == 0
    assert (out / "histograms.png").stat().st_size > 0
    assert (out / "histograms.svg").read_text().lstrip().startswith("<?xml")
    from rled.io.montecarlo import histograms, load

    cols, data = load(out / "samples.csv")
    sc = rled.parse_scenario(scenario.read_text())
    nominal = rled.metrics(sc.simulate(), sc.controller.q_desired)
    fig = histograms(cols, data, 2, nominal, "20 plants of the box (motors ±10 %)")
    labelled(fig)
    inside(fig)
    assert all(ax.get_ylabel() == "count" for ax in fig.axes if ax.get_visible())
    # each histogram counts every sample once: its bars add up to the 20 samples
    from matplotlib.patches import StepPatch

    steps = [p for ax in fig.axes if ax.get_visible() for p in ax.patches
             if isinstance(p, StepPatch)]  # fmt: skip
    assert steps and all(p.get_data().values.sum() == 20 for p in steps)
    names = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "nominal plant" in names and "median (50 %)" in names
    assert main(["run", str(scenario), "--format", "svg,png", "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "figure.svg").is_file() and (tmp_path / "r" / "figure.png").is_file()
    capsys.readouterr()
    assert main(["run", str(scenario), "--format", "jpg", "--out", str(tmp_path / "x")]) == 2
    assert "--format" in capsys.readouterr().err


def test_a_copied_urdf_scenario_runs_from_any_folder(tmp_path: Path) -> None:
    cli = [sys.executable, "-m", "rled.cli"]
    text = subprocess.run([*cli, "scenario", "paper-urdf"], capture_output=True, text=True,
                          check=True).stdout  # fmt: skip
    (tmp_path / "my.toml").write_text(text.replace("duration = 50.0", "duration = 1.0"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = subprocess.run([*cli, "run", str(tmp_path / "my.toml"), "--no-figure"],
                          cwd=elsewhere, capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert np.isfinite(np.loadtxt(elsewhere / "rled-out" / "my" / "trajectory.csv",
                                  delimiter=",", skiprows=1)).all()  # fmt: skip
