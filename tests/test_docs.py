"""The documentation site covers what rled offers: every public name, subcommand and
scenario key has its reference entry, and the README stays a front page whose links land.

The site itself is built (with its tutorials run) by ``.ci/run``; these checks read its
sources, so a missing entry fails the suite before the build.
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import re
import sys
import tomllib
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
import tomli_w

import rled
from rled.cli import parser
from rled.io.scenario.schema import SCHEMA

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"


def _docs_module(name: str) -> ModuleType:
    """A page generator of ``docs/`` (not a package), loaded from its file."""
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _keys(doc: dict[str, Any], table: str = "") -> set[tuple[str, str]]:
    """(table, key) of every key of a parsed scenario, nested tables by their dotted name."""
    out = set()
    for key, value in doc.items():
        out.add((table, key))
        inner = f"{table}.{key}" if table else key
        if isinstance(value, dict) and key not in ("locked",):  # robot.locked: joint names
            out |= _keys(value, inner)
    return out


def test_every_public_name_has_its_reference_entry() -> None:
    listed = re.findall(r"^   (\w+)$", (DOCS / "reference" / "api.rst").read_text(), re.M)
    assert sorted(listed) == sorted(rled.__all__)
    for name in ("TuneSettings", "TuneResult", "CheckReport", "Failure", "summarise_many"):
        assert name in rled.__all__


def test_the_cli_reference_is_the_parser_main_runs() -> None:
    page = (DOCS / "reference" / "cli.rst").read_text()
    assert ":module: rled.cli" in page and ":func: parser" in page
    commands = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    table = (ROOT / "README.md").read_text()
    for name in commands.choices:  # every subcommand is also on the front page's table
        assert f"| `rled {name}" in table or f"`rled {name} " in table, name


def test_every_key_of_every_embedded_scenario_is_in_the_scenario_reference() -> None:
    page = _docs_module("schema_page").schema_page()
    sections = dict(re.findall(r"^## (.+)\n\n((?:.*\n)*?)\n", page + "\n", re.M))
    for name, text in rled.embedded_scenarios().items():
        for table, key in _keys(tomllib.loads(text)):
            heading = f"`[{table}]`" if table else "Top level"
            assert f"| `{key}` |" in sections[heading], (name, table, key)


def test_the_documented_defaults_are_the_ones_the_loader_takes() -> None:
    doc = tomllib.loads(rled.embedded_scenarios()["paper"])
    for table in ("simulation", "design"):
        doc.pop(table, None)
    sc = rled.parse_scenario(tomli_w.dumps(doc))
    default = {(t, k.name): k.default for t, keys in SCHEMA.items() for k in keys}
    taken = {
        ("simulation", "duration"): sc.duration,
        ("simulation", "output_interval"): sc.output_interval,
        ("simulation", "rtol"): sc.solver.rtol,
        ("simulation", "atol"): sc.solver.atol,
        ("simulation", "max_evaluations"): sc.solver.max_evaluations,
        ("design", "radius"): sc.radius,
    }
    for key, value in taken.items():
        assert float(default[key]) == value, key
    assert default["simulation", "kernel"] == repr(sc.solver.kernel)
    assert default["design", "bounds"] == repr(sc.bound_norm)
    assert default["controller", "kind"] == repr(sc.kind)


def test_the_readme_is_a_front_page_whose_links_land() -> None:
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    links = re.findall(r"\]\(((?:docs|benchmarks)/[^)#]+)(?:#[^)]*)?\)", readme)
    assert links
    for link in links:
        assert (ROOT / link).is_file(), link


def test_the_how_to_scenario_from_scratch_loads_as_written() -> None:
    page = (DOCS / "howto" / "scenario.md").read_text()
    block = re.search(r"```toml\n(.*?)```", page, re.S)
    assert block is not None
    sc = rled.parse_scenario(block.group(1))
    assert sc.title == "my arm" and sc.plant.n == 2


def test_the_documented_signs_are_the_ones_the_loader_enforces() -> None:
    """Zero is refused where the reference says "> 0" and accepted where it says "≥ 0"."""
    paper = tomllib.loads(rled.embedded_scenarios()["paper"])
    checked = 0
    for table in ("robot", "motors", "simulation", "sensors", "design"):
        for k in SCHEMA[table]:
            if k.allowed not in ("> 0", "≥ 0") or (table == "robot" and k.name not in paper[table]):
                continue
            doc = copy.deepcopy(paper)
            if table == "sensors":
                doc["controller"]["sample_time"] = 1e-3
            zero: Any = [0.0, 0.0] if "per joint" in k.kind else 0 if k.kind == "int" else 0.0
            doc.setdefault(table, {})[k.name] = zero
            try:
                rled.parse_scenario(tomli_w.dumps(doc))
                refused = False
            except rled.ScenarioError:
                refused = True
            assert refused == (k.allowed == "> 0"), (table, k.name)
            checked += 1
    assert checked >= 20


def test_the_paths_table_says_what_runs(paper_run: rled.Trajectory) -> None:
    """The explanation's table is plan()'s own word, and it names the path that ran."""
    module = _docs_module("paths_page")
    rows = {r.split(" | ")[0].lstrip("| "): r.split(" | ")[1:] for r in
            module.paths_table().splitlines()[2:]}  # fmt: skip
    default = rows["Proposition 1"][0]
    st = paper_run.stats
    assert st.solver in default and st.integrator in default and st.kernel in default
    assert rows["Proposition 1, 24 V supply"][3].startswith("**refused**")


def test_the_site_renders_flags_and_math_without_a_network() -> None:
    """Flags print as typed (no smart dashes: a copied ``--solver`` must work) and MathJax
    is served from the site, not a CDN (issue 49); the docs extra installs it."""
    conf = (DOCS / "conf.py").read_text()
    assert re.search(r"^smartquotes = False$", conf, re.M)
    assert '"sphinx-mathjax-offline"' in conf and "mathjax_path" not in conf
    docs_extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]["docs"]  # fmt: skip
    assert any(d.startswith("sphinx-mathjax-offline") for d in docs_extra)


def test_the_getting_started_example_prints_what_the_page_shows(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The page's Python block, run as written, prints its "It prints" block (issue 49),
    and it is the short example the page promises."""
    page = (DOCS / "getting-started.md").read_text()
    code = re.search(r"```python\n(.*?)```", page, re.S)
    shown = re.search(r"It prints:\n\n```text\n(.*?)```", page, re.S)
    assert code is not None and shown is not None
    assert len([line for line in code.group(1).splitlines() if line.strip()]) <= 10
    exec(compile(code.group(1), "getting-started.md", "exec"), {})
    assert capsys.readouterr().out == shown.group(1)
    assert (DOCS / "index.md").read_text().index("getting-started") < 600  # linked first


def test_explanation_and_how_to_pages_are_short_and_sectioned() -> None:
    """Each answers one question (issue 49): at most about 2,500 words, and a page of over
    800 words has at least three headings, so its "on this page" sidebar works."""
    for page in sorted([*(DOCS / "explanation").glob("*.md"), *(DOCS / "howto").glob("*.md")]):
        text = page.read_text(encoding="utf-8")
        words = len(text.split())
        headings = len(re.findall(r"^##+ ", text, re.M))
        assert words <= 2500, f"{page.name}: {words} words"
        assert words <= 800 or headings >= 3, f"{page.name}: {words} words, {headings} headings"


def test_user_pages_carry_no_issue_numbers() -> None:
    """History and issue numbers belong in the changelog (issue 49)."""
    for page in sorted([*(DOCS / "explanation").glob("*.md"), *(DOCS / "howto").glob("*.md"),
                        DOCS / "getting-started.md", DOCS / "index.md"]):  # fmt: skip
        found = re.findall(r"\bissue \d+", page.read_text(encoding="utf-8"))
        assert not found, f"{page.name}: {found}"


def test_the_your_own_law_page_runs_as_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The how-to's module, saved as the page says, runs on the compiled path from
    Python (printing what the page shows) and through every command the page names
    (issue 47); its compiled run is the run of its own Python methods on the reference
    path, to the tolerances."""
    from dataclasses import replace

    import numpy as np

    from rled.cli import main

    page = (DOCS / "howto" / "your-own-law.md").read_text()
    module, script = re.findall(r"```python\n(.*?)```", page, re.S)
    shown = re.search(r"It prints:\n\n```text\n(.*?)```", page, re.S)
    assert shown is not None
    (tmp_path / "my_law.py").write_text(module)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "my_law", raising=False)
    exec(compile(script, "your-own-law.md", "exec"), {})
    out = capsys.readouterr().out
    assert out == shown.group(1) and out.startswith("path: compiled")
    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 3.0")
    sc = rled.parse_scenario(
        text.replace("[controller]", '[controller]\nkind = "my_law:VoltagePID"')
    )
    compiled = sc.simulate()
    reference = replace(sc, solver=replace(sc.solver, solver="reference")).simulate()
    assert reference.stats.solver == "reference"
    np.testing.assert_allclose(compiled.q, reference.q, atol=1e-6)
    (tmp_path / "mine.toml").write_text(
        text.replace("[controller]", '[controller]\nkind = "my_law:VoltagePID"')
    )
    assert main(["run", "mine.toml", "--no-figure"]) == 0
    assert main(["compare", "mine.toml", "--controllers", "proposition1,my_law:VoltagePID",
                 "--tune", "--generations", "1"]) == 0  # fmt: skip
    assert main(["montecarlo", "mine.toml", "--samples", "3", "--workers", "1"]) == 0
    assert "my_law:VoltagePID" in capsys.readouterr().out


def test_every_public_summary_is_a_whole_sentence() -> None:
    """The API pages show each public name's first sentence (cut at its first ". "):
    it must not stop at "eq." or point at a module docstring the site does not show
    (issue 49: "Simulate the closed loop eq.", "(module docstring)")."""
    import inspect

    for name in rled.__all__:
        doc = inspect.getdoc(getattr(rled, name)) or ""
        first = " ".join(doc.split("\n\n")[0].split())
        cut = re.search(r"\.\s", first + " ")
        summary = first[: cut.start() + 1] if cut else first
        assert not re.search(r"\b(eq|e\.g|i\.e|cf)\.$", summary), (name, summary)
        assert "module docstring" not in summary, (name, summary)
